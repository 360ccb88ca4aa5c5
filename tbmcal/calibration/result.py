"""The result of one optimisation: immutable, scipy-style field names, JSON round trip.

``x`` is in the optimizer's unit cube; ``parameters`` (filled by the caller that knows the
ParameterSpace) holds the physical values by name. Failing to converge is a ``status``, not an
exception.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = [
    "STATUS_ALL_FAILED",
    "STATUS_CALLBACK",
    "STATUS_CONVERGED",
    "STATUS_MAX_EVALS",
    "STATUS_STALLED",
    "OptimizeResult",
]

#: step size / tolerance reached (a local optimum to the requested resolution)
STATUS_CONVERGED = 0
#: the evaluation budget ran out first
STATUS_MAX_EVALS = 1
#: no improvement over ``stall`` iterations
STATUS_STALLED = 2
#: no evaluation gave a finite objective
STATUS_ALL_FAILED = 3
#: the callback asked to stop
STATUS_CALLBACK = 4


def _num_out(v: float) -> float | str:
    return v if math.isfinite(v) else repr(float(v))  # "inf", "-inf", "nan": strict JSON


def _num_in(v: Any) -> float:
    return float(v)  # float("inf") parses the strings written above


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """Outcome of ``Optimizer.minimize``.

    x: best point in the unit cube, read-only array (n,). fun: its objective (inf when every
    evaluation failed). nfev: evaluations spent (distinct points; resumed ones included).
    nit: iterations (optimizer-specific: exploratory batches, ask/tell batches, ...).
    success/status/message: see the STATUS_* constants. history: (nfev, best fun) after each
    iteration. optimizer: the name. info: optimizer-specific extras (JSON-able).
    parameters: physical values by name (empty unless the caller filled it).
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    success: bool
    status: int
    message: str
    optimizer: str = ""
    history: tuple[tuple[int, float], ...] = ()
    info: Mapping[str, Any] = field(default_factory=dict)
    parameters: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = np.array(self.x, dtype=float).reshape(-1)
        x.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "fun", float(self.fun))
        object.__setattr__(self, "nfev", int(self.nfev))
        object.__setattr__(self, "nit", int(self.nit))
        object.__setattr__(self, "success", bool(self.success))
        object.__setattr__(self, "status", int(self.status))
        object.__setattr__(self, "message", str(self.message))
        hist = tuple((int(n), float(f)) for n, f in self.history)
        object.__setattr__(self, "history", hist)
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))
        params = {str(k): float(v) for k, v in self.parameters.items()}
        object.__setattr__(self, "parameters", MappingProxyType(params))

    def replace(self, **changes: Any) -> OptimizeResult:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (non-finite numbers as the strings 'inf', 'nan')."""
        return {
            "x": [float(v) for v in self.x],
            "fun": _num_out(self.fun),
            "nfev": self.nfev,
            "nit": self.nit,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "optimizer": self.optimizer,
            "history": [[n, _num_out(f)] for n, f in self.history],
            "info": _jsonable(dict(self.info)),
            "parameters": dict(self.parameters),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OptimizeResult:
        """Inverse of ``to_dict``."""
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown OptimizeResult field(s): {sorted(unknown)}")
        kw = dict(d)
        kw["fun"] = _num_in(kw["fun"])
        kw["history"] = tuple((n, _num_in(f)) for n, f in kw.get("history", ()))
        return cls(**kw)

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)

    @classmethod
    def from_json(cls, text: str) -> OptimizeResult:
        return cls.from_dict(json.loads(text))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OptimizeResult):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self.to_json(sort_keys=True))

    def __repr__(self) -> str:
        x = np.array2string(self.x, precision=6)
        return (
            f"OptimizeResult(optimizer={self.optimizer!r}, fun={self.fun:.6g}, x={x}, "
            f"nfev={self.nfev}, nit={self.nit}, status={self.status}, message={self.message!r})"
        )


def _jsonable(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()]
    if isinstance(v, (str, bool)) or v is None:
        return v
    if isinstance(v, Sequence):
        return [_jsonable(x) for x in v]
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return _num_out(float(v))
    return str(v)
