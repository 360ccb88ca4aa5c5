"""The contract every optimizer keeps (one suite, parametrised over the registry; the checks
are tests/contracts.py's, which tests/test_extension_points.py runs on a new optimizer)."""

from __future__ import annotations

import importlib.util

import pytest
from contracts import OPTIMIZER_CHECKS

from tbmcal.calibration.optimizers import NAMES, REGISTRY, optimizer_class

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


@pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("spec", PARAMS)
def test_contract(spec, check):
    check(spec)
