"""get_optimizer: names, keys, defaults, errors; OptimizeResult round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tbmcal.calibration.optimizers import (
    GlobalRefine,
    HookeJeeves,
    LeastSquares,
    OptunaSearch,
    get_optimizer,
)
from tbmcal.calibration.result import OptimizeResult
from tbmcal.exceptions import ConfigError


def test_names_build_the_right_class():
    assert isinstance(get_optimizer({"name": "hooke-jeeves"}), HookeJeeves)
    assert isinstance(get_optimizer({"name": "optuna"}), OptunaSearch)
    assert isinstance(get_optimizer({"name": "least-squares"}), LeastSquares)
    assert isinstance(get_optimizer({"name": "auto"}), GlobalRefine)
    assert isinstance(get_optimizer("global+refine"), GlobalRefine)


def test_keys_reach_the_optimizer():
    hj = get_optimizer({"name": "hooke-jeeves", "max_evals": 2000, "step": 0.2, "shrink": 0.3,
                        "tol": 1e-5, "stall": 7, "seed": 4})  # fmt: skip
    assert (hj.max_evals, hj.step, hj.shrink, hj.tol, hj.stall, hj.seed) == (
        2000, 0.2, 0.3, 1e-5, 7, 4
    )  # fmt: skip
    op = get_optimizer({"name": "optuna", "sampler": "random", "n_trials": 50, "storage": None})
    assert op.max_evals == 50 and op.sampler == "random" and op.storage is None
    for o in (hj, op, get_optimizer("auto"), get_optimizer("least-squares")):
        assert type(get_optimizer(o.settings())) is type(o)
        assert get_optimizer(o.settings()).settings() == o.settings()


@pytest.mark.parametrize(
    ("spec", "key", "words"),
    [
        ({"name": "hooke-jeves"}, "calibrate.optimizer.name", "did you mean 'hooke-jeeves'"),
        ({"name": "hooke-jeeves", "stepp": 0.1}, "calibrate.optimizer.stepp", "'step'"),
        ({"name": "hooke-jeeves", "sampler": "tpe"}, "calibrate.optimizer.sampler", "unknown"),
        ({"name": "hooke-jeeves", "shrink": 1.5}, "calibrate.optimizer.shrink", "(0, 1)"),
        ({"name": "hooke-jeeves", "step": 0}, "calibrate.optimizer.step", "> 0"),
        ({"name": "optuna", "max_evals": 0}, "calibrate.optimizer.max_evals", ">= 1"),
        ({"name": "optuna", "max_evals": 5, "n_trials": 6}, "calibrate.optimizer.n_trials",
         "disagree"),
        ({"name": "auto", "refine": "lsq"}, "calibrate.optimizer.refine", "expected one of"),
        ({"step": 0.1}, "calibrate.optimizer", "missing required key 'name'"),
    ],
)  # fmt: skip
def test_bad_specs_name_the_key(spec, key, words):
    with pytest.raises(ConfigError) as err:
        get_optimizer(spec)
    assert err.value.key == key
    assert words in str(err.value)


def test_missing_optional_package_names_it(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda n, *a: None if n == "cmaes" else real(n, *a))  # fmt: skip
    with pytest.raises(ConfigError, match="pip install cmaes"):
        get_optimizer({"name": "optuna", "sampler": "cmaes"})


def test_result_round_trip_and_immutability():
    r = OptimizeResult(x=[0.1, 0.9], fun=np.inf, nfev=3, nit=1, success=False, status=3,
                       message="m", optimizer="hooke-jeeves", history=[(3, np.inf)],
                       info={"step": 0.1}, parameters={"k": 1e9})  # fmt: skip
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert OptimizeResult.from_dict(d) == r
    assert OptimizeResult.from_json(r.to_json()).fun == np.inf
    with pytest.raises(AttributeError):
        r.fun = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        r.x[0] = 0.5
    with pytest.raises(TypeError):
        r.parameters["k"] = 2.0  # type: ignore[index]
    assert r.replace(fun=1.0).fun == 1.0 and r.fun == np.inf
