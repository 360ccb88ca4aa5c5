"""Metric psd_bands (tbmcal.calibration.metric_kinds.psd_bands): band RMS from the Welch PSD."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.metric_kinds import parse_targets
from tbmcal.exceptions import ConfigError


def test_band_rms_of_two_sines_is_each_sines_rms():
    t = parse_targets({"metric": "psd_bands", "bands": [[2, 10], [15, 30]]})
    assert t.feature_labels() == ["2-10Hz", "15-30Hz"] and t.kind.feature_column == "band"
    fs = 200.0
    time = np.arange(0, 64, 1 / fs)
    x = (0.4 * np.sin(2 * np.pi * 6.0 * time) + 0.1 * np.sin(2 * np.pi * 20.0 * time))[None, :]
    np.testing.assert_allclose(t.features(x, fs), [[0.4 / np.sqrt(2), 0.1 / np.sqrt(2)]],
                               rtol=0.02)  # fmt: skip


@pytest.mark.parametrize(
    ("targets", "message"),
    [({"metric": "psd_bands"}, "targets.bands: psd_bands needs bands"),
     ({"metric": "psd_bands", "bands": [[10, 2]]}, r"targets.bands\[0\]: upper edge 2 Hz"),
     ({"metric": "psd_bands", "bands": [5]}, r"targets.bands\[0\]: expected \[lo, hi\]"),
     ({"metric": "rms", "bands": [[1, 2]]}, "targets.bands: bands applies to metric psd_bands")],
)  # fmt: skip
def test_bands_are_checked(targets, message):
    with pytest.raises(ConfigError, match=message):
        parse_targets(targets)
