"""Optimizers behind one interface, and the registry that builds them from the config.

``calibrate.optimizer`` (a bare name, or a mapping whose keys are all optional except
``name``)::

    name: auto | global+refine | hooke-jeeves | optuna | least-squares
    max_evals: 2000         # evaluation budget (optuna: n_trials is the same thing)
    seed: 1                 # overrides calibrate.seed for the optimizer

plus the keys of the chosen optimizer: the fields of its options class (``HookeJeevesOptions``
...; :class:`~.base.OptimizerOptions` has the common ones). :data:`REGISTRY` is the one list of
names; a new optimizer is a module with its class (``search`` and the capabilities of
:class:`~.base.Optimizer`) and options class, and a line there, or, outside this package, one
:func:`register_optimizer` call. tests/calibration/test_optimizer_contract.py checks each.

The classes are imported on first use, so reading the names (the CLI's help) stays light.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: config name -> (module, class) of the optimizer it runs (a module of this package by its
#: short name; one registered from elsewhere by its full name and a colon, ``"pkg.mod:"``);
#: "auto" and "global+refine" are one
REGISTRY: dict[str, tuple[str, str]] = {
    "auto": ("auto", "GlobalRefine"),
    "global+refine": ("auto", "GlobalRefine"),
    "hooke-jeeves": ("hooke_jeeves", "HookeJeeves"),
    "optuna": ("optuna_search", "OptunaSearch"),
    "least-squares": ("least_squares", "LeastSquares"),
}


def register_optimizer(name: str, cls: type) -> None:
    """Make optimizer class ``cls`` (defined in any module) the config's ``name``."""
    REGISTRY[name] = (f"{cls.__module__}:", cls.__qualname__)


def _one_name_each() -> tuple[str, ...]:
    first: dict[tuple[str, str], str] = {}
    for name, target in REGISTRY.items():
        first.setdefault(target, name)
    return tuple(first.values())


#: one name per optimizer, its aliases left out (what the CLI's help lists)
NAMES: tuple[str, ...] = _one_name_each()

# public name -> module that defines it
_LAZY = {
    "FunctionProblem": "base",
    "IterationState": "base",
    "Optimizer": "base",
    "OptimizerOptions": "base",
    "Problem": "base",
    "Tracker": "base",
    "GlobalRefine": "auto",
    "GlobalRefineOptions": "auto",
    "HookeJeeves": "hooke_jeeves",
    "HookeJeevesOptions": "hooke_jeeves",
    "LeastSquares": "least_squares",
    "LeastSquaresOptions": "least_squares",
    "OptunaSearch": "optuna_search",
    "OptunaSearchOptions": "optuna_search",
    "SAMPLERS": "optuna_search",
    "make_storage": "optuna_search",
    "get_optimizer": "registry",
    "optimizer_class": "registry",
    "optimizer_section": "registry",
}

__all__ = ["NAMES", "REGISTRY", "register_optimizer", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
