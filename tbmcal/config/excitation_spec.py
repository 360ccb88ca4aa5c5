"""The ``excitation`` entries that are not generators as typed specs, each read once
(tbmcal/_spec.py): a column of a load file (:class:`FileLoad`), a channel of the log
(:class:`ChannelLoad`) or a harmonic load (:class:`SineLoad`). Generator entries
(``generator:``) stay mappings here: tbmcal.simulation.load_specs reads them when their loads
are made, with any calibrated excitation levels in place. Keys: docs/config.md (excitation).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._spec import Kind, Rule, from_mapping, keys_of, option
from .._validate import as_float, check_keys, suggestion
from ..data.units import normalize_unit, si_factor, unit_quantity, units_for
from ..exceptions import ConfigError
from ..model import Model
from ..model.build import model_gauge
from ..model.model import TRANSLATIONS
from ..simulation import Load

EXCITATION_SOURCES = ("file", "channel", "generator", "sine")
#: how a logged channel is put onto a finer model grid: ``linear`` (the log taken as piecewise
#: linear between samples) or ``bandlimited`` (the anti-aliased polyphase resampler: right for a
#: log filtered before sampling; linear keeps only sinc²(f/fs) of a component at f)
INTERPOLATIONS = ("linear", "bandlimited")


def _model_ref(value: Any, key: str) -> Any:
    """A DOF reference as given; :meth:`_Entry.gauge_on` checks it against the model."""
    return value


def _gauge(value: Any, key: str) -> dict[Any, float]:
    """``{dof: coefficient}``, non-empty; the DOFs are checked against the model later."""
    if not isinstance(value, Mapping) or not value:
        raise ConfigError("expected a mapping {dof: coefficient}", key=key)
    return {d: as_float(c, f"{key}.{d}") for d, c in value.items()}


def _direction(value: Any, key: str) -> str:
    if value not in TRANSLATIONS:
        raise ConfigError(f"base direction must be x, y or z, found {value!r}", key=key)
    return value


@dataclass(frozen=True, kw_only=True)
class _Entry:
    """Where an entry acts, one of: ``dof`` (a force in N on a translation, a moment in N·m on
    a rotation), ``gauge`` ({dof: coefficient}: the load times the coefficient on each) or
    ``base`` (x, y or z: a ground acceleration, m/s²); ``units`` of its source, ``scale`` a
    factor on it."""

    dof: Any = option(None, _model_ref)
    gauge: dict[Any, float] | None = option(None, _gauge)
    base: str | None = option(None, _direction)
    units: str | None = option(None, Kind.STR)
    scale: float = option(1.0, Rule.FINITE)

    def validate(self, key: str) -> None:
        if sum(v is not None for v in (self.dof, self.gauge, self.base)) != 1:
            raise ConfigError("give exactly one of dof, gauge or base", key=key)

    @property
    def where(self) -> str:
        """The first part of the load's label ``where:what`` (``head.x``, ``x``, ``gauge``)."""
        return str(self.dof or self.base or "gauge")

    def gauge_on(self, model: Model, key: str) -> dict[str, float] | None:
        """The force's {DOF: coefficient} on ``model`` (its DOFs checked), None for a base
        entry."""
        if self.base is not None:
            return None
        return model_gauge(model, self.dof, self.gauge, key)

    def load(self, times: Any, values: Any, gauge: dict[str, float] | None) -> Load:
        """The entry's Load: ``values`` (N, N·m or m/s²) at ``times`` (s) on ``gauge``."""
        return Load(self.label, times, values, gauge=gauge, base=self.base,
                    scaled=self.base is None)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class _UnitEntry(_Entry):
    """An entry whose source is in ``units``: N (default), kN, ..., N·m, ... for a force or
    moment; m/s² (default), mm/s², g for a base acceleration (tbmcal.data.units)."""

    @property
    def unit(self) -> str:
        return self.units or ("m/s2" if self.base is not None else "N")

    @property
    def factor(self) -> float:
        """The SI factor of ``units`` times ``scale``."""
        return si_factor(normalize_unit(self.unit)) * self.scale

    def validate(self, key: str) -> None:
        super().validate(key)
        allowed = ("acceleration",) if self.base is not None else ("force", "moment")
        canonical = normalize_unit(self.unit)
        if canonical is None or unit_quantity(canonical) not in allowed:
            valid = [u for q in allowed for u in units_for(q)]
            raise ConfigError(
                f"unknown unit '{self.unit}'; {suggestion(self.unit, valid)}", key=f"{key}.units"
            )


@dataclass(frozen=True, kw_only=True)
class FileLoad(_UnitEntry):
    """``file`` + ``column``: a column of a CSV load file, its time (s) in ``time_column``
    (default: the first column)."""

    file: str = option(kind=Kind.STR)
    column: str = option(kind=Kind.STR)
    time_column: str | None = option(None, Kind.STR)

    @property
    def label(self) -> str:
        return f"{self.where}:{self.column}"


@dataclass(frozen=True, kw_only=True)
class ChannelLoad(_Entry):
    """``channel``: a channel of the measurement log (``units`` default: the log's unit for
    it), put onto the model grid as ``interpolate`` says (:data:`INTERPOLATIONS`)."""

    channel: str = option(kind=Kind.STR)
    interpolate: str = option("linear", INTERPOLATIONS)

    @property
    def label(self) -> str:
        return f"{self.where}:{self.channel}"


@dataclass(frozen=True, kw_only=True)
class Sine:
    """``sine``: amplitude (in the entry's units), frequency_hz (Hz, >= 0), phase_deg (deg)."""

    amplitude: float = option(kind=Rule.FINITE)
    frequency_hz: float = option(kind=Rule.NONNEGATIVE)
    phase_deg: float = option(0.0, Rule.FINITE)


@dataclass(frozen=True, kw_only=True)
class SineLoad(_UnitEntry):
    """``sine``: a harmonic load on the model's time grid."""

    sine: Sine = option(kind=Sine)

    @property
    def label(self) -> str:
        return f"{self.where}:sine"


ExcitationSpec = FileLoad | ChannelLoad | SineLoad
_KINDS: dict[str, type[ExcitationSpec]] = {
    "file": FileLoad,
    "channel": ChannelLoad,
    "sine": SineLoad,
}
#: every key of a non-generator entry (each kind takes its own of them)
EXCITATION_KEYS = tuple(dict.fromkeys(k for c in _KINDS.values() for k in keys_of(c)))


def read_excitation(entries: Any) -> tuple[ExcitationSpec | dict[str, Any], ...]:
    """The ``excitation`` list: a spec per entry, a generator entry as its mapping (copied);
    ConfigError naming ``excitation[i]...`` otherwise."""
    if entries is None:
        return ()
    if not isinstance(entries, list):
        raise ConfigError("expected a list of excitation entries", key="excitation")
    return tuple(read_entry(e, f"excitation[{i}]") for i, e in enumerate(entries))


def read_entry(e: Any, key: str) -> ExcitationSpec | dict[str, Any]:
    """One excitation entry at ``key`` (see :func:`read_excitation`)."""
    if not (isinstance(e, Mapping) and "generator" in e):  # generators check their own keys
        check_keys(e, key, EXCITATION_KEYS)
    sources = [s for s in EXCITATION_SOURCES if s in e]
    if len(sources) != 1:
        raise ConfigError(
            "give exactly one source: file (+ column), channel, generator or sine; found "
            + (", ".join(sources) or "none"),
            key=key,
        )
    if sources[0] == "generator":
        return dict(e)
    return from_mapping(_KINDS[sources[0]], e, key)
