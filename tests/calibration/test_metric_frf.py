"""Metric frf (tbmcal.calibration.metric_kinds.frf): its options and its objective's measured
FRF, built from a condition's logs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tbmcal.calibration.metric_kinds import MeasuredIO, parse_targets
from tbmcal.calibration.objective import Condition
from tbmcal.exceptions import ConfigError


def _io(y, u, fs, band):
    inputs = tuple(SimpleNamespace(name=f"u{i}") for i in range(u.shape[0]))
    return MeasuredIO((SimpleNamespace(name="a"),), y, inputs, u, fs, band)


def _condition(fs):
    return Condition("run1", None, None, ["a"], None, fs, None, np.ones((1, 1)))


def test_a_gain_of_two_is_measured_as_an_frf_of_two():
    t = parse_targets({"metric": "frf", "frf": {"band_hz": [1, 40], "nperseg": 256}})
    assert t.kind.model and t.kind.unit_scale("rms", 9.81) == 1 and t.band_hz == (1.0, 40.0)
    fs = 100.0
    u = np.random.default_rng(3).standard_normal((1, 20000))
    obj = t.kind.build([_condition(fs)], [_io(2.0 * u, u, fs, t.band_hz)], t)
    d = obj.data[0]
    assert d.frf.f.min() >= 1.0 and d.frf.f.max() <= 40.0
    np.testing.assert_allclose(np.abs(d.frf.H), 2.0, rtol=1e-9)
    assert obj.labels == ["a"] and obj.measured == pytest.approx([2.0])


def test_frf_needs_a_measured_excitation_and_a_valid_segment():
    t = parse_targets({"metric": "frf"})
    assert t.band_hz is None and t.frf.nperseg is None
    y = np.random.default_rng(4).standard_normal((1, 4000))
    with pytest.raises(ConfigError, match="targets.metric: metric frf needs a measured excitation"):
        t.kind.build([_condition(100.0)], [_io(y, np.zeros((0, 4000)), 100.0, (0.0, 40.0))], t)
    with pytest.raises(ConfigError, match=r"targets.frf.nperseg: expected an integer >= 16"):
        parse_targets({"metric": "frf", "frf": {"nperseg": 8}})
    with pytest.raises(ConfigError, match="targets.frf: frf applies to metric frf only"):
        parse_targets({"metric": "modal", "frf": {}})
