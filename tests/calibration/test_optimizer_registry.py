"""get_optimizer: names, keys, defaults, errors; OptimizeResult round trip."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tbmcal.calibration.optimizers import (
    NAMES,
    REGISTRY,
    GlobalRefine,
    HookeJeeves,
    HookeJeevesOptions,
    LeastSquares,
    LeastSquaresOptions,
    OptimizerOptions,
    OptunaSearch,
    get_optimizer,
    optimizer_class,
)
from tbmcal.calibration.result import OptimizeResult
from tbmcal.exceptions import ConfigError


def test_names_build_the_right_class():
    assert isinstance(get_optimizer({"name": "hooke-jeeves"}), HookeJeeves)
    assert isinstance(get_optimizer({"name": "optuna"}), OptunaSearch)
    assert isinstance(get_optimizer({"name": "least-squares"}), LeastSquares)
    assert isinstance(get_optimizer({"name": "auto"}), GlobalRefine)
    assert isinstance(get_optimizer("global+refine"), GlobalRefine)


def test_each_optimizer_has_its_own_frozen_options():
    assert optimizer_class("auto") is optimizer_class("global+refine") is GlobalRefine
    assert set(NAMES) == set(REGISTRY) - {"global+refine"}
    for name in REGISTRY:
        options = optimizer_class(name).Options
        assert issubclass(options, OptimizerOptions) and options is not OptimizerOptions
        assert {"max_evals", "seed"} <= {f.name for f in dataclasses.fields(options)}
        with pytest.raises(dataclasses.FrozenInstanceError):
            options().seed = 3  # type: ignore[misc]


def test_built_from_options_or_keywords():
    opts = HookeJeevesOptions(max_evals=30, step=0.2)
    a, b = HookeJeeves(opts), HookeJeeves.from_options(opts)
    assert a.settings() == b.settings() == HookeJeeves(max_evals=30, step=0.2).settings()
    assert a.options is opts and (a.max_evals, a.step) == (30, 0.2)
    assert HookeJeeves(opts, max_evals=5).max_evals == 5 and opts.max_evals == 30
    assert OptunaSearch(n_trials=40).max_evals == 40 == OptunaSearch(max_evals=40).max_evals
    with pytest.raises(TypeError):
        HookeJeeves(stepp=0.1)
    with pytest.raises(TypeError, match="HookeJeevesOptions"):
        HookeJeeves(LeastSquaresOptions())
    with pytest.raises(ValueError, match="n_trials.*disagree"):
        OptunaSearch(n_trials=4, max_evals=5)
    with pytest.raises(ValueError, match="fd_step"):
        LeastSquares(fd_step=0.7)


def test_cli_help_lists_the_registry(capsys, monkeypatch):
    from tbmcal.cli import parser

    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit):
        parser().parse_args(["fit", "--help"])
    assert ", ".join(NAMES) in " ".join(capsys.readouterr().out.split())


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
        ({"name": "least-squares", "fd_step": 0.7}, "calibrate.optimizer.fd_step", "(0, 0.5)"),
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


def test_only_auto_with_smooth_auto_stages_on_the_stand_ins():
    assert get_optimizer({"name": "auto"}).stages_on_stand_ins()
    assert not get_optimizer({"name": "auto", "smooth": "none"}).stages_on_stand_ins()
    for name in ("hooke-jeeves", "least-squares", "optuna"):
        assert not get_optimizer({"name": name}).stages_on_stand_ins()
