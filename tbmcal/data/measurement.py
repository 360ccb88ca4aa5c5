"""The ``measurement:`` config section and the preprocessed measurement it describes.

Keys (all optional except ``file``; unknown keys are errors naming the nearest valid key):

- ``file``: path (relative to the config), or a mapping ``{prefix: path}`` of logs of one
  event recorded by separate devices; their channels become ``prefix.column``
  (:func:`~tbmcal.data.readers.merge_records`).
- ``time_column`` | ``sample_rate_hz``: the time base (one of them; default: the format's own
  time or a column named time/t/time_s/timestamp). ``time_scale``: seconds per unit of the
  time column (number, or s | ms | us | ns | min; default from a ``[unit]`` in the header).
- ``delimiter`` (CSV, default detected), ``columns`` (names for a headerless CSV), ``group``
  (TDMS group).
- ``units``: g | m/s2 for acceleration channels without a unit of their own.
- ``segment: {start_s, duration_s}``: the compared window, seconds from the first sample
  (default: the whole log).
- ``warmup_s``: the simulation starts this long before the segment (default: at the log
  start).
- ``filter: {highpass_hz, lowpass_hz, order}``: zero-phase Butterworth (order 4 default),
  applied by :meth:`Measurement.bandpass` to measured and simulated signals alike.
- ``gaps``: fail (default) | interpolate | ``{mode, max_s}``: NaN runs and missing samples
  are errors, or linearly interpolated when at most ``max_s`` long (default 10 samples);
  each fill is stated in ``Measurement.notes``.
- ``detrend``: none (default) | mean | linear, fitted over the simulation window.
- ``channels: {NAME: {sign: 1|-1, offset_s: s, units: unit}}``: per-channel options;
  ``offset_s`` moves the channel later by that many seconds (y(t) = x(t - offset_s)).
- ``align: {reference: CHANNEL, max_lag_s: 1.0, channels: [..], filter: {..}}``: estimate
  each listed channel's delay behind the reference by cross-correlation (after the configured
  filter, or in the band of ``align.filter``, same keys as ``filter``) and remove it. For a
  structure's response against its base input, correlate below the first resonance, where the
  floor moves with the table: in a band holding a resonance the peak also carries the
  structure's phase, not only the clock offset. In a multi-file log the default channels are
  the reference's column in every other file, and a file's delay applies to all its channels
  (one clock per device).
- ``time_tolerance``: allowed step jitter as a fraction of the sample interval (0.05).
- ``clip_fraction``: a channel with more than this fraction of samples flat at its min/max
  rails is an error (0.01).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import as_float, as_int, as_str, check_keys, nearest
from ..exceptions import ConfigError, DataError
from .readers import ReadOptions, merge_records, read_record
from .record import Record
from .signal import FilterSpec, estimate_lag, resample, shift_signal
from .units import check_unit, normalize_unit, si_factor, unit_quantity

MEASUREMENT_KEYS = (
    "file",
    "time_column",
    "sample_rate_hz",
    "time_scale",
    "delimiter",
    "columns",
    "group",
    "units",
    "segment",
    "filter",
    "gaps",
    "detrend",
    "warmup_s",
    "channels",
    "align",
    "time_tolerance",
    "clip_fraction",
)
CHANNEL_KEYS = ("sign", "offset_s", "units")
DETREND = ("none", "mean", "linear")
WINDOWS = ("full", "segment", "simulation")


@dataclass(frozen=True)
class ChannelOptions:
    sign: float = 1.0
    offset_s: float = 0.0
    units: str | None = None


@dataclass(frozen=True)
class AlignSpec:
    reference: str
    max_lag_s: float
    channels: tuple[str, ...] | None = None
    filter: FilterSpec | None = None  # the band correlated (default: the configured filter)


@dataclass(frozen=True)
class MeasurementSpec:
    """The validated ``measurement:`` section (see :func:`parse_measurement_spec`)."""

    files: dict[str, Path]  # prefix -> path; a single file has prefix ""
    read: ReadOptions
    units: str | None = None
    start_s: float = 0.0
    duration_s: float | None = None
    filter: FilterSpec = field(default_factory=FilterSpec)
    gaps: str = "fail"
    max_gap_s: float | None = None
    detrend: str = "none"
    warmup_s: float | None = None
    channels: dict[str, ChannelOptions] = field(default_factory=dict)
    align: AlignSpec | None = None
    time_tolerance: float = 0.05
    clip_fraction: float = 0.01
    key: str = "measurement"
    config_file: str | None = None


def _cfg(fn, *a, file: str | None, **kw):
    try:
        return fn(*a, **kw)
    except ConfigError as e:
        raise e.located(file=file) from None


def _filter_spec(flt: Any, fk: str, cf: str | None) -> FilterSpec:
    """A ``{highpass_hz, lowpass_hz, order}`` mapping at key path ``fk`` as a FilterSpec."""
    _cfg(check_keys, flt, fk, ("highpass_hz", "lowpass_hz", "order"), file=cf)
    hp = (
        None
        if flt.get("highpass_hz") is None
        else _cfg(as_float, flt["highpass_hz"], f"{fk}.highpass_hz", positive=True, file=cf)
    )
    lp = (
        None
        if flt.get("lowpass_hz") is None
        else _cfg(as_float, flt["lowpass_hz"], f"{fk}.lowpass_hz", positive=True, file=cf)
    )
    order = (
        4
        if flt.get("order") is None
        else _cfg(as_int, flt["order"], f"{fk}.order", minimum=1, file=cf)
    )
    if hp is not None and lp is not None and hp >= lp:
        raise ConfigError(
            f"highpass_hz ({hp:g}) must be below lowpass_hz ({lp:g})", key=fk, file=cf
        )
    return FilterSpec(hp, lp, order, key=fk)


def parse_measurement_spec(
    spec: Mapping[str, Any],
    *,
    base_dir: Path | str = ".",
    key: str = "measurement",
    config_file: str | None = None,
) -> MeasurementSpec:
    """Validate a ``measurement:`` mapping; ConfigError names the key path and nearest key."""
    cf = config_file
    base = Path(base_dir)
    _cfg(check_keys, spec, key, MEASUREMENT_KEYS, required=("file",), file=cf)
    raw_file = spec["file"]
    if isinstance(raw_file, Mapping):
        if not raw_file:
            raise ConfigError(
                "expected a file or a mapping prefix: file", key=f"{key}.file", file=cf
            )
        files = {}
        for p, f in raw_file.items():
            if not isinstance(p, str) or not p or "." in p:
                raise ConfigError(
                    f"a file prefix must be a name without '.', found {p!r}",
                    key=f"{key}.file",
                    file=cf,
                )
            files[p] = base / _cfg(as_str, f, f"{key}.file.{p}", file=cf)
    else:
        files = {"": base / _cfg(as_str, raw_file, f"{key}.file", file=cf)}

    def opt(name, fn, **kw):
        return (
            None if spec.get(name) is None else _cfg(fn, spec[name], f"{key}.{name}", file=cf, **kw)
        )

    time_column = opt("time_column", as_str)
    rate = opt("sample_rate_hz", as_float, positive=True)
    if time_column is not None and rate is not None:
        raise ConfigError(
            "give either time_column or sample_rate_hz, not both",
            key=f"{key}.sample_rate_hz",
            file=cf,
        )
    ts = spec.get("time_scale")
    if ts is not None and not isinstance(ts, (int, float, str)) or isinstance(ts, bool):
        raise ConfigError(
            f"expected a number or a unit (s, ms, us, ns), found {ts!r}",
            key=f"{key}.time_scale",
            file=cf,
        )
    delim = spec.get("delimiter")
    if delim is not None and (not isinstance(delim, str) or len(delim) != 1):
        raise ConfigError(
            f"expected one character, found {delim!r}", key=f"{key}.delimiter", file=cf
        )
    cols = spec.get("columns")
    if cols is not None and (
        not isinstance(cols, list) or not all(isinstance(c, str) for c in cols)
    ):
        raise ConfigError(
            f"expected a list of column names, found {cols!r}", key=f"{key}.columns", file=cf
        )
    read = ReadOptions(
        time_column=time_column,
        sample_rate_hz=rate,
        time_scale=ts,
        delimiter=delim,
        columns=tuple(cols) if cols else None,
        group=opt("group", as_str),
        key=key,
    )
    units = opt("units", check_unit, quantity="acceleration")

    seg = spec.get("segment") or {}
    _cfg(check_keys, seg, f"{key}.segment", ("start_s", "duration_s"), file=cf)
    start_s = (
        0.0
        if seg.get("start_s") is None
        else _cfg(as_float, seg["start_s"], f"{key}.segment.start_s", nonnegative=True, file=cf)
    )
    duration_s = (
        None
        if seg.get("duration_s") is None
        else _cfg(as_float, seg["duration_s"], f"{key}.segment.duration_s", positive=True, file=cf)
    )

    filt = _filter_spec(spec.get("filter") or {}, f"{key}.filter", cf)

    gaps_raw = spec.get("gaps", "fail")
    max_gap = None
    if isinstance(gaps_raw, Mapping):
        _cfg(check_keys, gaps_raw, f"{key}.gaps", ("mode", "max_s"), required=("mode",), file=cf)
        if gaps_raw.get("max_s") is not None:
            max_gap = _cfg(as_float, gaps_raw["max_s"], f"{key}.gaps.max_s", positive=True, file=cf)
        gaps_raw = gaps_raw["mode"]
        gkey = f"{key}.gaps.mode"
    else:
        gkey = f"{key}.gaps"
    if gaps_raw not in ("fail", "interpolate"):
        raise ConfigError(f"expected fail or interpolate, found {gaps_raw!r}", key=gkey, file=cf)

    det = spec.get("detrend", "none")
    det = (
        {False: "none", True: "linear", None: "none"}.get(det, det)
        if isinstance(det, (bool, type(None)))
        else det
    )
    if det not in DETREND:
        raise ConfigError(
            f"expected one of {', '.join(DETREND)}, found {det!r}", key=f"{key}.detrend", file=cf
        )
    warm = opt("warmup_s", as_float, nonnegative=True)

    chans: dict[str, ChannelOptions] = {}
    raw_ch = spec.get("channels") or {}
    if not isinstance(raw_ch, Mapping):
        raise ConfigError(
            f"expected a mapping channel: {{sign, offset_s, units}}, found {raw_ch!r}",
            key=f"{key}.channels",
            file=cf,
        )
    for name, o in raw_ch.items():
        ck = f"{key}.channels.{name}"
        o = o or {}
        _cfg(check_keys, o, ck, CHANNEL_KEYS, file=cf)
        sign = 1.0
        if o.get("sign") is not None:
            if o["sign"] not in (1, -1) or isinstance(o["sign"], bool):
                raise ConfigError(
                    f"expected 1 or -1, found {o['sign']!r}", key=f"{ck}.sign", file=cf
                )
            sign = float(o["sign"])
        off = (
            0.0
            if o.get("offset_s") is None
            else _cfg(as_float, o["offset_s"], f"{ck}.offset_s", file=cf)
        )
        u = None if o.get("units") is None else normalize_unit(str(o["units"]))
        if o.get("units") is not None and u is None:
            raise ConfigError(
                f"unknown unit {o['units']!r}; expected g, m/s2, N, kN, N*m, kN*m",
                key=f"{ck}.units",
                file=cf,
            )
        chans[str(name)] = ChannelOptions(sign, off, u)

    align = None
    if spec.get("align") is not None:
        a = spec["align"]
        ak = f"{key}.align"
        _cfg(
            check_keys,
            a,
            ak,
            ("reference", "max_lag_s", "channels", "filter"),
            required=("reference",),
            file=cf,
        )
        ref = _cfg(as_str, a["reference"], f"{ak}.reference", file=cf)
        ml = (
            1.0
            if a.get("max_lag_s") is None
            else _cfg(as_float, a["max_lag_s"], f"{ak}.max_lag_s", positive=True, file=cf)
        )
        ac = a.get("channels")
        if ac is not None and (not isinstance(ac, list) or not all(isinstance(c, str) for c in ac)):
            raise ConfigError(
                f"expected a list of channel names, found {ac!r}", key=f"{ak}.channels", file=cf
            )
        af = None if a.get("filter") is None else _filter_spec(a["filter"], f"{ak}.filter", cf)
        align = AlignSpec(ref, ml, tuple(ac) if ac is not None else None, af)

    tol = (
        0.05
        if spec.get("time_tolerance") is None
        else _cfg(as_float, spec["time_tolerance"], f"{key}.time_tolerance", positive=True, file=cf)
    )
    clip = (
        0.01
        if spec.get("clip_fraction") is None
        else _cfg(as_float, spec["clip_fraction"], f"{key}.clip_fraction", positive=True, file=cf)
    )
    return MeasurementSpec(
        files=files,
        read=read,
        units=units,
        start_s=start_s,
        duration_s=duration_s,
        filter=filt,
        gaps=gaps_raw,
        max_gap_s=max_gap,
        detrend=det,
        warmup_s=warm,
        channels=chans,
        align=align,
        time_tolerance=tol,
        clip_fraction=clip,
        key=key,
        config_file=cf,
    )


def _nan_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def _bad_values(n_nan: int, n_inf: int) -> str:
    """'3 NaN/missing values', '2 infinite values (inf: an overflow or an error code of the
    logger?)' or both."""
    parts = []
    if n_nan or not n_inf:
        parts.append(f"{n_nan} NaN/missing values")
    if n_inf:
        parts.append(
            f"{n_inf} infinite value{'s' if n_inf != 1 else ''} (inf: an overflow or an "
            "error code of the logger?)"
        )
    return " and ".join(parts)


def clip_fraction(x: np.ndarray) -> float:
    """Fraction of samples sitting at the min or max rail: samples within 1e-9 of the range
    from a rail that belong to a run of at least 2 consecutive rail samples (a clipped
    signal is flat at the rail; isolated hits of the extreme, as in a sampled sine, are not
    counted). NaNs are ignored; a constant signal gives 1."""
    x = np.asarray(x, dtype=np.float64)
    fin = np.isfinite(x)
    if not fin.any():
        return 0.0
    lo, hi = np.min(x[fin]), np.max(x[fin])
    if lo == hi:
        return 1.0
    tol = 1e-9 * (hi - lo)
    total = 0
    for at in (x <= lo + tol, x >= hi - tol):  # NaN compares False
        starts, lengths = _nan_runs(at)
        total += int(np.sum(lengths[lengths >= 2]))
    return total / int(fin.sum())


class Measurement:
    """A log on a uniform time base, with its segment, filter and channel options.

    ``time`` is i / ``fs`` (s) from the log's first sample; the segment and the simulation
    window (``warmup_s`` before the segment, default: the log's start) are index slices on it.
    """

    def __init__(self, record: Record, spec: MeasurementSpec):
        self.record = record
        self.spec = spec
        self.notes: list[str] = list(record.notes)
        self._src = record.source
        self._positions, self.n = self._uniform_positions()
        self.fs = float(record.sample_rate_hz)
        self.dt = 1.0 / self.fs
        self.time = np.arange(self.n, dtype=np.float64) / self.fs
        self._cache: dict[str, np.ndarray] = {}
        self._window_slices()
        self.lags: dict[str, tuple[float, float]] = {}
        self.offsets: dict[str, float] = {c: o.offset_s for c, o in spec.channels.items()}
        for c in spec.channels:
            if c not in record.channels:
                raise self._unknown(c, f"{spec.key}.channels.{c}")
        if spec.align is not None:
            self._align()
            if spec.start_s == 0 and spec.duration_s is None and spec.warmup_s is None:
                self._aligned_window()

    def _aligned_window(self) -> None:
        """Without a segment, an aligned log is compared over the span every channel covers
        after its time offset (a channel moved later by d has no data in its first d seconds;
        moved earlier, in its last)."""
        shifts = [o * self.fs for o in self.offsets.values() if o]
        if not shifts:
            return
        i0 = max(0, int(np.ceil(max(shifts) - 1e-6)))
        i1 = min(self.n, int(np.floor(self.n - 1 + min(0.0, min(shifts)) + 1e-6)) + 1)
        if i1 - i0 < 2:
            raise DataError(
                f"after alignment no span is covered by every channel (offsets "
                f"{min(self.offsets.values()):.6g} .. {max(self.offsets.values()):.6g} s on a "
                f"{self.time[-1]:.6g} s log); check {self.spec.key}.align",
                key=f"{self.spec.key}.align",
                file=self._src,
            )
        self.segment = self.simulation = slice(i0, i1)
        self.notes.append(
            f"align: no segment given: compared over {self.time[i0]:.6g}-{self.time[i1 - 1]:.6g} "
            "s, the span every aligned channel covers"
        )

    # ------------------------------------------------------------------ time base
    def _uniform_positions(self) -> tuple[np.ndarray | None, int]:
        t = self.record.time
        tb = self.record.timebase
        tol = self.spec.time_tolerance
        key = self.spec.key
        if t.size < 2:
            raise DataError(f"the log has {t.size} sample; need at least 2", file=self._src)
        d = np.diff(t)
        k = np.rint(d / tb.dt).astype(np.int64)
        err = np.abs(d - np.maximum(k, 1) * tb.dt) / tb.dt
        j = int(np.argmax(err))
        if err[j] > tol or np.any(k < 1):
            raise DataError(
                f"non-uniform sample rate: estimated {tb.sample_rate_hz:.6g} Hz "
                f"(dt {tb.dt:.6g} s); worst step t[{j + 1}] - t[{j}] = {d[j]:.6g} s is "
                f"{100 * err[j]:.3g} % off (tolerance {100 * tol:g} % of dt, "
                f"{key}.time_tolerance)",
                key=self.record.time_column or "time",
                file=self._src,
            )
        gaps = np.flatnonzero(k >= 2)
        if gaps.size == 0:
            return None, t.size
        g = int(gaps[0])
        missing = int(np.sum(k[gaps] - 1))
        longest = int(np.max(k[gaps] - 1))
        where = (
            f"{gaps.size} time gaps ({missing} missing samples at {tb.sample_rate_hz:.6g} Hz); "
            f"first after sample {g} (t = {t[g]:.6g} s to {t[g + 1]:.6g} s, {k[g] - 1} missing)"
        )
        if self.spec.gaps != "interpolate":
            raise DataError(
                f"{where}; set {key}.gaps: interpolate to fill short gaps",
                key=self.record.time_column or "time",
                file=self._src,
            )
        max_n = self._max_gap_samples(tb.dt)
        if longest > max_n:
            raise DataError(
                f"{where}; the longest gap, {longest} samples ({longest * tb.dt:.6g} s), exceeds "
                f"{key}.gaps.max_s = {max_n * tb.dt:.6g} s",
                key=self.record.time_column or "time",
                file=self._src,
            )
        pos = np.concatenate([[0], np.cumsum(k)])
        self.notes.append(f"time: {where}; filled by linear interpolation")
        return pos, int(pos[-1]) + 1

    def _max_gap_samples(self, dt: float) -> int:
        if self.spec.max_gap_s is None:
            return 10
        return int(np.floor(self.spec.max_gap_s / dt + 1e-9))

    def _window_slices(self) -> None:
        s = self.spec
        span = self.time[-1]
        start = s.start_s
        end = span if s.duration_s is None else start + s.duration_s
        eps = 0.5 * self.dt
        if start > span or end > span + eps:
            raise DataError(
                f"segment {start:g}-{end:g} s lies outside the log, which spans 0-{span:.6g} s "
                f"({self.n} samples at {self.fs:.6g} Hz)",
                key=f"{s.key}.segment",
                file=self._src,
            )
        i0 = int(np.ceil(start * self.fs - 1e-6))
        i1 = int(np.floor(end * self.fs + 1e-6)) + 1
        i1 = min(i1, self.n)
        if i1 - i0 < 2:
            raise DataError(
                f"segment {start:g}-{end:g} s holds fewer than 2 samples",
                key=f"{s.key}.segment",
                file=self._src,
            )
        self.segment = slice(i0, i1)
        warm = start if s.warmup_s is None else s.warmup_s
        if warm > start + 1e-12:
            raise DataError(
                f"warmup_s = {warm:g} s reaches before the log start (segment starts at "
                f"{start:g} s; the log spans 0-{span:.6g} s)",
                key=f"{s.key}.warmup_s",
                file=self._src,
            )
        w0 = int(np.ceil((start - warm) * self.fs - 1e-6))
        self.simulation = slice(max(w0, 0), i1)

    @property
    def segment_start_s(self) -> float:
        return float(self.time[self.segment.start])

    @property
    def segment_end_s(self) -> float:
        return float(self.time[self.segment.stop - 1])

    @property
    def simulation_start_s(self) -> float:
        return float(self.time[self.simulation.start])

    @property
    def sha256(self) -> str:
        return self.record.sha256

    @property
    def columns(self) -> list[str]:
        return self.record.columns

    # ------------------------------------------------------------------ channels
    def _unknown(self, name: str, key: str) -> DataError:
        cols = self.record.columns
        near = nearest(name, cols)
        hint = f"did you mean '{near}'? " if near else ""
        return DataError(
            f"no channel '{name}' in the log; {hint}available: {', '.join(cols)}",
            key=key,
            file=self._src,
        )

    def raw(self, name: str, *, key: str | None = None) -> np.ndarray:
        """The channel in file units on the uniform time base, gaps handled, unshifted."""
        if name in self._cache:
            return self._cache[name]
        key = key or f"{self.spec.key}.channels.{name}"
        if name not in self.record.channels:
            raise self._unknown(name, key)
        x = self.record.channels[name]
        if self._positions is not None:
            full = np.full(self.n, np.nan)
            full[self._positions] = x
            x = full
        bad = ~np.isfinite(x)
        if bad.any():
            starts, lengths = _nan_runs(bad)
            inserted = 0 if self._positions is None else self.n - self.record.n_samples
            n_bad = int(bad.sum()) - inserted
            n_inf = int(np.isinf(x).sum())
            what = _bad_values(n_bad - n_inf, n_inf)
            desc = (
                f"{what} in {starts.size} runs; first at sample "
                f"{starts[0]} (t = {self.time[starts[0]]:.6g} s), longest run "
                f"{lengths.max()} samples"
            )
            if self.spec.gaps != "interpolate":
                raise DataError(
                    f"{desc}; set {self.spec.key}.gaps: interpolate to fill short gaps",
                    key=name,
                    file=self._src,
                )
            max_n = self._max_gap_samples(self.dt)
            edge = starts[0] == 0 or starts[-1] + lengths[-1] == self.n
            if lengths.max() > max_n or edge:
                why = (
                    "a run at the start or end of the log cannot be interpolated"
                    if edge
                    else f"the longest exceeds {self.spec.key}.gaps.max_s = {max_n * self.dt:.6g} s"
                )
                raise DataError(f"{desc}; {why}", key=name, file=self._src)
            good = ~bad
            x = x.copy()
            x[bad] = np.interp(np.flatnonzero(bad), np.flatnonzero(good), x[good])
            if n_bad:
                self.notes.append(f"{name}: {desc}; filled by linear interpolation")
        self._cache[name] = x
        return x

    def _check_signal(self, name: str, x: np.ndarray, key: str) -> None:
        f = x[np.isfinite(x)]
        if f.size and f.min() == f.max():
            raise DataError(
                f"channel is constant (every sample = {float(f[0]):.10g}); a dead or "
                "disconnected sensor?",
                key=f"{key} ({name})",
                file=self._src,
            )
        frac = clip_fraction(x)
        if frac > self.spec.clip_fraction:
            raise DataError(
                f"channel looks clipped: {100 * frac:.3g} % of samples sit at the rails "
                f"(min {np.nanmin(x):.6g}, max {np.nanmax(x):.6g}); threshold "
                f"{100 * self.spec.clip_fraction:g} % ({self.spec.key}.clip_fraction)",
                key=f"{key} ({name})",
                file=self._src,
            )

    def unit_of(
        self,
        name: str,
        *,
        quantity: str = "acceleration",
        units: str | None = None,
        key: str | None = None,
    ) -> str:
        """The unit a channel is read in: ``units`` (per sensor), then
        ``measurement.channels.NAME.units``, then the file's unit, then ``measurement.units``
        (acceleration) or N / N*m (force / moment). A file unit contradicting
        ``measurement.units`` is an error unless a per-sensor unit settles it."""
        key = key or f"{self.spec.key}.channels.{name}"
        if units is not None:
            return check_unit(units, f"{key}.units" if not key.endswith("units") else key, quantity)
        co = self.spec.channels.get(name)
        if co is not None and co.units is not None:
            return check_unit(co.units, f"{self.spec.key}.channels.{name}.units", quantity)
        fu_raw = self.record.units.get(name, "")
        fu = normalize_unit(fu_raw) if fu_raw else None
        if fu_raw and fu is None:
            raise DataError(
                f"the file gives unit '{fu_raw}' for this column, not a {quantity} "
                "unit; give the sensor a units override",
                key=f"{key} ({name})",
                file=self._src,
            )
        if fu is not None and unit_quantity(fu) != quantity:
            raise DataError(
                f"the file gives unit '{fu}' ({unit_quantity(fu)}) for this column, "
                f"expected a {quantity} unit",
                key=f"{key} ({name})",
                file=self._src,
            )
        glob = self.spec.units if quantity == "acceleration" else None
        if fu is not None and glob is not None and fu != glob:
            same = [c for c, u in self.record.units.items() if normalize_unit(u) == glob]
            raise DataError(
                f"mixed units: the file gives '{fu}' for column '{name}' but "
                f"{self.spec.key}.units is '{glob}' (columns in {glob}: "
                f"{', '.join(same) or 'none'}); give this sensor a units override",
                key=key,
                file=self._src,
            )
        if fu is not None:
            return fu
        if quantity == "acceleration":
            if glob is None:
                raise DataError(
                    f"no unit for acceleration channel '{name}': the file gives "
                    f"none; set {self.spec.key}.units (g or m/s2)",
                    key=key,
                    file=self._src,
                )
            return glob
        return "N" if quantity == "force" else "N*m"

    def channel(
        self,
        name: str,
        *,
        quantity: str = "acceleration",
        units: str | None = None,
        key: str | None = None,
        window: str = "full",
    ) -> np.ndarray:
        """A channel in SI (m/s², N or N·m) on ``time``, after sign, offset and detrend.

        ``key`` is the config path used in messages (e.g. ``sensors[1].channel``); ``window``
        is ``full`` (the whole log; NaN where an offset moved the data out), ``segment`` or
        ``simulation``. Detrending is fitted over the simulation window. Raises DataError for
        an unknown channel (listing the columns and the nearest), NaN/gaps, a constant or
        clipped channel, and unit conflicts.
        """
        key = key or f"{self.spec.key}.channels.{name}"
        if window not in WINDOWS:
            raise ValueError(f"window must be one of {WINDOWS}, found {window!r}")
        x = self.raw(name, key=key)
        self._check_signal(name, x, key)
        u = self.unit_of(name, quantity=quantity, units=units, key=key)
        co = self.spec.channels.get(name, ChannelOptions())
        y = x * (si_factor(u) * co.sign)
        off = self.offsets.get(name, 0.0)
        if off:
            y = shift_signal(y, off, self.fs)
        sim = self.simulation
        if self.spec.detrend != "none":
            seg = y[sim]
            if not np.all(np.isfinite(seg)):
                raise self._offset_error(name, off, key, "simulation")
            if self.spec.detrend == "mean":
                y = y - seg.mean()
            else:
                tt = self.time[sim]
                p = np.polyfit(tt, seg, 1)
                y = y - np.polyval(p, self.time)
        if window == "full":
            return y
        sl = self.segment if window == "segment" else sim
        out = y[sl]
        if not np.all(np.isfinite(out)):
            raise self._offset_error(name, off, key, window)
        return out

    def _offset_error(self, name: str, off: float, key: str, window: str) -> DataError:
        return DataError(
            f"the {window} window reaches beyond the data of channel '{name}' "
            f"after its time offset of {off:.6g} s; shorten or move the segment",
            key=key,
            file=self._src,
        )

    # ------------------------------------------------------------------ alignment
    def _align(self) -> None:
        a = self.spec.align
        ak = f"{self.spec.key}.align"
        groups = self.record.groups
        ref = a.reference
        if ref not in self.record.channels:
            raise self._unknown(ref, f"{ak}.reference")
        if a.channels is not None:
            targets = list(a.channels)
        elif groups and self.record.format == "merged":
            base = ref.split(".", 1)[1]
            targets = [f"{g}.{base}" for g in dict.fromkeys(groups.values()) if g != groups[ref]]
        else:
            raise ConfigError(
                "list the channels to align (align.channels)",
                key=f"{ak}.channels",
                file=self.spec.config_file,
            )
        seen: dict[str, str] = {}
        for c in targets:
            if c not in self.record.channels:
                raise self._unknown(c, f"{ak}.channels")
            g = groups.get(c) if self.record.format == "merged" else None
            if g is not None and g in seen:
                raise ConfigError(
                    f"'{c}' and '{seen[g]}' come from the same file ('{g}'), "
                    "which shares one clock; align one of them",
                    key=f"{ak}.channels",
                    file=self.spec.config_file,
                )
            if g is not None:
                seen[g] = c
        # correlate what will be compared, or the band align.filter names
        band = a.filter.apply if a.filter is not None else self.bandpass
        r = self.raw(ref) * self.spec.channels.get(ref, ChannelOptions()).sign
        r = band(r, self.fs)
        for c in targets:
            x = self.raw(c) * self.spec.channels.get(c, ChannelOptions()).sign
            x = band(x, self.fs)
            lag, corr = estimate_lag(x, r, self.fs, a.max_lag_s)
            self.lags[c] = (lag, corr)
            members = (
                [m for m, g in groups.items() if g == groups[c]]
                if self.record.format == "merged"
                else [c]
            )
            for m in members:
                if self.spec.channels.get(m, ChannelOptions()).offset_s:
                    raise ConfigError(
                        f"channel '{m}' has offset_s and is aligned; give one",
                        key=f"{self.spec.key}.channels.{m}.offset_s",
                        file=self.spec.config_file,
                    )
                self.offsets[m] = -lag
            msg = (
                f"align: '{c}' lags '{ref}' by {lag:.6g} s (correlation {corr:.3f}); "
                f"offset {-lag:.6g} s applied to {', '.join(members)}"
            )
            if corr < 0:
                msg += "; the correlation is negative: check the channel's sign"
            self.notes.append(msg)

    # ------------------------------------------------------------------ processing
    def bandpass(self, x: np.ndarray, fs: float) -> np.ndarray:
        """The configured zero-phase filter applied to ``x`` (..., n) sampled at ``fs`` Hz;
        the same function serves measured and simulated signals (no filter: a copy)."""
        return self.spec.filter.apply(x, fs)

    @staticmethod
    def resample(x: np.ndarray, fs_from: float, fs_to: float) -> np.ndarray:
        """Anti-aliased resampling along the last axis (see :func:`tbmcal.data.resample`)."""
        return resample(x, fs_from, fs_to)

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (for ``tbmcal check``)."""
        return {
            "source": self.record.source,
            "sha256": self.record.sha256,
            "format": self.record.format,
            "samples": self.n,
            "sample_rate_hz": self.fs,
            "jitter": self.record.jitter,
            "duration_s": float(self.time[-1]),
            "segment_s": [self.segment_start_s, self.segment_end_s],
            "simulation_start_s": self.simulation_start_s,
            "channels": self.record.columns,
            "lags_s": {c: v[0] for c, v in self.lags.items()},
            "notes": list(self.notes),
        }


def load_measurement(
    spec: Mapping[str, Any],
    *,
    base_dir: Path | str = ".",
    key: str = "measurement",
    config_file: str | None = None,
) -> Measurement:
    """Validate a ``measurement:`` section, read its file(s) and return the Measurement.

    Relative file paths are resolved against ``base_dir`` (the config's folder). Several
    files (``file: {ground: a.csv, top: b.csv}``) are merged (:func:`merge_records`).
    """
    ms = parse_measurement_spec(spec, base_dir=base_dir, key=key, config_file=config_file)

    def read(prefix: str, path: Path) -> Record:
        try:
            return read_record(path, ms.read)
        except DataError as exc:  # name the config key too, not only the log
            if exc.key:
                raise
            where = f"{key}.file" + (f".{prefix}" if prefix else "")
            raise exc.located(prefix=where, file=config_file) from None

    if list(ms.files) == [""]:
        rec = read("", ms.files[""])
    else:
        rec = merge_records({p: read(p, f) for p, f in ms.files.items()})
    return Measurement(rec, ms)
