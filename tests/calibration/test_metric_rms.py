"""Metric rms (tbmcal.calibration.metric_kinds.rms): the RMS feature and published values."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.metric_kinds import METRICS, parse_targets
from tbmcal.exceptions import ConfigError


def test_rms_is_the_default_and_its_feature_is_the_rms_of_each_sensor():
    t = parse_targets(None)
    assert t.metric == "rms" and t.kind is METRICS["rms"]
    fs = 200.0
    time = np.arange(0, 10, 1 / fs)
    x = np.stack([0.3 * np.sin(2 * np.pi * 5 * time), np.full(time.size, -0.2)])
    assert t.feature_labels() == [""]
    np.testing.assert_allclose(t.features(x, fs), [[0.3 / np.sqrt(2)], [0.2]], rtol=1e-9)
    assert t.kind.unit_scale("rms", 9.81) == 9.81 and t.kind.accepts_published()
    assert not (t.kind.has_noise_floor() or t.kind.model or t.kind.smooth_stand_ins())
    assert t.kind.wants_excitation() and t.kind.residual_blocks([]) is None


def test_published_values_are_in_the_config_unit_and_given_once():
    t = parse_targets({"units": "g", "rms": {"a1": 0.5}, "segment": {"start_s": 2}})
    assert t.published(9.80665) == pytest.approx({"a1": 0.5 * 9.80665})
    assert (t.segment.start_s, t.segment.duration_s) == (2.0, None)
    with pytest.raises(ConfigError, match="targets.file: give the published values once"):
        parse_targets({"rms": {"a1": 0.5}, "file": "x.csv"})
    with pytest.raises(ConfigError, match=r"targets.rms: expected \{sensor: rms\}"):
        parse_targets({"rms": {}})
    with pytest.raises(ConfigError, match=r"targets.rms.a1: must be > 0"):
        parse_targets({"rms": {"a1": 0.0}})
    with pytest.raises(ConfigError, match="targets.weights.a9: unknown sensor 'a9'"):
        parse_targets({"weights": {"a9": 1.0}}).check_sensors(["a1", "a2"])
