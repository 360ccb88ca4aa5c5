"""The ``measurement:`` config section as typed specs, read once by :func:`parse_measurement_spec`.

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

Rules that need the log (a channel that exists, a band below its Nyquist frequency, a segment
inside it) are checked by :class:`~tbmcal.data.measurement.Measurement`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._spec import Kind, Rule, Segment, from_mapping, option, parse
from .._validate import as_str
from ..exceptions import ConfigError
from .signal import FilterSpec
from .timebase import ReadOptions
from .units import QUANTITIES, check_unit, normalize_unit, units_for

DETREND = ("none", "mean", "linear")
GAP_MODES = ("fail", "interpolate")


def _files(value: Any, key: str) -> dict[str, str]:
    """``file``: one path (prefix "") or ``{prefix: path}``, the paths as given."""
    if not isinstance(value, Mapping):
        return {"": as_str(value, key)}
    if not value:
        raise ConfigError("expected a file or a mapping prefix: file", key=key)
    for p in value:
        if not isinstance(p, str) or not p or "." in p:
            raise ConfigError(f"a file prefix must be a name without '.', found {p!r}", key=key)
    return {p: as_str(f, f"{key}.{p}") for p, f in value.items()}


def _time_scale(value: Any, key: str) -> float | str:
    """A number or a unit name (its value is checked where the time column is read)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ConfigError(f"expected a number or a unit (s, ms, us, ns), found {value!r}", key=key)
    return value


def _delimiter(value: Any, key: str) -> str:
    if not isinstance(value, str) or len(value) != 1:
        raise ConfigError(f"expected one character, found {value!r}", key=key)
    return value


def _names(what: str):
    """A kind: a list of ``what`` names, read as a tuple."""

    def names(value: Any, key: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
            raise ConfigError(f"expected a list of {what} names, found {value!r}", key=key)
        return tuple(value)

    return names


def _acceleration_unit(value: Any, key: str) -> str:
    return check_unit(value, key, "acceleration")


def _any_unit(value: Any, key: str) -> str:
    """A known unit of any quantity, canonical."""
    u = normalize_unit(str(value))
    if u is None:
        known = ", ".join(u for q in QUANTITIES for u in units_for(q))
        raise ConfigError(f"unknown unit {value!r}; expected one of {known}", key=key)
    return u


def _sign(value: Any, key: str) -> float:
    if isinstance(value, bool) or value not in (1, -1):
        raise ConfigError(f"expected 1 or -1, found {value!r}", key=key)
    return float(value)


def _gap_mode(value: Any, key: str) -> str:
    if value not in GAP_MODES:
        raise ConfigError(f"expected fail or interpolate, found {value!r}", key=key)
    return value


def _detrend(value: Any, key: str) -> str:
    """none | mean | linear; ``false`` / ``true`` mean none / linear."""
    if isinstance(value, bool):
        return "linear" if value else "none"
    return parse(value, DETREND, key)


@dataclass(frozen=True, kw_only=True)
class _FilterKeys:
    """The keys of a ``filter:`` mapping (Hz; order of the Butterworth prototype)."""

    highpass_hz: float | None = option(None, Rule.POSITIVE)
    lowpass_hz: float | None = option(None, Rule.POSITIVE)
    order: int = option(4, Rule.COUNT)

    def validate(self, key: str) -> None:
        hp, lp = self.highpass_hz, self.lowpass_hz
        if hp is not None and lp is not None and hp >= lp:
            raise ConfigError(f"highpass_hz ({hp:g}) must be below lowpass_hz ({lp:g})", key=key)


def _filter(value: Any, key: str) -> FilterSpec:
    """A ``{highpass_hz, lowpass_hz, order}`` mapping as the FilterSpec that names ``key``."""
    f = from_mapping(_FilterKeys, value, key)
    return FilterSpec(f.highpass_hz, f.lowpass_hz, f.order, key=key)


@dataclass(frozen=True, kw_only=True)
class Gaps:
    """What to do with NaN runs and missing samples; ``max_s`` (s) the longest filled gap
    (None: 10 samples)."""

    mode: str = option(kind=_gap_mode)
    max_s: float | None = option(None, Rule.POSITIVE)


def _gaps(value: Any, key: str) -> Gaps:
    """``gaps``: a mode, or ``{mode, max_s}``."""
    if isinstance(value, Mapping):
        return from_mapping(Gaps, value, key)
    return Gaps(mode=_gap_mode(value, key))


@dataclass(frozen=True, kw_only=True)
class ChannelOptions:
    """Per-channel options: sign (1 | -1), offset_s (s, later by that much), units."""

    sign: float = option(1.0, _sign)
    offset_s: float = option(0.0, Rule.FINITE)
    units: str | None = option(None, _any_unit)


def _channels(value: Any, key: str) -> dict[str, ChannelOptions]:
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"expected a mapping channel: {{sign, offset_s, units}}, found {value!r}", key=key
        )
    return {str(n): from_mapping(ChannelOptions, o, f"{key}.{n}") for n, o in value.items()}


@dataclass(frozen=True, kw_only=True)
class AlignSpec:
    """Channels to align on ``reference`` by cross-correlation within ``max_lag_s`` (s), in
    the band of ``filter`` (default: the configured filter)."""

    reference: str = option(kind=Kind.STR)
    max_lag_s: float = option(1.0, Rule.POSITIVE)
    channels: tuple[str, ...] | None = option(None, _names("channel"))
    filter: FilterSpec | None = option(None, _filter)


@dataclass(frozen=True, kw_only=True)
class MeasurementSpec:
    """The validated ``measurement:`` section (see the module docstring for each key).

    ``file`` maps a prefix ("" for a single file) to the path as given; it is resolved where
    the log is read."""

    file: Mapping[str, str] = option(kind=_files)
    time_column: str | None = option(None, Kind.STR)
    sample_rate_hz: float | None = option(None, Rule.POSITIVE)
    time_scale: float | str | None = option(None, _time_scale)
    delimiter: str | None = option(None, _delimiter)
    columns: tuple[str, ...] | None = option(None, _names("column"))
    group: str | None = option(None, Kind.STR)
    units: str | None = option(None, _acceleration_unit)
    segment: Segment = option(kind=Segment, factory=Segment)
    filter: FilterSpec = option(kind=_filter, factory=FilterSpec)
    gaps: Gaps = option(kind=_gaps, factory=lambda: Gaps(mode="fail"))
    detrend: str = option("none", _detrend)
    warmup_s: float | None = option(None, Rule.NONNEGATIVE)
    channels: Mapping[str, ChannelOptions] = option(kind=_channels, factory=dict)
    align: AlignSpec | None = option(None, AlignSpec)
    time_tolerance: float = option(0.05, Rule.POSITIVE)
    clip_fraction: float = option(0.01, Rule.POSITIVE)

    def validate(self, key: str) -> None:
        if self.time_column is not None and self.sample_rate_hz is not None:
            raise ConfigError(
                "give either time_column or sample_rate_hz, not both", key=f"{key}.sample_rate_hz"
            )

    def read_options(self, key: str = "measurement") -> ReadOptions:
        """How the readers find the time base; messages name ``key``."""
        return ReadOptions(
            time_column=self.time_column,
            sample_rate_hz=self.sample_rate_hz,
            time_scale=self.time_scale,
            delimiter=self.delimiter,
            columns=self.columns or None,
            group=self.group,
            key=key,
        )


def parse_measurement_spec(
    data: Any, *, key: str = "measurement", config_file: str | None = None
) -> MeasurementSpec:
    """Read a ``measurement:`` mapping; ConfigError names ``config_file``, the key path and
    the nearest key."""
    try:
        return from_mapping(MeasurementSpec, data, key)
    except ConfigError as exc:
        raise exc.located(file=config_file) from None
