"""Hooke-Jeeves: textbook problems, exact evaluation counts, projection onto bounds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tbmcal.calibration.optimizers import FunctionProblem, HookeJeeves
from tbmcal.calibration.result import STATUS_CONVERGED, STATUS_MAX_EVALS, STATUS_STALLED


def rosenbrock(x: np.ndarray) -> float:
    a = -2.2 + 4.4 * x  # unit cube -> [-2.2, 2.2]^2, minimum at a = (1, 1)
    return float((1 - a[0]) ** 2 + 100 * (a[1] - a[0] ** 2) ** 2)


def test_rosenbrock_converges_with_pinned_evaluation_count():
    problem = FunctionProblem(rosenbrock, 2)
    res = HookeJeeves(max_evals=5000, tol=1e-7).minimize(problem, x0=np.array([0.25, 0.75]))
    a = -2.2 + 4.4 * res.x
    np.testing.assert_allclose(a, [1.0, 1.0], atol=1e-4)
    assert res.fun < 1e-9
    assert res.status == STATUS_CONVERGED and res.success
    # pinned: this fails if the algorithm (exploration, pattern, reduction) changes
    assert res.nfev == 603
    assert res.nit == 125
    assert problem.calls == res.nfev  # the cache: no point evaluated twice


def test_optimum_on_bounds_is_reached_exactly():
    def quad(x):
        return (x[0] - 1.3) ** 2 + (x[1] - 0.4) ** 2 + (x[2] + 0.2) ** 2

    res = HookeJeeves().minimize(FunctionProblem(quad, 3))
    assert res.x[0] == 1.0
    assert res.x[2] == 0.0
    assert res.x[1] == pytest.approx(0.4, abs=1e-6)
    assert res.fun == pytest.approx(0.09 + 0.04)


def test_exploration_is_one_batch_of_2n_points():
    sizes = []

    def batch(X):
        sizes.append(len(X))
        return np.sum((X - 0.3) ** 2, axis=1)

    HookeJeeves(max_evals=200).minimize(FunctionProblem(batch, 4, vectorized=True))
    assert sizes[0] == 1  # x0
    assert sizes[1] == 8  # all 2n exploratory points at once
    assert max(sizes) <= 9  # 2n + the pattern point


def test_max_evals_is_a_status():
    res = HookeJeeves(max_evals=17).minimize(FunctionProblem(rosenbrock, 2))
    assert res.nfev == 17
    assert res.status == STATUS_MAX_EVALS and not res.success
    assert "max_evals" in res.message


def test_stall_stops():
    # flat objective: nothing ever improves
    res = HookeJeeves(stall=3, tol=1e-12).minimize(FunctionProblem(lambda x: 1.0, 2))
    assert res.status == STATUS_STALLED
    assert res.nit == 3


def test_shrink_factor_changes_the_path():
    f = FunctionProblem(rosenbrock, 2)
    a = HookeJeeves(shrink=0.5).minimize(f, x0=np.array([0.25, 0.75]))
    b = HookeJeeves(shrink=0.25).minimize(f, x0=np.array([0.25, 0.75]))
    assert a.nfev != b.nfev
    assert a.fun < 1e-3 and b.fun < 1e-3


def test_checkpoint_json_is_written(tmp_path):
    ck = tmp_path / "hj_state.json"
    res = HookeJeeves(max_evals=100).minimize(FunctionProblem(rosenbrock, 2), checkpoint=ck)
    state = json.loads(ck.read_text())
    assert state["optimizer"] == "hooke-jeeves"
    assert state["nfev"] <= res.nfev
    assert len(state["base"]) == 2
    assert not list(tmp_path.glob("*.tmp"))


def test_invalid_settings():
    with pytest.raises(ValueError, match="shrink"):
        HookeJeeves(shrink=1.5)
    with pytest.raises(ValueError, match="step"):
        HookeJeeves(step=0)
