"""tbmcal: calibrate lumped-mass dynamics models of TBM main drives against vibration logs.

The functions behind the commands, for scripts and notebooks::

    import tbmcal
    r = tbmcal.fit("configs/synthetic_recovery.yaml", out="reports/sr", max_evals=200, seed=1)
    r.parameters["k1"].value, r.objective_after, r.errors
    cfg = tbmcal.Config.from_dict(mapping, base_dir=".")
    r2 = tbmcal.fit(cfg, optimizer=tbmcal.optimizers.HookeJeeves(max_evals=30), write=False)
    tbmcal.render_report(r.run_dir)

They are imported on first use, so ``import tbmcal`` stays light (no numba, no matplotlib).
``tbmcal.sweep`` is the function; its module is imported as ``from tbmcal.sweep import ...``.
"""

from __future__ import annotations

import sys
from importlib import import_module
from types import ModuleType
from typing import Any

from .exceptions import ConfigError, DataError, TbmcalError, TbmcalWarning

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Config": "config",
    "load_config": "config",
    "fit": "fitting",
    "FitResult": "fit_result",
    "Estimate": "fit_result",
    "FitInterrupted": "fitting",
    "simulate": "api",
    "modal": "api",
    "check": "api",
    "read_params": "api",
    "SimulationFailed": "api",
    "sweep": "sweep",
    "render_report": "report",
    "run_batch": "batch",
}
#: public name -> the module it is
_MODULES = {"optimizers": "calibration.optimizers"}

__all__ = [
    "ConfigError",
    "DataError",
    "TbmcalError",
    "TbmcalWarning",
    "__version__",
    *_LAZY,
    *_MODULES,
]


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        value: Any = import_module(f".{_MODULES[name]}", __name__)
    elif name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    else:
        raise AttributeError(f"module 'tbmcal' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | set(_MODULES))


class _Package(ModuleType):
    """The package, whose attribute ``sweep`` stays the function when the module
    ``tbmcal.sweep`` is imported (the import system would set the attribute to the module)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _LAZY and isinstance(value, ModuleType):
            return  # the submodule is in sys.modules; the attribute is the function
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
