"""auto (global+refine): a multimodal objective that traps Hooke-Jeeves from the middle."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.optimizers import FunctionProblem, HookeJeeves, get_optimizer

GLOBAL = np.array([0.85, 0.15])


def two_basins(x: np.ndarray) -> float:
    """A wide local basin around the middle (f = 0.4) and a narrow global one (f = 0)."""
    local = 0.6 * np.exp(-np.sum((x - 0.45) ** 2) / 0.02)
    glob = 1.0 * np.exp(-np.sum((x - GLOBAL) ** 2) / 0.005)
    return float(1.0 - local - glob)


def test_hooke_jeeves_from_the_middle_is_trapped():
    res = HookeJeeves().minimize(FunctionProblem(two_basins, 2))
    np.testing.assert_allclose(res.x, [0.45, 0.45], atol=1e-3)
    assert res.fun == pytest.approx(0.4, abs=1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("screen", ["sobol", "lhs", "tpe"])
def test_auto_finds_the_global_basin(seed, screen):
    opt = get_optimizer({"name": "auto", "max_evals": 400, "screen": screen})
    res = opt.minimize(FunctionProblem(two_basins, 2), seed=seed)
    np.testing.assert_allclose(res.x, GLOBAL, atol=1e-3)
    assert res.fun < 1e-4
    assert res.nfev <= 400
    phases = [p["phase"] for p in res.info["phases"]]
    assert phases[0] == screen and phases[1] == "hooke-jeeves[0]"


def test_auto_refines_with_least_squares_when_residuals_exist():
    def res_fn(x):
        return np.array([x[0] - 0.2, 3 * (x[1] - 0.9)])

    res = get_optimizer({"name": "global+refine", "max_evals": 300}).minimize(
        FunctionProblem(None, 2, residuals=res_fn), seed=1
    )
    assert res.info["phases"][-1]["phase"] == "least-squares"
    np.testing.assert_allclose(res.x, [0.2, 0.9], atol=1e-8)
    assert res.success
