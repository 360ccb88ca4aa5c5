"""tbmcal: calibrate lumped-mass dynamics models of TBM main drives against vibration logs.

The functions behind the commands, for scripts and notebooks::

    import tbmcal
    r = tbmcal.fit("configs/synthetic_recovery.yaml", out="reports/sr", max_evals=200, seed=1)
    r.parameters["k1"].value, r.objective_after, r.errors
    cfg = tbmcal.Config.from_dict(mapping, base_dir=".")
    r2 = tbmcal.fit(cfg, optimizer=tbmcal.optimizers.HookeJeeves(max_evals=30), write=False)
    tbmcal.render_report(r.run_dir)

They are imported on first use, so ``import tbmcal`` stays light (no numba, no matplotlib).
The commands' implementations live in :mod:`tbmcal.app`.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from .exceptions import ConfigError, DataError, TbmcalError, TbmcalWarning

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Config": "config",
    "load_config": "config",
    "fit": "app.fitting",
    "FitResult": "app.fit_result",
    "Estimate": "app.fit_result",
    "FitInterrupted": "app.fitting",
    "simulate": "app.commands",
    "modal": "app.commands",
    "check": "app.commands",
    "read_params": "app.commands",
    "SimulationFailed": "app.commands",
    "sweep": "app.sweep",
    "render_report": "report",
    "run_batch": "app.batch",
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
