"""Read any supported log by its extension (CSV/text, Parquet, MATLAB .mat, NI TDMS), and
merge the logs of one event recorded by separate devices.

The readers: :mod:`.csv_logs` (text), :mod:`.binary_logs` (Parquet, .mat, TDMS); the time base
they share: :mod:`.timebase`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..exceptions import DataError
from .binary_logs import read_mat, read_parquet, read_tdms
from .csv_logs import read_csv
from .files import check_file
from .record import Record, make_record
from .timebase import ReadOptions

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

READERS = {"csv": read_csv, "parquet": read_parquet, "mat": read_mat, "tdms": read_tdms}


def read_record(path: str | Path, opts: ReadOptions | None = None) -> Record:
    """Read any supported log by its extension (.csv .txt .tsv .dat .parquet .pq .mat .tdms)."""
    path = Path(path)
    fmt = EXTENSIONS.get(path.suffix.lower())
    if fmt is None:
        check_file(path)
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
