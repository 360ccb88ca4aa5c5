"""The time base and columns of a log: ReadOptions and the rules every reader follows.

Time base of every reader (first rule that applies):

1. ``sample_rate_hz`` given: sample i is at i / rate (s); every column is a channel.
2. ``time_column`` given: that column, multiplied by ``time_scale``, is the time (s).
3. The format's own time: Xsens CSV ``SampleTimeFine`` (µs); TDMS waveform properties
   ``wf_increment`` / ``wf_start_offset``.
4. A column named ``time``, ``t``, ``time_s``, ``timestamp`` or ``zeit`` (any case, a unit in
   brackets such as ``time [ms]`` sets the scale).

Otherwise a DataError lists the columns and asks for one of the options.

``time_scale`` is the number of seconds per unit of the time column, or one of ``s``, ``ms``,
``us`` (``µs``), ``ns``, ``min``; default: the unit in the column header, else 1 (seconds).
A datetime column (Parquet, TDMS) becomes seconds since its first value.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._validate import nearest
from ..exceptions import ConfigError, DataError
from .files import excerpt, file_sha256, names_excerpt
from .record import Record, make_record

TIME_SCALES = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9, "min": 60.0}
_TIME_NAMES = ("time", "t", "time_s", "times", "timestamp", "zeit", "time_sec", "seconds")


@dataclass(frozen=True)
class ReadOptions:
    """How to find the time base in a file (see the module docstring)."""

    time_column: str | None = None
    sample_rate_hz: float | None = None
    time_scale: float | str | None = None
    delimiter: str | None = None
    columns: tuple[str, ...] | None = None  # names for a headerless CSV
    group: str | None = None  # TDMS group
    key: str = "measurement"  # config key prefix used in messages


def _time_scale(value: float | str | None, key: str, default: float = 1.0) -> float:
    if value is None:
        return default
    if isinstance(value, str):
        s = value.strip()
        if s in TIME_SCALES:
            return TIME_SCALES[s]
        try:
            value = float(s)
        except ValueError:
            raise ConfigError(
                f"expected seconds per unit (a number) or one of {', '.join(TIME_SCALES)}, "
                f"found {value!r}",
                key=f"{key}.time_scale",
            ) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ConfigError(
            f"expected a positive number of seconds per unit, found {value!r}",
            key=f"{key}.time_scale",
        )
    return float(value)


_BRACKET = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$")


def header_unit(name: str) -> str:
    """The unit in a column header such as ``T1_z [g]`` or ``time (ms)``, else ""."""
    m = _BRACKET.match(str(name))
    return m.group(2) if m else ""


def column_floats(values: Any, name: str, source: str, first_line: int | None = None) -> np.ndarray:
    """A column as float64; DataError at the first value that is not a number."""
    s = pd.Series(values)
    if pd.api.types.is_datetime64_any_dtype(s):
        ns = s.astype("int64").to_numpy()
        return (ns - ns[0]) * 1e-9
    if pd.api.types.is_bool_dtype(s) or pd.api.types.is_numeric_dtype(s):
        return s.to_numpy(dtype=np.float64, na_value=np.nan)
    num = pd.to_numeric(s, errors="coerce")
    bad = np.flatnonzero((s.notna() & num.isna()).to_numpy())
    if bad.size:
        i = int(bad[0])
        raise DataError(
            f"non-numeric value {excerpt(s.iloc[i])} at data row {i} (0-based)"
            + (f", file line {first_line + i}" if first_line is not None else "")
            + f"; {bad.size} such values; expected numbers",
            key=name,
            file=source,
        )
    return num.to_numpy(dtype=np.float64, na_value=np.nan)


def _find_time_column(names: list[str]) -> str | None:
    for n in names:
        base = _BRACKET.match(n)
        stem = (base.group(1) if base else n).strip().lower()
        if stem in _TIME_NAMES:
            return n
    return None


def _unknown_column(name: str, names: list[str], *, key: str, source: str) -> DataError:
    near = nearest(name, names)
    hint = f"did you mean '{near}'? " if near else ""
    return DataError(
        f"column '{name}' not found; {hint}available: {names_excerpt(names)}",
        key=key,
        file=source,
    )


def assemble_record(
    table: dict[str, np.ndarray],
    units: dict[str, str],
    *,
    path: Path,
    opts: ReadOptions,
    fmt: str,
    default_time: str | None = None,
    default_scale: float | None = None,
    wf_time: np.ndarray | None = None,
    sha: str | None = None,
    **kw: Any,
) -> Record:
    """Pick the time base (module docstring rules) and build the Record."""
    src = str(path)
    key = opts.key
    names = list(table)
    if opts.time_column is not None and opts.sample_rate_hz is not None:
        raise ConfigError(
            "give either time_column or sample_rate_hz, not both", key=f"{key}.sample_rate_hz"
        )
    time_col: str | None = None
    if opts.sample_rate_hz is not None:
        n = len(next(iter(table.values()))) if table else 0
        t = np.arange(n, dtype=np.float64) / float(opts.sample_rate_hz)
    elif opts.time_column is not None:
        if opts.time_column not in table:
            raise _unknown_column(opts.time_column, names, key=f"{key}.time_column", source=src)
        time_col = opts.time_column
    elif default_time is not None and default_time in table:
        time_col = default_time
    elif wf_time is not None:
        t = wf_time
    else:
        time_col = _find_time_column(names)
        if time_col is None:
            raise DataError(
                "no time column found (looked for a column named time, t, time_s, timestamp); "
                f"give {key}.time_column or {key}.sample_rate_hz; columns: "
                f"{names_excerpt(names)}",
                file=src,
            )
    if time_col is not None:
        unit = header_unit(time_col)
        default = TIME_SCALES.get(unit, default_scale if default_scale is not None else 1.0)
        if time_col == default_time and default_scale is not None:
            default = default_scale
        scale = _time_scale(opts.time_scale, key, default)
        t = table[time_col] * scale
        chans = {k: v for k, v in table.items() if k != time_col}
    else:
        chans = dict(table)
    return make_record(
        t,
        chans,
        source=src,
        sha256=sha or file_sha256(path),
        units=units,
        time_column=time_col,
        format=fmt,
        **kw,
    )
