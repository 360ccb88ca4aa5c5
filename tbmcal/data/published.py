"""Published per-sensor target values (e.g. RMS acceleration from a paper) from YAML or CSV."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..exceptions import DataError
from .files import check_file, file_sha256
from .units import normalize_unit


@dataclass(frozen=True)
class PublishedValues:
    """Published target values per sensor (e.g. RMS acceleration) and their units."""

    values: dict[str, float]
    units: str | None
    metric: str
    source: str
    sha256: str


def read_published(path: str | Path, *, metric: str = "rms") -> PublishedValues:
    """Read published per-sensor values from YAML or CSV.

    YAML: ``{units: g, rms: {cutterhead_axial: 0.3533, ...}}`` or a flat ``{sensor: value}``.
    CSV: a header with ``sensor`` and ``rms`` (or ``value``) columns and optionally ``units``.
    """
    path = Path(path)
    check_file(path)
    src = str(path)
    sha = file_sha256(path)
    units: str | None = None
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as e:
            raise DataError(f"cannot parse YAML: {e}", file=src) from None
        if not isinstance(doc, Mapping):
            raise DataError(f"expected a mapping, found {type(doc).__name__}", file=src)
        units = doc.get("units")
        raw = doc.get(metric, {k: v for k, v in doc.items() if k != "units"})
        if not isinstance(raw, Mapping):
            raise DataError(
                f"expected a mapping of sensor: value, found {raw!r}", key=metric, file=src
            )
        items = list(raw.items())
    elif path.suffix.lower() in (".csv", ".txt"):
        try:
            df = pd.read_csv(path)
        except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as e:
            raise DataError(f"cannot parse as CSV: {e}", file=src) from None
        cols = {c.strip().lower(): c for c in df.columns}
        vcol = cols.get(metric) or cols.get("value")
        if "sensor" not in cols or vcol is None:
            raise DataError(
                f"expected columns 'sensor' and '{metric}' (or 'value'), found "
                f"{', '.join(map(str, df.columns))}",
                file=src,
            )
        if "units" in cols:
            us = sorted(set(df[cols["units"]].dropna().astype(str)))
            if len(us) > 1:
                raise DataError(
                    f"mixed units {us}; give one unit for all sensors", key="units", file=src
                )
            units = us[0] if us else None
        items = list(zip(df[cols["sensor"]].astype(str), df[vcol], strict=True))
    else:
        raise DataError(
            f"unsupported file type '{path.suffix}' for published values; use .yaml or .csv",
            file=src,
        )
    values: dict[str, float] = {}
    for name, v in items:
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = math.nan
        if not math.isfinite(x) or x <= 0:
            raise DataError(f"expected a positive number, found {v!r}", key=str(name), file=src)
        values[str(name)] = x
    if units is not None and normalize_unit(str(units)) is None:
        raise DataError(f"unknown unit {units!r}", key="units", file=src)
    return PublishedValues(
        values, None if units is None else normalize_unit(str(units)), metric, src, sha
    )
