"""The contract every metric keeps (parametrised over the metric registry; the check is
tests/contracts.py's, which tests/test_extension_points.py runs on a new metric)."""

from __future__ import annotations

import pytest
from contracts import check_metric

from tbmcal.calibration.metric_kinds import METRICS

#: the targets: keys a metric needs beyond ``metric`` (none for most)
OPTIONS = {"psd_bands": {"bands": [[1, 10], [10, 30]]}}


@pytest.mark.parametrize("name", list(METRICS))
def test_contract(name):
    check_metric(name, OPTIONS.get(name))
