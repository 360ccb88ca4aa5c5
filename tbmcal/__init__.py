"""tbmcal: calibrate lumped-mass dynamics models of TBM main drives against vibration logs.

The functions behind the commands, for scripts and notebooks::

    import tbmcal
    res = tbmcal.fit("configs/synthetic_recovery.yaml", out="reports/sr")
    tbmcal.render_report(res.run_dir)

They are imported on first use, so ``import tbmcal`` stays light (no numba, no matplotlib).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from .exceptions import ConfigError, DataError, TbmcalError, TbmcalWarning

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "load_config": "config",
    "fit": "fitting",
    "simulate": "api",
    "modal": "api",
    "check": "api",
    "read_params": "api",
    "SimulationFailed": "api",
    "FitInterrupted": "fitting",
    "render_report": "report",
    "run_batch": "batch",
}

__all__ = ["ConfigError", "DataError", "TbmcalError", "TbmcalWarning", "__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tbmcal' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
