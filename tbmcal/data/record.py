"""The one record type every reader returns, and time-base statistics."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..exceptions import DataError


@dataclass(frozen=True)
class TimeBase:
    """Statistics of a time vector (s).

    ``sample_rate_hz`` is (n-1)/span (the least-biased rate of a uniform log); ``jitter`` is
    the worst |dt_i - dt|/dt over the steps, at step ``jitter_index`` (between samples i and
    i+1); ``grid_deviation`` the worst |t_i - (t_0 + i dt)|/dt; ``gaps`` the number of steps
    longer than 1.5 dt (missing samples).
    """

    sample_rate_hz: float
    dt: float
    jitter: float
    jitter_index: int
    grid_deviation: float
    gaps: int
    median_dt: float


def time_stats(time: np.ndarray) -> TimeBase:
    """Rate, jitter and gap count of a strictly increasing time vector (s)."""
    t = np.asarray(time, dtype=np.float64)
    n = t.size
    if n < 2:
        return TimeBase(float("nan"), float("nan"), 0.0, 0, 0.0, 0, float("nan"))
    d = np.diff(t)
    med = float(np.median(d))
    dt = float((t[-1] - t[0]) / (n - 1))
    gaps = int(np.count_nonzero(d > 1.5 * med))
    if gaps:
        # missing samples: the rate is that of the regular steps, not span/(n-1)
        dt = float(np.mean(d[d <= 1.5 * med]))
    rel = np.abs(d - dt) / dt
    j = int(np.argmax(rel))
    grid = float(np.max(np.abs(t - (t[0] + dt * np.arange(n))))) / dt if not gaps else float("nan")
    return TimeBase(1.0 / dt, dt, float(rel[j]), j, grid, gaps, med)


@dataclass(frozen=True)
class Record:
    """A measurement log as read from one file (or several merged), before preprocessing.

    Attributes
    ----------
    time : (n,) float64, s, strictly increasing, in the file's own time origin.
    channels : name -> (n,) float64 in the file's units (NaN where the file has no value).
    units : name -> unit string as the file gives it ("" where it says nothing).
    source : path of the file (several joined with ", " for a merged record).
    sha256 : hex digest of the file bytes (of the sorted per-file digests when merged).
    sample_rate_hz : estimated rate (Hz), see :class:`TimeBase`.
    jitter : worst relative step deviation |dt_i - dt|/dt.
    format : "csv", "parquet", "mat5", "mat73", "tdms", or "merged".
    time_column : the column the time came from (None when built from a sample rate).
    start_time : the file's start-time metadata, verbatim, if any (e.g. Xsens ``StartTime``).
    metadata : other key/value metadata the file carries.
    notes : format rules applied while reading (e.g. the Xsens all-zero first row dropped).
    groups : channel -> source group (file prefix of a merged record, TDMS group), if any.
    """

    time: np.ndarray = field(repr=False)
    channels: dict[str, np.ndarray] = field(repr=False)
    units: dict[str, str]
    source: str
    sha256: str
    sample_rate_hz: float
    jitter: float = 0.0
    format: str = ""
    time_column: str | None = None
    start_time: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict, repr=False)
    notes: tuple[str, ...] = ()
    groups: dict[str, str] = field(default_factory=dict, repr=False)

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    @property
    def columns(self) -> list[str]:
        """Channel names in file order."""
        return list(self.channels)

    @property
    def duration_s(self) -> float:
        return float(self.time[-1] - self.time[0]) if self.time.size else 0.0

    @cached_property
    def timebase(self) -> TimeBase:
        """Rate, jitter and gaps of ``time`` (computed once)."""
        return time_stats(self.time)


def make_record(
    time: np.ndarray,
    channels: Mapping[str, np.ndarray],
    *,
    source: str,
    sha256: str,
    units: Mapping[str, str] | None = None,
    time_column: str | None = None,
    **kw: Any,
) -> Record:
    """Build a Record, checking what is always wrong whatever the config says.

    Raises DataError (naming ``source``) for no samples, no channels, channels of another
    length than the time, a non-finite time, and a time that is not strictly increasing
    (the first offending index and both values).
    """
    t = np.asarray(time, dtype=np.float64).ravel()
    tkey = time_column or "time"
    if t.size == 0:
        raise DataError("the file has no data rows (no samples)", file=source)
    if not channels:
        raise DataError("the file has no data channels (only a time column?)", file=source)
    chans: dict[str, np.ndarray] = {}
    for name, x in channels.items():
        a = np.asarray(x, dtype=np.float64).ravel()
        if a.size != t.size:
            raise DataError(
                f"channel has {a.size} samples but the time has {t.size}", key=name, file=source
            )
        chans[str(name)] = a
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DataError(
            f"not finite at sample {bad[0]} (value {t[bad[0]]}); {bad.size} such samples; "
            "expected a number in every row",
            key=tkey,
            file=source,
        )
    if t.size >= 2:
        d = np.diff(t)
        nonpos = np.flatnonzero(d <= 0)
        if nonpos.size:
            i = int(nonpos[0])
            what = "repeated value" if d[i] == 0 else "decreasing (not monotonic)"
            raise DataError(
                f"{what} at sample {i + 1}: t[{i}] = {t[i]:.10g}, t[{i + 1}] = {t[i + 1]:.10g} s "
                f"({nonpos.size} such steps); expected strictly increasing time (give "
                "sample_rate_hz instead if the time column is too coarse)",
                key=tkey,
                file=source,
            )
    tb = time_stats(t)
    u = {name: str((units or {}).get(name, "") or "") for name in chans}
    rec = Record(
        time=t,
        channels=chans,
        units=u,
        source=source,
        sha256=sha256,
        sample_rate_hz=tb.sample_rate_hz,
        jitter=tb.jitter,
        time_column=time_column,
        **kw,
    )
    rec.__dict__["timebase"] = tb  # cached_property slot; the record stays immutable otherwise
    return rec
