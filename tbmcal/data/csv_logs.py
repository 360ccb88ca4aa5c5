"""The CSV reader: delimited text logs (any delimiter, metadata lines, header units) and the
Xsens export format -> Record."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, DataError
from .csv_sniff import CsvLayout, sniff_csv, split_fields
from .files import check_file, file_sha256
from .record import Record
from .timebase import ReadOptions, assemble_record, column_floats, header_unit

_XSENS_DATA_PREFIXES = ("Acc_", "FreeAcc_", "Gyr_", "Mag_")
_XSENS_UNITS = {
    "Acc_": "m/s2",
    "FreeAcc_": "m/s2",
    "Gyr_": "deg/s",
    "Euler_": "deg",
    "PacketCounter": "count",
}


def _pandas_csv(path: Path, lay: CsvLayout, names: list[str] | None) -> pd.DataFrame:
    """pandas C engine (measured faster than the pyarrow engine for numeric logs here)."""
    skip = lay.header_line if lay.header_line is not None else lay.data_line
    kw: dict[str, Any] = {"header": 0 if lay.header_line is not None else None}
    if skip:
        kw["skiprows"] = skip
    if lay.encoding != "utf-8":
        kw["encoding"] = lay.encoding
    if names is not None:
        kw["names"] = names
    kw["sep"] = r"\s+" if lay.delimiter == " " else lay.delimiter
    if lay.decimal != ".":
        kw["decimal"] = lay.decimal
    return pd.read_csv(path, engine="c", **kw)


def _check_header(lay: CsvLayout, path: Path, src: str) -> None:
    """A column name given twice in the header is an error naming it (pandas would rename
    the second one 'A1.1' and the config would silently read the first)."""
    with open(path, encoding=lay.encoding, errors="replace") as f:
        for _ in range(lay.header_line):
            f.readline()
        line = f.readline().rstrip("\r\n").lstrip("\ufeff")
    fields = [c.strip().strip('"').strip() for c in split_fields(line, lay.delimiter)]
    seen: dict[str, int] = {}
    for i, c in enumerate(fields):
        if c and c in seen:
            raise DataError(
                f"column '{c}' appears twice in the header (columns {seen[c] + 1} and {i + 1}, "
                f"file line {lay.header_line + 1}); give each column its own name",
                key=c,
                file=src,
            )
        seen[c] = i


def _xsens_units(name: str) -> str:
    for p, u in _XSENS_UNITS.items():
        if name.startswith(p):
            return u
    return ""


def read_csv(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read a delimited text log (delimiter, metadata lines and header detected).

    Lines before the header (``sep=,``, ``Key:,value``) become ``Record.metadata``; a
    ``StartTime`` entry becomes ``Record.start_time``. Without a header the columns are named
    by ``columns`` or ``col0, col1, ...``. Units come from brackets in the header
    (``T1_z [g]``).

    Xsens format rules (a header with ``PacketCounter`` and ``SampleTimeFine``): time is
    ``SampleTimeFine`` in µs (its 32-bit wrap-around is unwrapped); ``Acc_*`` and
    ``FreeAcc_*`` are m/s², ``Gyr_*`` deg/s, ``Euler_*`` deg, ``PacketCounter`` count; a
    first data row whose ``Acc_*``/``Gyr_*`` values are all exactly 0 is the device's
    initialisation packet, not a sample, and is dropped (stated in ``Record.notes``).
    """
    opts = opts or ReadOptions()
    path = Path(path)
    check_file(path)
    src = str(path)
    sha = file_sha256(path)
    lay = sniff_csv(path, opts.delimiter)
    names = list(opts.columns) if opts.columns else None
    if names is not None and len(names) != lay.n_fields:
        raise ConfigError(
            f"{len(names)} column names given but the file has {lay.n_fields} columns",
            key=f"{opts.key}.columns",
        )
    if names is None and lay.header_line is None:
        names = [f"col{i}" for i in range(lay.n_fields)]
    try:
        df = _pandas_csv(path, lay, names)
    except (pd.errors.ParserError, UnicodeDecodeError) as e:
        raise DataError(f"cannot parse as CSV: {e}", file=src) from None
    if lay.header_line is not None and names is None:
        _check_header(lay, path, src)
    df.columns = [str(c).strip() for c in df.columns]
    dup = [c for c, k in Counter(df.columns).items() if k > 1]
    if dup:
        raise DataError(f"duplicate column names: {', '.join(dup)}", file=src)
    notes: list[str] = []
    for c in list(df.columns):
        if c.startswith("Unnamed: ") and df[c].isna().all():
            df = df.drop(columns=c)
            notes.append(f"empty unnamed column '{c}' (a trailing delimiter) ignored")
    first = None
    if lay.data_line is not None and not lay.blank_before_data:
        first = lay.data_line + 1
    table = {c: column_floats(df[c], c, src, first) for c in df.columns}
    units = {c: header_unit(c) for c in table}
    default_time = default_scale = None
    fmt = "csv"
    cols = list(table)
    if "PacketCounter" in cols and "SampleTimeFine" in cols:
        fmt = "csv-xsens"
        default_time, default_scale = "SampleTimeFine", 1e-6
        units = {c: units[c] or _xsens_units(c) for c in cols}
        data_cols = [c for c in cols if c.startswith(_XSENS_DATA_PREFIXES)]
        if data_cols and len(df) > 1 and all(table[c][0] == 0.0 for c in data_cols):
            table = {c: v[1:] for c, v in table.items()}
            notes.append(
                "Xsens: first data row (all-zero Acc_/Gyr_ initialisation packet) is not a "
                "sample and was dropped"
            )
        stf = table["SampleTimeFine"]
        wraps = np.flatnonzero(np.diff(stf) < -(2.0**31))
        if wraps.size:
            stf = stf.copy()
            for i in wraps:
                stf[i + 1 :] += 2.0**32
            table["SampleTimeFine"] = stf
            notes.append(f"Xsens: SampleTimeFine 32-bit wrap-around unwrapped at {wraps.size} rows")
    meta = dict(lay.metadata)
    start_time = next((v for k, v in meta.items() if k.lower() == "starttime"), None)
    return assemble_record(
        table,
        units,
        path=path,
        opts=opts,
        fmt=fmt,
        default_time=default_time,
        default_scale=default_scale,
        sha=sha,
        metadata=meta,
        start_time=start_time,
        notes=tuple(notes),
    )
