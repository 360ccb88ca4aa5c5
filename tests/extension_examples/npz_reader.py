"""Log format ``npz``: a NumPy archive of ``time`` (s), one array per channel and optionally
``units``, strings ``"channel=unit"``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tbmcal.data.files import check_file, file_sha256
from tbmcal.data.record import Record, make_record
from tbmcal.data.timebase import ReadOptions
from tbmcal.exceptions import DataError


def read_npz(path: Path, opts: ReadOptions | None = None) -> Record:
    """Read a .npz log (``opts`` is not used: the archive names its time array)."""
    check_file(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise DataError(f"cannot read as a NumPy .npz archive ({exc})", file=str(path)) from None
    if "time" not in arrays:
        raise DataError("no 'time' array in the archive", file=str(path))
    units = dict(str(u).split("=", 1) for u in arrays.pop("units", []))
    time = arrays.pop("time")
    channels = {k: v.astype(float) for k, v in arrays.items()}
    return make_record(time, channels, source=str(path), sha256=file_sha256(path), units=units,
                       format="npz", time_column="time")  # fmt: skip
