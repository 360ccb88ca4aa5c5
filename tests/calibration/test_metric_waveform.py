"""Metric waveform (tbmcal.calibration.metric_kinds.waveform): NRMSE per sensor, and residuals
whose sum of squares is Σ w·NRMSE², one block of samples per sensor."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tbmcal.calibration.comparison import Window
from tbmcal.calibration.metric_kinds import parse_targets
from tbmcal.calibration.objective import Condition, Objective
from tbmcal.exceptions import ConfigError


class _Solver:
    """Returns the signals handed in as the simulated outputs (one per parameter set)."""

    def __init__(self, outputs):
        self.outputs = outputs

    def run_batch(self, models, load_scales):
        return [SimpleNamespace(ok=True, names=("a", "b"), outputs=self.outputs[m]) for m in models]


def test_waveform_error_is_the_nrmse_and_the_residuals_add_up_to_it():
    t = parse_targets({"metric": "waveform", "error": "relative_rms", "weights": {"a": 4.0}})
    assert t.kind.has_noise_floor() and t.kind.plots_errors() and not t.kind.accepts_published()
    assert t.kind.smooth_stand_ins() == ("frf", "modal")
    rng = np.random.default_rng(1)
    meas = rng.standard_normal((2, 500))
    sim = meas + 0.1 * rng.standard_normal((2, 500))
    family = SimpleNamespace(model_for=lambda v: (0, 1.0))  # model 0: the signals above
    cond = Condition("run1", _Solver({0: sim}), family, ["a", "b"], Window(0, 500), 100.0,
                     meas, t.features(meas, 100.0))  # fmt: skip
    obj = Objective([cond], t)
    ev = obj.evaluate([{}])[0]
    nrmse = np.sqrt(np.mean((sim - meas) ** 2, axis=1) / np.mean(meas**2, axis=1))
    np.testing.assert_allclose(ev.errors, nrmse, rtol=1e-12)
    assert obj.n_residuals == ev.residuals.size == meas.size
    w = np.array([4.0, 1.0])
    assert np.sum(ev.residuals**2) == pytest.approx(np.sum(w * nrmse**2), rel=1e-12)
    assert ev.objective == pytest.approx(np.sqrt(np.sum(w * nrmse**2) / w.sum()), rel=1e-12)


def test_waveform_takes_no_published_values():
    with pytest.raises(ConfigError, match="targets.rms: published rms values need metric rms"):
        parse_targets({"metric": "waveform", "rms": {"a": 1.0}})
