"""The contract every optimizer keeps (one suite, parametrised over the registry)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from tbmcal.calibration.optimizers import NAMES, REGISTRY, get_optimizer, optimizer_class
from tbmcal.calibration.result import STATUS_ALL_FAILED, STATUS_CALLBACK, OptimizeResult

HAS_CMAES = importlib.util.find_spec("cmaes") is not None

#: per registered name, settings that suit the 60-evaluation budget of these tests
SMALL_BUDGET = {"optuna": {"batch_size": 4}, "auto": {"n_screen": 16}}


def _registered() -> list:
    """One case per optimizer of the registry, and optuna's CMA-ES sampler as well."""
    cases = [pytest.param({"name": n, **SMALL_BUDGET.get(n, {})}, id=n) for n in NAMES]
    cases.append(pytest.param(
        {"name": "optuna", "sampler": "cmaes", **SMALL_BUDGET["optuna"]}, id="optuna-cmaes",
        marks=pytest.mark.skipif(not HAS_CMAES, reason="needs the 'cmaes' package"),
    ))  # fmt: skip
    return cases


PARAMS = _registered()


def test_one_case_per_registered_optimizer():
    assert set(SMALL_BUDGET) <= set(NAMES)
    assert {optimizer_class(p.values[0]["name"]) for p in PARAMS} == {
        optimizer_class(n) for n in REGISTRY
    }


CENTRE = np.array([0.3, 0.7, 0.55])
X0 = np.array([0.8, 0.2, 0.5])


class Recorder:
    """Quadratic bowl with residuals; records every point; optional failure region."""

    def __init__(self, fail=None, fail_value=np.inf):
        self.dim = 3
        self.points: list[np.ndarray] = []
        self.fail = fail
        self.fail_value = fail_value

    def _res(self, X):
        R = (X - CENTRE) * np.array([1.0, 2.0, 0.5])
        if self.fail is not None:
            R[self.fail(X)] = np.nan
        return R

    def evaluate_batch(self, X):
        X = np.asarray(X)
        assert X.ndim == 2 and X.shape[1] == 3
        self.points.extend(X)
        F = np.sum(self._res(X) ** 2, axis=1)
        if self.fail is not None:
            F[self.fail(X)] = self.fail_value
        return F

    def residuals_batch(self, X):
        return self._res(np.asarray(X))


def f0() -> float:
    return float(Recorder().evaluate_batch(X0[None])[0])


def run(spec, problem=None, max_evals=60, seed=3, **kw):
    problem = problem or Recorder()
    opt = get_optimizer({**spec, "max_evals": max_evals})
    return opt.minimize(problem, x0=X0, seed=seed, **kw), problem


@pytest.mark.parametrize("spec", PARAMS)
def test_respects_max_evals_and_unit_cube(spec):
    res, prob = run(spec, max_evals=25)
    assert res.nfev <= 25
    assert len(prob.points) <= 25
    P = np.array(prob.points)
    assert P.min() >= 0.0 and P.max() <= 1.0


@pytest.mark.parametrize("spec", PARAMS)
def test_deterministic_for_a_seed(spec):
    a, pa = run(spec)
    b, pb = run(spec)
    assert a == b
    np.testing.assert_array_equal(np.array(pa.points), np.array(pb.points))


@pytest.mark.parametrize("spec", PARAMS)
def test_improves_on_x0(spec):
    res, _ = run(spec)
    assert res.fun < f0()
    assert res.fun < 0.25 * f0()


@pytest.mark.parametrize("spec", PARAMS)
def test_result_is_well_formed(spec):
    res, _ = run(spec)
    assert isinstance(res, OptimizeResult)
    assert res.x.shape == (3,) and not res.x.flags.writeable
    assert np.all((res.x >= 0) & (res.x <= 1))
    assert isinstance(res.nfev, int) and res.nfev > 0
    assert isinstance(res.nit, int) and res.nit > 0
    assert isinstance(res.success, bool) and isinstance(res.status, int)
    assert res.message
    assert res.optimizer.startswith(spec["name"].split("+")[0])
    assert res.history and all(n <= res.nfev for n, _ in res.history)
    assert [f for _, f in res.history] == sorted((f for _, f in res.history), reverse=True)
    assert OptimizeResult.from_json(res.to_json()) == res
    assert float(Recorder().evaluate_batch(res.x[None])[0]) == pytest.approx(res.fun)


@pytest.mark.parametrize("fail_value", [np.inf, np.nan, 1e12], ids=["inf", "nan", "penalty"])
@pytest.mark.parametrize("spec", PARAMS)
def test_handles_failed_evaluations(spec, fail_value):
    # a "diverged simulation" region covering part of the box, x0 outside it
    prob = Recorder(fail=lambda X: X[:, 1] > 0.85, fail_value=fail_value)
    res, _ = run(spec, problem=prob)
    assert np.isfinite(res.fun) and res.fun < 1e11
    assert res.x[1] <= 0.85
    assert res.fun < f0()


@pytest.mark.parametrize("spec", PARAMS)
def test_all_failed_is_a_status(spec):
    prob = Recorder(fail=lambda X: np.ones(len(X), bool))
    res, _ = run(spec, problem=prob, max_evals=20)
    assert res.status == STATUS_ALL_FAILED and not res.success
    assert res.fun == np.inf
    assert res.nfev <= 20


@pytest.mark.parametrize("spec", PARAMS)
def test_callback_sees_progress_and_can_stop(spec):
    seen = []

    def cb(state):
        seen.append(state.nfev)
        return len(seen) >= 2

    res, _ = run(spec, callback=cb)
    assert res.status == STATUS_CALLBACK and not res.success
    assert len(seen) == 2 and seen[0] <= seen[1] <= res.nfev
