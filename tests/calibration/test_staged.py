"""The staged strategy on plain functions: a narrow-basin target found through a smooth
stand-in, and a misleading stand-in overruled by the target."""

from __future__ import annotations

import numpy as np

from tbmcal.calibration.optimizers import GlobalRefine
from tbmcal.calibration.optimizers.base import FunctionProblem
from tbmcal.calibration.optimizers.staged import Staged

TRUTH = np.array([0.3, 0.7])


def _target_residuals(X: np.ndarray) -> np.ndarray:
    # a "waveform" residual: a phase comparison, smooth only within ~0.02 of the truth
    t = np.linspace(0.0, 1.0, 200)
    d = X - TRUTH
    phase = 60.0 * (d[:, :1] * t + d[:, 1:] * t**2)
    return np.hstack([np.sin(phase), 0.1 * d])


def _smooth(center: np.ndarray) -> FunctionProblem:
    return FunctionProblem(None, 2, residuals=lambda X: X - center, vectorized=True)


def test_narrow_basin_found_through_the_stand_in():
    target = FunctionProblem(None, 2, residuals=_target_residuals, vectorized=True)
    base = GlobalRefine(max_evals=300)
    r = Staged(base, {"smooth": _smooth(TRUTH + 0.004)}).minimize(target, seed=1)
    assert np.allclose(r.x, TRUTH, atol=1e-4)
    names = [p["phase"] for p in r.info["phases"]]
    assert "smooth" in names and "candidates" in names and "local[0]" in names
    assert r.nfev < 300  # the target's own evaluations only


def test_the_target_decides_between_stand_ins():
    target = FunctionProblem(None, 2, residuals=_target_residuals, vectorized=True)
    wrong, right = _smooth(np.array([0.8, 0.2])), _smooth(TRUTH - 0.003)
    r = Staged(GlobalRefine(max_evals=300), {"a": wrong, "b": right}).minimize(target, seed=2)
    assert np.allclose(r.x, TRUTH, atol=1e-4)
    cands = next(p for p in r.info["phases"] if p["phase"] == "candidates")["candidates"]
    assert len(cands) >= 2  # both stand-ins contributed


def test_deterministic_for_a_seed():
    def run():
        target = FunctionProblem(None, 2, residuals=_target_residuals, vectorized=True)
        return Staged(GlobalRefine(max_evals=200), {"s": _smooth(TRUTH)}).minimize(target, seed=3)

    a, b = run(), run()
    assert np.array_equal(a.x, b.x) and a.nfev == b.nfev
