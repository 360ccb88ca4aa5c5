"""Read any supported log by its extension (CSV/text, Parquet, MATLAB .mat, NI TDMS), and
merge the logs of one event recorded by separate devices.

The readers: :mod:`.csv_logs` (text), :mod:`.binary_logs` (Parquet, .mat, TDMS); the time base
they share: :mod:`.timebase`. :data:`READERS` is the registry of formats: a new format is a
module with its read function (``read(path, opts) -> Record``) and one
:func:`register_reader` line below; tests/data/test_reader_contract.py checks every one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import DataError
from .binary_logs import read_mat, read_parquet, read_tdms
from .csv_logs import read_csv
from .files import check_file
from .record import Record, make_record
from .timebase import ReadOptions

__all__ = ["READERS", "Reader", "extensions", "merge_records", "read_record", "register_reader"]


@dataclass(frozen=True)
class Reader:
    """A log format: its name, the file endings it reads (lower case, with the dot) and the
    function reading one file into a :class:`Record` (a DataError naming the file when the
    file is not such a log)."""

    name: str
    extensions: tuple[str, ...]
    read: Callable[[Path, ReadOptions | None], Record]


#: format name -> its Reader, filled by register_reader
READERS: dict[str, Reader] = {}


def register_reader(
    name: str, read: Callable[[Path, ReadOptions | None], Record], extensions: tuple[str, ...]
) -> Reader:
    """Register a log format read by ``read`` from files with these endings (``.csv``);
    ValueError when an ending belongs to another format. Returns the Reader."""
    ends = tuple(e.lower() for e in extensions)
    taken = {e: r.name for r in READERS.values() if r.name != name for e in r.extensions}
    clash = ", ".join(f"{e} is {taken[e]}'s" for e in ends if e in taken)
    if not ends or clash or not all(e.startswith(".") for e in ends):
        raise ValueError(f"format '{name}': endings {ends} must be new and start with a dot "
                         f"({clash or 'none given'})")  # fmt: skip
    READERS[name] = reader = Reader(name, ends, read)
    return reader


register_reader("csv", read_csv, (".csv", ".txt", ".tsv", ".dat"))
register_reader("parquet", read_parquet, (".parquet", ".pq"))
register_reader("mat", read_mat, (".mat",))
register_reader("tdms", read_tdms, (".tdms",))


def extensions() -> dict[str, str]:
    """Every supported file ending -> the format reading it."""
    return {e: r.name for r in READERS.values() for e in r.extensions}


def read_record(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read any supported log by its extension (.csv .txt .tsv .dat .parquet .pq .mat .tdms)."""
    path = Path(path)
    ends = extensions()
    fmt = ends.get(path.suffix.lower())
    if fmt is None:
        check_file(path)
        raise DataError(
            f"unsupported file type '{path.suffix}'; supported: {', '.join(sorted(ends))}",
            file=str(path),
        )
    return READERS[fmt].read(path, opts)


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
