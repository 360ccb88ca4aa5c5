"""Fixtures of the batch tests."""

from __future__ import annotations

import pytest
from batch_logs import TRUTH_LOGS, make_folder, write_config


@pytest.fixture(scope="module")
def logs_and_config(tmp_path_factory):
    """(data_dir, config path) with 4 logs at the truth, one with k2 −25 % and a corrupt one."""
    base = tmp_path_factory.mktemp("batch")
    data = make_folder(base / "logs")
    return data, write_config(base, data / TRUTH_LOGS[0])
