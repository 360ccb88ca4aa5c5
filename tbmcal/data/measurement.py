"""The preprocessed measurement a ``measurement:`` section describes (the section itself:
:mod:`tbmcal.data.measurement_spec`): a log on a uniform time base, its windows, gaps,
channel options, alignment and filter."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._validate import nearest
from ..exceptions import ConfigError, DataError
from .measurement_spec import ChannelOptions, MeasurementSpec
from .readers import merge_records, read_record
from .record import Record
from .signal import estimate_lag, resample, shift_signal
from .units import check_unit, normalize_unit, si_factor, unit_quantity

WINDOWS = ("full", "segment", "simulation")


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

    def __init__(
        self,
        record: Record,
        spec: MeasurementSpec,
        *,
        key: str = "measurement",
        config_file: str | None = None,
    ):
        self.record = record
        self.spec = spec
        self.key = key  # where the section is in the config, for messages
        self.config_file = config_file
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
                raise self._unknown(c, f"{key}.channels.{c}")
        if spec.align is not None:
            self._align()
            seg = spec.segment
            if seg.start_s == 0 and seg.duration_s is None and spec.warmup_s is None:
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
                f"{self.time[-1]:.6g} s log); check {self.key}.align",
                key=f"{self.key}.align",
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
        key = self.key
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
        if self.spec.gaps.mode != "interpolate":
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
        if self.spec.gaps.max_s is None:
            return 10
        return int(np.floor(self.spec.gaps.max_s / dt + 1e-9))

    def _window_slices(self) -> None:
        s = self.spec
        span = self.time[-1]
        start = s.segment.start_s
        end = span if s.segment.duration_s is None else start + s.segment.duration_s
        eps = 0.5 * self.dt
        if start > span or end > span + eps:
            raise DataError(
                f"segment {start:g}-{end:g} s lies outside the log, which spans 0-{span:.6g} s "
                f"({self.n} samples at {self.fs:.6g} Hz)",
                key=f"{self.key}.segment",
                file=self._src,
            )
        i0 = int(np.ceil(start * self.fs - 1e-6))
        i1 = int(np.floor(end * self.fs + 1e-6)) + 1
        i1 = min(i1, self.n)
        if i1 - i0 < 2:
            ms = ""
            if self.dt >= 1.0:  # a log sampled once a second or slower: milliseconds as s?
                ms = (f"; the time column steps by {self.dt:g} (read as seconds): if it is in "
                      f"milliseconds, set {self.key}.time_scale: ms")  # fmt: skip
            raise DataError(
                f"segment {start:g}-{end:g} s holds fewer than 2 samples (the log has "
                f"{self.n} samples, one every {self.dt:g} s){ms}",
                key=f"{self.key}.segment",
                file=self._src,
            )
        self.segment = slice(i0, i1)
        warm = start if s.warmup_s is None else s.warmup_s
        if warm > start + 1e-12:
            raise DataError(
                f"warmup_s = {warm:g} s reaches before the log start (segment starts at "
                f"{start:g} s; the log spans 0-{span:.6g} s)",
                key=f"{self.key}.warmup_s",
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
        key = key or f"{self.key}.channels.{name}"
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
            if self.spec.gaps.mode != "interpolate":
                raise DataError(
                    f"{desc}; set {self.key}.gaps: interpolate to fill short gaps",
                    key=name,
                    file=self._src,
                )
            max_n = self._max_gap_samples(self.dt)
            edge = starts[0] == 0 or starts[-1] + lengths[-1] == self.n
            if lengths.max() > max_n or edge:
                why = (
                    "a run at the start or end of the log cannot be interpolated"
                    if edge
                    else f"the longest exceeds {self.key}.gaps.max_s = {max_n * self.dt:.6g} s"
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
        self._check_spikes(name, x, key)
        frac = clip_fraction(x)
        if frac > self.spec.clip_fraction:
            raise DataError(
                f"channel looks clipped: {100 * frac:.3g} % of samples sit at the rails "
                f"(min {np.nanmin(x):.6g}, max {np.nanmax(x):.6g}); threshold "
                f"{100 * self.spec.clip_fraction:g} % ({self.key}.clip_fraction)",
                key=f"{key} ({name})",
                file=self._src,
            )

    #: a sample this many times the channel's typical deviation (MAD) from its median is not a
    #: measurement (a transmission error, a wrong scale); it would also stretch the range so
    #: that every other sample reads "at the rails"
    SPIKE_RATIO = 1e6

    def _check_spikes(self, name: str, x: np.ndarray, key: str) -> None:
        f = x[np.isfinite(x)]
        if f.size < 3:
            return
        med = float(np.median(f))
        mad = float(np.median(np.abs(f - med)))
        if mad <= 0:
            return
        bad = np.flatnonzero(np.isfinite(x) & (np.abs(x - med) > self.SPIKE_RATIO * mad))
        if bad.size and bad.size <= 0.01 * f.size:
            i = int(bad[0])
            more = f" and {bad.size - 1} more" if bad.size > 1 else ""
            raise DataError(
                f"a spike: sample {i} is {float(x[i]):.6g}, {abs(float(x[i]) - med) / mad:.3g} "
                f"times the channel's typical deviation ({mad:.4g}) from its median{more}; a "
                "transmission error or a wrong scale? remove or repair that sample",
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
        key = key or f"{self.key}.channels.{name}"
        if units is not None:
            return check_unit(units, f"{key}.units" if not key.endswith("units") else key, quantity)
        co = self.spec.channels.get(name)
        if co is not None and co.units is not None:
            return check_unit(co.units, f"{self.key}.channels.{name}.units", quantity)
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
                f"{self.key}.units is '{glob}' (columns in {glob}: "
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
                    f"none; set {self.key}.units (g or m/s2)",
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
        key = key or f"{self.key}.channels.{name}"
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
        ak = f"{self.key}.align"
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
                file=self.config_file,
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
                    file=self.config_file,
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
                        key=f"{self.key}.channels.{m}.offset_s",
                        file=self.config_file,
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

    def check_band(self) -> None:
        """ConfigError naming ``measurement.filter.*`` when the filter's band does not lie
        below the log's Nyquist frequency (the filter is applied at the log's rate)."""
        try:
            self.spec.filter.sos(self.fs)
        except ConfigError as exc:
            raise exc.located(file=self.config_file) from None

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
    spec: MeasurementSpec,
    *,
    base_dir: Path | str = ".",
    key: str = "measurement",
    config_file: str | None = None,
) -> Measurement:
    """Read the file(s) of a ``measurement:`` spec and return the Measurement.

    Relative file paths are resolved against ``base_dir`` (the config's folder). Several
    files (``file: {ground: a.csv, top: b.csv}``) are merged (:func:`merge_records`).
    """
    opts = spec.read_options(key)

    def read(prefix: str, path: str) -> Record:
        try:
            return read_record(Path(base_dir) / path, opts)
        except DataError as exc:  # name the config key too, not only the log
            if exc.key:
                raise
            where = f"{key}.file" + (f".{prefix}" if prefix else "")
            raise exc.located(prefix=where, file=config_file) from None

    if list(spec.file) == [""]:
        rec = read("", spec.file[""])
    else:
        rec = merge_records({p: read(p, f) for p, f in spec.file.items()})
    return Measurement(rec, spec, key=key, config_file=config_file)
