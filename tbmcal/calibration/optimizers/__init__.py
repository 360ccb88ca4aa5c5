"""Optimizers behind one interface, and the registry that builds them from the config.

``calibrate.optimizer`` (all keys optional except ``name``)::

    name: auto | global+refine | hooke-jeeves | optuna | least-squares
    max_evals: 2000         # evaluation budget (optuna: n_trials is the same thing)
    seed: 1                 # overrides calibrate.seed for the optimizer

plus the keys of the chosen optimizer (see ``OPTIONS`` and each class's docstring).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from tbmcal._validate import as_float, as_int, as_str, check_keys, suggestion
from tbmcal.exceptions import ConfigError

from .auto import REFINES, SCREENS, SMOOTHS, GlobalRefine
from .base import FunctionProblem, IterationState, Optimizer, Problem, Tracker
from .hooke_jeeves import HookeJeeves
from .least_squares import FALLBACKS, LeastSquares
from .optuna_search import SAMPLERS, OptunaSearch, check_sampler, make_storage

__all__ = [
    "OPTIMIZERS",
    "OPTIONS",
    "FunctionProblem",
    "GlobalRefine",
    "HookeJeeves",
    "IterationState",
    "LeastSquares",
    "Optimizer",
    "OptunaSearch",
    "Problem",
    "SAMPLERS",
    "Tracker",
    "get_optimizer",
    "make_storage",
    "optimizer_spec",
]

OPTIMIZERS: dict[str, type[Optimizer]] = {
    "auto": GlobalRefine,
    "global+refine": GlobalRefine,
    "hooke-jeeves": HookeJeeves,
    "optuna": OptunaSearch,
    "least-squares": LeastSquares,
}

_COMMON = ("name", "max_evals", "seed")

#: per optimizer: config key -> kind (float+ positive float, float0 >= 0, int1 >= 1, int0 >= 0,
#: str, a tuple of choices, map)
OPTIONS: dict[str, dict[str, Any]] = {
    "hooke-jeeves": {
        "step": "unit",
        "shrink": "fraction",
        "tol": "float+",
        "stall": "int0",
        "ftol": "float0",
    },
    "optuna": {
        "n_trials": "int1",
        "sampler": tuple(SAMPLERS),
        "sampler_options": "map",
        "storage": "str",
        "study_name": "str",
        "batch_size": "int1",
    },
    "least-squares": {
        "fd_step": "float+",
        "method": ("trf", "dogbox"),
        "xtol": "float+",
        "ftol": "float+",
        "gtol": "float+",
        "fallback": FALLBACKS,
        "initial_simplex": "unit",
    },
    "auto": {
        "screen": SCREENS,
        "n_screen": "int1",
        "n_starts": "int1",
        "min_distance": "float0",
        "step": "unit",
        "shrink": "fraction",
        "tol": "float+",
        "stall": "int0",
        "refine": REFINES,
        "fd_step": "float+",
        "batch_size": "int1",
        "smooth": SMOOTHS,
        "smooth_evals": "int1",
    },
}
OPTIONS["global+refine"] = OPTIONS["auto"]


def optimizer_spec(calibrate: Mapping[str, Any], key: str = "calibrate.optimizer") -> dict:
    """The config's ``calibrate.optimizer`` as a mapping: absent -> ``{name: auto}``, a bare
    name -> ``{name: NAME}``; anything else is a ConfigError naming the key."""
    spec = calibrate.get("optimizer")
    if spec is None:
        return {"name": "auto"}
    if isinstance(spec, str):
        return {"name": spec}
    if not isinstance(spec, Mapping):
        raise ConfigError(f"expected an optimizer name or a mapping {{name: ..., ...}}, found "
                          f"{spec!r}", key=key)  # fmt: skip
    return dict(spec)


def get_optimizer(spec: Mapping[str, Any] | str, key: str = "calibrate.optimizer") -> Optimizer:
    """Build an optimizer from the config's ``optimizer:`` section (or just a name).

    Unknown names and keys, and bad values, raise ConfigError naming the key path and the
    nearest valid name.
    """
    if isinstance(spec, str):
        spec = {"name": spec}
    check_keys(spec, key, _COMMON + tuple({k for o in OPTIONS.values() for k in o}), ["name"])
    name = as_str(spec["name"], f"{key}.name")
    if name not in OPTIMIZERS:
        raise ConfigError(
            f"unknown optimizer '{name}'; {suggestion(name, OPTIMIZERS)}", key=f"{key}.name"
        )
    check_keys(spec, key, _COMMON + tuple(OPTIONS[name]))
    kw: dict[str, Any] = {}
    for k, v in spec.items():
        if k == "name" or v is None:  # null: the default
            continue
        kind = "int1" if k == "max_evals" else ("seed" if k == "seed" else OPTIONS[name][k])
        kw[k] = _value(v, kind, f"{key}.{k}")
    if "n_trials" in kw:
        n = kw.pop("n_trials")
        if "max_evals" in kw and kw["max_evals"] != n:
            raise ConfigError(
                f"n_trials {n} and max_evals {kw['max_evals']} disagree (they are the same "
                "budget; give one)",
                key=f"{key}.n_trials",
            )
        kw["max_evals"] = n
    if name == "optuna" and "sampler" in kw:
        check_sampler(kw["sampler"], f"{key}.sampler")
    try:
        return OPTIMIZERS[name](**kw)
    except ValueError as err:  # a rule between values the per-key checks do not see
        raise ConfigError(str(err), key=key) from None


def _value(v: Any, kind: Any, key: str) -> Any:
    if isinstance(kind, tuple):
        if v not in kind:
            raise ConfigError(
                f"expected one of {', '.join(kind)}, found {v!r}; {suggestion(str(v), kind)}",
                key=key,
            )
        return v
    if kind == "seed":
        return None if v is None else as_int(v, key, minimum=0)
    if kind == "int1":
        return as_int(v, key, minimum=1)
    if kind == "int0":
        return as_int(v, key, minimum=0)
    if kind == "str":
        return as_str(v, key)
    if kind == "map":
        if not isinstance(v, Mapping):
            raise ConfigError(f"expected a mapping, found {v!r}", key=key)
        return dict(v)
    x = as_float(v, key, positive=kind in ("float+", "unit", "fraction"), nonnegative=True)
    if kind == "unit" and x > 1:
        raise ConfigError(f"must be in (0, 1] (a fraction of the range), found {v!r}", key=key)
    if kind == "fraction" and x >= 1:
        raise ConfigError(f"must be in (0, 1), found {v!r}", key=key)
    return x
