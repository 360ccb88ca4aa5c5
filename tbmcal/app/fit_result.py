"""What ``tbmcal.fit`` returns: a frozen :class:`FitResult` with one :class:`Estimate` per
calibrated parameter."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import pandas as pd

from ..calibration.result import OptimizeResult
from ..rundir_schema import FitRecord, ParameterRecord

__all__ = ["Estimate", "FitResult"]


@dataclass(frozen=True, kw_only=True)
class Estimate:
    """One calibrated parameter, in SI units (as fit.json's ``parameters.NAME``).

    value: the calibrated value; bounds: (lo, hi); at_bound / determined: from the
    identifiability analysis (None when it did not run: a fixed parameter or a failed fit);
    interval: the 95 % interval (lo, hi) and std its standard deviation, when the uncertainty
    analysis gave one; one_sided: ``lower`` / ``upper`` when the interval reaches that bound.
    """

    value: float
    bounds: tuple[float, float]
    at_bound: bool | None = None
    determined: bool | None = None
    interval: tuple[float, float] | None = None
    std: float | None = None
    one_sided: str | None = None
    scale: str = "linear"
    fixed: bool = False

    @classmethod
    def from_record(cls, p: ParameterRecord | Mapping[str, Any]) -> Estimate:
        """The estimate that fit.json's ``parameters.NAME`` entry describes."""
        lo_95, hi_95 = p.get("interval_95") or (None, None)
        interval = None
        if lo_95 is not None and hi_95 is not None and math.isfinite(lo_95 + hi_95):
            interval = (float(lo_95), float(hi_95))
        std = p.get("std")
        lo, hi = p["bounds"]
        return cls(
            value=float(p["value"]),
            bounds=(float(lo), float(hi)),
            at_bound=p.get("at_bound"),
            determined=p.get("determined"),
            interval=interval,
            std=None if std is None else float(std),
            one_sided=p.get("one_sided"),
            scale=str(p.get("scale", "linear")),
            fixed=bool(p.get("fixed", False)),
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class FitResult:
    """The outcome of one fit.

    run_dir: where its files are (None with ``write=False``); parameters: one Estimate per
    calibrated parameter; objective_before / objective_after: the objective at the initial
    and at the calibrated values; errors: errors.csv as a DataFrame; optimize: the optimizer's
    result with ``parameters`` filled (None when nothing ran: ``resume`` on a finished fit);
    summary: fit.json as written; note: what the caller is told when nothing was done.
    """

    run_dir: Path | None
    parameters: Mapping[str, Estimate]
    objective_before: float
    objective_after: float
    errors: pd.DataFrame
    optimize: OptimizeResult | None
    summary: FitRecord
    note: str = ""

    @classmethod
    def from_summary(
        cls,
        summary: FitRecord,
        errors: pd.DataFrame,
        *,
        run_dir: Path | None,
        optimize: OptimizeResult | None = None,
        note: str = "",
    ) -> FitResult:
        """A FitResult from fit.json's content (``summary``) and errors.csv's table."""
        estimates = {k: Estimate.from_record(p) for k, p in summary["parameters"].items()}
        return cls(
            run_dir=run_dir,
            parameters=MappingProxyType(estimates),
            objective_before=float(summary["objective_before"]),
            objective_after=float(summary["objective_after"]),
            errors=errors,
            optimize=optimize,
            summary=summary,
            note=note,
        )

    @property
    def values(self) -> dict[str, float]:
        """The calibrated values by name (SI), as ``params=`` of simulate/modal take them."""
        return {k: e.value for k, e in self.parameters.items()}

    @property
    def status(self) -> str:
        """ok | failed (fit.json's ``status``)."""
        return self.summary["status"]
