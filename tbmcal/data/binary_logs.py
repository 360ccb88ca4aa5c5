"""Binary log readers: Parquet (pyarrow), MATLAB .mat v5 (scipy) and v7.3 (HDF5, h5py), NI TDMS
(npTDMS) -> Record. The optional libraries are imported when a file needs them."""

from __future__ import annotations

import importlib
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import suggestion
from ..exceptions import DataError
from .files import check_file
from .record import Record
from .timebase import ReadOptions, assemble_record, column_floats, header_unit


def _optional(module: str, what: str, package: str, extra: str, src: str) -> Any:
    """Import the optional library a format needs, or say which extra installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise DataError(
            f"reading {what} needs {package}: pip install 'tbmcal[{extra}]'", file=src
        ) from None


# --------------------------------------------------------------------------- Parquet


def read_parquet(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read a Parquet table (one column per channel); field metadata ``unit`` sets units."""
    opts = opts or ReadOptions()
    path = Path(path)
    check_file(path)
    src = str(path)
    pq = _optional("pyarrow.parquet", "Parquet", "pyarrow", "parquet", src)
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
    table = {str(c): column_floats(df[c], str(c), src) for c in df.columns}
    md = tab.schema.metadata or {}
    meta = {k.decode(): v.decode("utf-8", "replace") for k, v in md.items() if k != b"pandas"}
    return assemble_record(table, units, path=path, opts=opts, fmt="parquet", metadata=meta)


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
    check_file(path)
    src = str(path)
    if _is_mat73(path):
        h5py = _optional("h5py", "MATLAB v7.3 files", "h5py", "hdf5", src)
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
    return assemble_record(
        cols, units, path=path, opts=opts, fmt=fmt, metadata=meta, notes=tuple(notes)
    )


# --------------------------------------------------------------------------- TDMS


def read_tdms(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read an NI TDMS file (needs npTDMS).

    Channels are named by their channel name, or ``group/channel`` when a name occurs in
    several groups; ``group`` selects one group. Units come from ``unit_string``; the time
    from ``wf_increment``/``wf_start_offset`` unless a time option is given.
    """
    opts = opts or ReadOptions()
    path = Path(path)
    check_file(path)
    src = str(path)
    TdmsFile = _optional("nptdms", "TDMS", "npTDMS", "tdms", src).TdmsFile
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
        table[name] = column_floats(data, name, src)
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
    return assemble_record(
        table, units, path=path, opts=opts, fmt="tdms", wf_time=wf_time, metadata=meta, groups=grp
    )
