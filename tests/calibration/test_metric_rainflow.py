"""Metric rainflow (tbmcal.calibration.metric_kinds.rainflow): rainflow-interval statistics."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.metric_kinds import parse_targets
from tbmcal.exceptions import ConfigError


def test_a_sines_interval_peak_and_mean_amplitude_are_its_amplitude():
    t = parse_targets({"metric": "rainflow", "rainflow": {"interval_s": 2.0}})
    assert t.rainflow.interval_s == 2.0
    assert t.feature_labels() == ["interval_peak", "interval_mean_amplitude"]
    fs = 500.0
    time = np.arange(0, 20, 1 / fs)
    x = np.stack([0.7 * np.sin(2 * np.pi * 5.0 * time), 0.2 * np.sin(2 * np.pi * 5.0 * time)])
    f = t.features(x, fs)
    assert f.shape == (2, 2)
    np.testing.assert_allclose(f[:, 0], [0.7, 0.2], rtol=1e-3)  # every interval has full cycles
    np.testing.assert_allclose(f[:, 1], [0.7, 0.2], rtol=0.05)  # half cycles at the ends


def test_rainflow_options_are_checked_and_belong_to_rainflow():
    assert parse_targets({"metric": "rainflow"}).rainflow.interval_s == 1.0
    with pytest.raises(ConfigError, match="targets.rainflow.interval_s: must be > 0"):
        parse_targets({"metric": "rainflow", "rainflow": {"interval_s": 0}})
    with pytest.raises(ConfigError, match="targets.rainflow: rainflow applies to metric rainflow"):
        parse_targets({"metric": "waveform", "rainflow": {"interval_s": 1.0}})
