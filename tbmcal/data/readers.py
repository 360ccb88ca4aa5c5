"""Readers: CSV, Parquet, MATLAB .mat (v5 and v7.3), NI TDMS and published values -> Record.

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

import hashlib
import math
import re
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._validate import nearest, suggestion
from ..exceptions import ConfigError, DataError
from .record import Record, make_record
from .units import normalize_unit

TIME_SCALES = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9, "min": 60.0}
_TIME_NAMES = ("time", "t", "time_s", "times", "timestamp", "zeit", "time_sec", "seconds")
EXTENSIONS = {
    ".csv": "csv",
    ".txt": "csv",
    ".tsv": "csv",
    ".dat": "csv",
    ".parquet": "parquet",
    ".pq": "parquet",
    ".mat": "mat",
    ".tdms": "tdms",
}
_XSENS_DATA_PREFIXES = ("Acc_", "FreeAcc_", "Gyr_", "Mag_")
_XSENS_UNITS = {
    "Acc_": "m/s2",
    "FreeAcc_": "m/s2",
    "Gyr_": "deg/s",
    "Euler_": "deg",
    "PacketCounter": "count",
}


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


# --------------------------------------------------------------------------- helpers


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _check_file(path: Path) -> None:
    src = str(path)
    if not path.exists():
        raise DataError("file not found", file=src)
    if path.is_dir():
        raise DataError("expected a file, found a directory", file=src)
    if path.stat().st_size == 0:
        raise DataError("the file is empty (0 bytes)", file=src)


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


def _to_float(values: Any, name: str, source: str, first_line: int | None = None) -> np.ndarray:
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
            f"non-numeric value {s.iloc[i]!r} at data row {i} (0-based)"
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
        f"column '{name}' not found; {hint}available: {', '.join(names)}", key=key, file=source
    )


def _assemble(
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
                f"give {key}.time_column or {key}.sample_rate_hz; columns: {', '.join(names)}",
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


# --------------------------------------------------------------------------- CSV


@dataclass
class _CsvLayout:
    delimiter: str
    decimal: str
    header_line: int | None  # 0-based file line of the header, None when headerless
    data_line: int
    n_fields: int
    encoding: str
    metadata: dict[str, str] = field(default_factory=dict)
    blank_before_data: bool = False  # blank lines inside the data shift the line numbers


_CANDIDATES = (",", ";", "\t", "|", " ")


def _split(line: str, delim: str) -> list[str]:
    return line.split() if delim == " " else line.split(delim)


def _is_number(s: str, decimal: str) -> bool:
    s = s.strip().strip('"')
    if not s:
        return True  # an empty field is a missing value, checked later
    if decimal == ",":
        s = s.replace(",", ".")
    try:
        float(s)
    except ValueError:
        return False
    return True


def _utf16(head: bytes) -> str | None:
    """The UTF-16 codec of a file's first bytes: its byte-order mark, else ASCII-range text
    with a NUL in every other byte (little or big endian); None for anything else."""
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "utf-16"
    n = min(len(head), 4096) // 2 * 2
    if n < 8:
        return None
    even, odd = head[0:n:2], head[1:n:2]
    if odd.count(0) > 0.95 * len(odd) and even.count(0) < 0.05 * len(even):
        return "utf-16-le"
    if even.count(0) > 0.95 * len(even) and odd.count(0) < 0.05 * len(odd):
        return "utf-16-be"
    return None


def _sniff_csv(path: Path, delimiter: str | None) -> _CsvLayout:
    src = str(path)
    limit = 1 << 18
    with open(path, "rb") as f:
        head = f.read(limit)
    if not head.strip():
        raise DataError("the file is empty (only whitespace)", file=src)
    binary = DataError(
        "this is not a text (CSV) file: it contains binary bytes; check the file and its extension",
        file=src,
    )
    utf16 = _utf16(head)
    if utf16 is None and b"\x00" in head:
        raise binary
    encoding = "utf-8"
    if utf16 is not None:  # a spreadsheet's "Unicode text" export
        encoding = utf16
        text = head[: len(head) // 2 * 2].decode(utf16, errors="ignore")
        if len(head) == limit:
            text = text[:-1]  # possibly half a surrogate pair
        if text.startswith("\ufeff"):
            text = text[1:]
        if "\x00" in text:
            raise DataError(
                f"this looks like a UTF-16 text file ({utf16}) but holds NUL characters; "
                "save it again as UTF-8 CSV",
                file=src,
            )
    else:
        try:
            text = head.decode("utf-8")
        except UnicodeDecodeError as e:
            if e.start < len(head) - 4:
                encoding = "latin-1"
                text = head.decode("latin-1")
            else:
                text = head[: e.start].decode("utf-8")
    ctrl = sum(1 for c in text if ord(c) < 32 and c not in "\r\n\t\f\v")
    if ctrl > 0.01 * len(text):
        raise binary
    if text.startswith("\ufeff"):
        text = text[1:]
        encoding = "utf-8-sig"
    lines = text.split("\n")
    if len(head) == limit:
        lines = lines[:-1]  # possibly truncated
    lines = [ln.rstrip("\r") for ln in lines]
    start = 0
    m = re.match(r"^\s*sep=(.)\s*$", lines[0]) if lines else None
    if m:
        delimiter = delimiter or m.group(1)
        start = 1
    body = [ln for ln in lines[start:] if ln.strip()]
    tail = body[len(body) // 2 :] or body

    def decimal_for(d: str) -> str:
        if d == ",":
            return "."
        sample = [f for ln in tail[:50] for f in _split(ln, d)]
        comma = any(re.fullmatch(r"\s*[+-]?\d+,\d+([eE][+-]?\d+)?\s*", f) for f in sample)
        return "," if comma and not any("." in f for f in sample) else "."

    if delimiter is None:
        best: tuple[float, str] | None = None
        for d in _CANDIDATES:
            counts = Counter(len(_split(ln, d)) for ln in tail)
            nf, hits = counts.most_common(1)[0]
            if nf < 2:
                continue
            dec = decimal_for(d)
            fields = [f for ln in tail[:50] for f in _split(ln, d)]
            numeric = sum(_is_number(f, dec) for f in fields) / max(len(fields), 1)
            score = hits / len(tail) * numeric
            if best is None or score > best[0] + 1e-9:
                best = (score, d)
        delimiter = best[1] if best else ","
    counts = Counter(len(_split(ln, delimiter)) for ln in tail)
    n_fields = counts.most_common(1)[0][0]
    decimal = decimal_for(delimiter)

    def is_data(ln: str) -> bool:
        fs = _split(ln, delimiter)
        return len(fs) == n_fields and all(_is_number(f, decimal) for f in fs)

    data_line = None
    for i in range(start, len(lines)):
        if not lines[i].strip() or not is_data(lines[i]):
            continue
        window = [ln for ln in lines[i : i + 6] if ln.strip()]
        if all(is_data(ln) for ln in window):
            data_line = i
            break
    if data_line is None:
        raise DataError(
            f"no rows of numbers found (delimiter {delimiter!r}, {n_fields} fields per row); "
            "expected a header line followed by numeric rows",
            file=src,
        )
    header_line = None
    j = data_line - 1
    while j >= start and not lines[j].strip():
        j -= 1
    if j >= start and len(_split(lines[j], delimiter)) == n_fields and not is_data(lines[j]):
        header_line = j
    meta: dict[str, str] = {}
    for ln in lines[start : header_line if header_line is not None else data_line]:
        if not ln.strip():
            continue
        parts = _split(ln, delimiter)
        k = parts[0].strip().rstrip(":").strip()
        meta[k or ln.strip()] = delimiter.join(parts[1:]).strip() if len(parts) > 1 else ""
    rest = lines[data_line:]
    while rest and not rest[-1].strip():
        rest = rest[:-1]
    blank = any(not ln.strip() for ln in rest)
    return _CsvLayout(delimiter, decimal, header_line, data_line, n_fields, encoding, meta, blank)


def _pandas_csv(path: Path, lay: _CsvLayout, names: list[str] | None) -> pd.DataFrame:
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


def _check_header(lay: _CsvLayout, path: Path, src: str) -> None:
    """A column name given twice in the header is an error naming it (pandas would rename
    the second one 'A1.1' and the config would silently read the first)."""
    with open(path, encoding=lay.encoding, errors="replace") as f:
        for _ in range(lay.header_line):
            f.readline()
        line = f.readline().rstrip("\r\n").lstrip("\ufeff")
    fields = [c.strip().strip('"').strip() for c in _split(line, lay.delimiter)]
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
    _check_file(path)
    src = str(path)
    sha = file_sha256(path)
    lay = _sniff_csv(path, opts.delimiter)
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
    table = {c: _to_float(df[c], c, src, first) for c in df.columns}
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
    return _assemble(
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


# --------------------------------------------------------------------------- Parquet


def read_parquet(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read a Parquet table (one column per channel); field metadata ``unit`` sets units."""
    opts = opts or ReadOptions()
    path = Path(path)
    _check_file(path)
    src = str(path)
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise DataError(
            "reading Parquet needs pyarrow: pip install 'tbmcal[parquet]'", file=src
        ) from None
    try:
        tab = pq.read_table(path)
    except Exception as e:  # pyarrow raises several types for a corrupt file
        raise DataError(f"cannot read as Parquet: {e}", file=src) from None
    units: dict[str, str] = {}
    for f in tab.schema:
        md = f.metadata or {}
        u = md.get(b"unit") or md.get(b"units") or b""
        units[f.name] = u.decode("utf-8", "replace") or header_unit(f.name)
    df = tab.to_pandas()
    table = {str(c): _to_float(df[c], str(c), src) for c in df.columns}
    md = tab.schema.metadata or {}
    meta = {k.decode(): v.decode("utf-8", "replace") for k, v in md.items() if k != b"pandas"}
    return _assemble(table, units, path=path, opts=opts, fmt="parquet", metadata=meta)


# --------------------------------------------------------------------------- MATLAB


def _arrays_to_table(arrays: dict[str, np.ndarray], src: str) -> tuple[dict, dict, list]:
    """Numeric vectors (and sample-by-channel matrices) of the common length -> columns."""
    cols: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {}
    notes: list[str] = []
    vecs: dict[str, np.ndarray] = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        if not (np.issubdtype(a.dtype, np.number) or a.dtype == bool) or a.ndim > 2:
            notes.append(f"variable '{name}' ({a.dtype}, shape {a.shape}) is not a channel")
            continue
        if a.size == 1:
            meta[name] = a.item()
            continue
        vecs[name] = a
    lengths = Counter(max(a.shape) for a in vecs.values())
    if not lengths:
        raise DataError("no numeric vectors (channels) in the file", file=src)
    n = lengths.most_common(1)[0][0]
    for name, a in vecs.items():
        if max(a.shape) != n:
            notes.append(f"variable '{name}' (shape {a.shape}) is not {n} samples long: ignored")
            continue
        if a.ndim == 1 or 1 in a.shape:
            cols[name] = a.ravel()
        else:
            m = a if a.shape[0] == n else a.T
            for j in range(m.shape[1]):
                cols[f"{name}_{j + 1}"] = m[:, j]
    return cols, meta, notes


def _is_mat73(path: Path) -> bool:
    with open(path, "rb") as f:
        head = f.read(520)
    return (
        head[:10] == b"MATLAB 7.3"
        or head[512:520] == b"\x89HDF\r\n\x1a\n"
        or (head[:8] == b"\x89HDF\r\n\x1a\n")
    )


def read_mat(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read a MATLAB .mat file: v5 (scipy.io) or v7.3 (HDF5, needs h5py).

    Each numeric vector of the common (most frequent) length is a channel; an n-by-k matrix
    gives channels ``name_1 .. name_k``; scalars go to ``Record.metadata``; other variables
    are listed in ``Record.notes``.
    """
    opts = opts or ReadOptions()
    path = Path(path)
    _check_file(path)
    src = str(path)
    if _is_mat73(path):
        try:
            import h5py
        except ImportError:
            raise DataError(
                "reading MATLAB v7.3 files needs h5py: pip install 'tbmcal[hdf5]'", file=src
            ) from None
        arrays: dict[str, np.ndarray] = {}
        try:
            with h5py.File(path, "r") as f:
                for name, obj in f.items():
                    if name.startswith("#") or not isinstance(obj, h5py.Dataset):
                        continue
                    cls = obj.attrs.get("MATLAB_class", b"")
                    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
                    if cls in ("char", "cell", "struct"):
                        continue
                    arrays[name] = np.asarray(obj[()]).T  # MATLAB is column-major
        except OSError as e:
            raise DataError(f"cannot read as MATLAB v7.3 (HDF5): {e}", file=src) from None
        fmt = "mat73"
    else:
        import scipy.io

        try:
            raw = scipy.io.loadmat(path)
        except (ValueError, TypeError, OSError, NotImplementedError) as e:
            raise DataError(f"cannot read as a MATLAB .mat file: {e}", file=src) from None
        arrays = {k: v for k, v in raw.items() if not k.startswith("__")}
        fmt = "mat5"
    cols, meta, notes = _arrays_to_table(arrays, src)
    units = {c: "" for c in cols}
    return _assemble(cols, units, path=path, opts=opts, fmt=fmt, metadata=meta, notes=tuple(notes))


# --------------------------------------------------------------------------- TDMS


def read_tdms(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read an NI TDMS file (needs npTDMS).

    Channels are named by their channel name, or ``group/channel`` when a name occurs in
    several groups; ``group`` selects one group. Units come from ``unit_string``; the time
    from ``wf_increment``/``wf_start_offset`` unless a time option is given.
    """
    opts = opts or ReadOptions()
    path = Path(path)
    _check_file(path)
    src = str(path)
    try:
        from nptdms import TdmsFile
    except ImportError:
        raise DataError("reading TDMS needs npTDMS: pip install 'tbmcal[tdms]'", file=src) from None
    try:
        f = TdmsFile.read(path)
    except Exception as e:  # npTDMS raises several types for a corrupt file
        raise DataError(f"cannot read as TDMS: {e}", file=src) from None
    groups = f.groups()
    if opts.group is not None:
        names = [g.name for g in groups]
        if opts.group not in names:
            raise DataError(
                f"group '{opts.group}' not found; {suggestion(opts.group, names)}",
                key=f"{opts.key}.group",
                file=src,
            )
        groups = [g for g in groups if g.name == opts.group]
    chans = [(g.name, c) for g in groups for c in g.channels()]
    if not chans:
        raise DataError("the TDMS file has no channels", file=src)
    counts = Counter(c.name for _, c in chans)
    table: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    grp: dict[str, str] = {}
    incs: dict[str, tuple[float, float]] = {}
    for gname, c in chans:
        name = c.name if counts[c.name] == 1 else f"{gname}/{c.name}"
        data = c[:]
        table[name] = _to_float(data, name, src)
        units[name] = str(c.properties.get("unit_string", "") or "")
        grp[name] = gname
        if "wf_increment" in c.properties:
            incs[name] = (
                float(c.properties["wf_increment"]),
                float(c.properties.get("wf_start_offset", 0.0)),
            )
    lengths = {k: v.size for k, v in table.items()}
    if len(set(lengths.values())) > 1:
        listing = ", ".join(f"{k}: {n}" for k, n in lengths.items())
        raise DataError(
            f"channels have different lengths (different sample rates per group?): {listing}; "
            f"select one group with {opts.key}.group",
            file=src,
        )
    wf_time = None
    if incs and len(incs) == len(table) and len(set(incs.values())) == 1:
        inc, off = next(iter(incs.values()))
        n = next(iter(lengths.values()))
        wf_time = off + inc * np.arange(n, dtype=np.float64)
    elif incs and len(set(incs.values())) > 1:
        raise DataError(
            "channels have different wf_increment/wf_start_offset (sample rates); select one "
            f"group with {opts.key}.group",
            file=src,
        )
    meta = {k: str(v) for k, v in f.properties.items()}
    return _assemble(
        table, units, path=path, opts=opts, fmt="tdms", wf_time=wf_time, metadata=meta, groups=grp
    )


# --------------------------------------------------------------------------- dispatch


READERS = {"csv": read_csv, "parquet": read_parquet, "mat": read_mat, "tdms": read_tdms}


def read_record(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read any supported log by its extension (.csv .txt .tsv .dat .parquet .pq .mat .tdms)."""
    path = Path(path)
    fmt = EXTENSIONS.get(path.suffix.lower())
    if fmt is None:
        _check_file(path)
        raise DataError(
            f"unsupported file type '{path.suffix}'; supported: {', '.join(sorted(EXTENSIONS))}",
            file=str(path),
        )
    return READERS[fmt](path, opts)


def merge_records(records: Mapping[str, Record]) -> Record:
    """Join logs of one event recorded by separate devices (one file per sensor).

    Channels become ``prefix.column``; each file's time is taken from its first sample; the
    first record's time base is used and all are cut to the shortest length (their rates
    must agree within 0.1 %). Clock offsets between the devices remain: estimate them with
    ``align`` (cross-correlation) in the measurement config. Cuts are stated in ``notes``.
    """
    if not records:
        raise DataError("no files to merge")
    items = list(records.items())
    ref_name, ref = items[0]
    n = min(r.n_samples for _, r in items)
    chans: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    groups: dict[str, str] = {}
    notes: list[str] = []
    for prefix, r in items:
        if abs(r.sample_rate_hz / ref.sample_rate_hz - 1.0) > 1e-3:
            raise DataError(
                f"sample rate {r.sample_rate_hz:.6g} Hz differs from {ref.sample_rate_hz:.6g} Hz "
                f"of '{ref_name}' ({ref.source}); files to merge must share a rate",
                key=prefix,
                file=r.source,
            )
        if r.n_samples > n:
            notes.append(f"{prefix}: last {r.n_samples - n} samples cut to the common length {n}")
        notes.extend(f"{prefix}: {s}" for s in r.notes)
        for c, x in r.channels.items():
            chans[f"{prefix}.{c}"] = x[:n]
            units[f"{prefix}.{c}"] = r.units.get(c, "")
            groups[f"{prefix}.{c}"] = prefix
    t = ref.time[:n] - ref.time[0]
    digest = hashlib.sha256("".join(sorted(r.sha256 for _, r in items)).encode()).hexdigest()
    return make_record(
        t,
        chans,
        source=", ".join(r.source for _, r in items),
        sha256=digest,
        units=units,
        format="merged",
        time_column=ref.time_column,
        start_time=ref.start_time,
        metadata={p: r.metadata for p, r in items},
        notes=tuple(notes),
        groups=groups,
    )


# --------------------------------------------------------------------------- published values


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
    _check_file(path)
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
