"""Published per-sensor target values (e.g. RMS acceleration from a paper) from YAML or CSV."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


# -- published modes (a modal survey's table) ----------------------------------------------------
@dataclass(frozen=True)
class PublishedMode:
    """One published natural frequency (Hz), its label, and optionally its shape at named
    sensors ({sensor: value}, any scale; empty: frequency only)."""

    frequency_hz: float
    label: str
    shape: dict[str, float]


#: keys of one published mode
MODE_KEYS = ("frequency_hz", "label", "shape")


def parse_modes(items: object, key: str, *, file: str | None = None) -> tuple[PublishedMode, ...]:
    """A table of published modes from plain data: a non-empty list of ``{frequency_hz,
    label, shape: {sensor: value}}`` (label default ``mode N``, N its place in the table).
    ConfigError (DataError when ``file`` is given) naming ``key[i].field`` otherwise."""
    from .._validate import check_keys
    from ..exceptions import ConfigError

    def fail(msg: str, k: str) -> None:
        if file is not None:
            raise DataError(msg, key=k, file=file)
        raise ConfigError(msg, key=k)

    if isinstance(items, (str, bytes, Mapping)) or not isinstance(items, list) or not items:
        fail(f"expected a non-empty list of {{frequency_hz, label, shape}}, found {items!r}", key)
    out: list[PublishedMode] = []
    m: Any
    for i, m in enumerate(items):  # type: ignore[arg-type]
        k = f"{key}[{i}]"
        if not isinstance(m, Mapping):
            fail(f"expected a mapping {{frequency_hz, label, shape}}, found {m!r}", k)
        try:
            check_keys(m, k, MODE_KEYS, required=("frequency_hz",))
        except ConfigError as exc:
            fail(exc.message, exc.key or k)
        f = _positive(m["frequency_hz"])
        if f is None:
            fail(f"expected a frequency > 0 in Hz, found {m['frequency_hz']!r}",
                 f"{k}.frequency_hz")  # fmt: skip
        label = m.get("label")
        label = f"mode {i + 1}" if label is None or label == "" else label
        if not isinstance(label, str):
            fail(f"expected a text label, found {label!r}", f"{k}.label")
        if any(p.label == label for p in out):
            fail(f"duplicate mode label '{label}'", f"{k}.label")
        raw = m.get("shape") or {}
        if not isinstance(raw, Mapping):
            fail(f"expected {{sensor: value}}, found {raw!r}", f"{k}.shape")
        shape: dict[str, float] = {}
        for s, v in raw.items():
            x = _finite(v)
            if x is None:
                fail(f"expected a number, found {v!r}", f"{k}.shape.{s}")
            shape[str(s)] = float(x)  # type: ignore[arg-type]
        if shape and not any(abs(v) > 0 for v in shape.values()):
            fail("a shape needs at least one non-zero value", f"{k}.shape")
        out.append(PublishedMode(float(f), str(label), shape))  # type: ignore[arg-type]
    return tuple(out)


def _finite(v: object) -> float | None:
    if isinstance(v, bool):
        return None
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _positive(v: object) -> float | None:
    x = _finite(v)
    return x if x is not None and x > 0 else None


def read_published_modes(path: str | Path) -> tuple[PublishedMode, ...]:
    """Published modes from a file: YAML ``{modes: [{frequency_hz, label, shape}, ...]}`` (or
    the bare list), or CSV with a ``frequency_hz`` column, optionally ``label`` and one
    ``shape.SENSOR`` column per sensor (an empty cell: not given for that mode)."""
    path = Path(path)
    check_file(path)
    src = str(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as e:
            raise DataError(f"cannot parse YAML: {e}", file=src) from None
        if isinstance(doc, Mapping):
            if set(doc) != {"modes"}:
                raise DataError(f"expected a mapping {{modes: [...]}}, found keys "
                                f"{', '.join(map(str, doc))}", file=src)  # fmt: skip
            return parse_modes(doc["modes"], "modes", file=src)
        return parse_modes(doc, "modes", file=src)
    if path.suffix.lower() in (".csv", ".txt"):
        try:
            df = pd.read_csv(path)
        except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as e:
            raise DataError(f"cannot parse as CSV: {e}", file=src) from None
        cols = {str(c).strip(): c for c in df.columns}
        if "frequency_hz" not in cols:
            raise DataError(f"expected a column 'frequency_hz', found "
                            f"{', '.join(map(str, df.columns))}", file=src)  # fmt: skip
        extra = [c for c in cols if c not in ("frequency_hz", "label")
                 and not c.startswith("shape.")]  # fmt: skip
        if extra:
            raise DataError(f"unknown column '{extra[0]}'; expected frequency_hz, label and "
                            "shape.SENSOR columns", file=src)  # fmt: skip
        rows = []
        for _, r in df.iterrows():
            row: dict[str, object] = {"frequency_hz": r[cols["frequency_hz"]]}
            if "label" in cols and isinstance(r[cols["label"]], str):
                row["label"] = r[cols["label"]]
            shape = {c[len("shape."):]: r[cols[c]] for c in cols if c.startswith("shape.")
                     and not pd.isna(r[cols[c]])}  # fmt: skip
            if shape:
                row["shape"] = shape
            rows.append(row)
        return parse_modes(rows, "rows", file=src)
    raise DataError(
        f"unsupported file type '{path.suffix}' for published modes; use .yaml or .csv",
        file=src,
    )
