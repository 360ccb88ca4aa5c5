"""The excitation generators' entries as typed specs, each read once (tbmcal/_spec.py).

``cutterhead_spec(entry, key)`` reads a ``generator: cutterhead_loads`` entry into
:class:`CutterLoads` (mode ``cutters``) or :class:`StatisticalLoads` (mode ``statistical``);
``impacts_spec(entry, key)`` reads a ``generator: actuator_impacts`` one into
:class:`ActuatorImpacts`. Keys, units and defaults: docs/templates.md ("Cutterhead loads").
:func:`numeric_keys` lists the numeric keys of a spec (what ``tbmcal sweep`` can vary).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._spec import Kind, Rule, from_mapping, keys_of, option
from .._validate import as_float, as_str
from ..exceptions import ConfigError

COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")
MODES = ("cutters", "statistical")
TORQUE_LAW = (212.9, 1659.0)  # [A] eq. 9: T_L = a·p + b, kN·m with p in mm/rev
#: the highest band edge the generator synthesises (its own grid then runs at 8192 Hz)
MAX_BAND_HZ = 500.0


# -- value kinds of the generator keys -------------------------------------------------------
def _components(value: Any, key: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple) or any(c not in COMPONENTS for c in value):
        raise ConfigError(f"expected a list of {', '.join(COMPONENTS)}, found {value!r}", key=key)
    return tuple(value)


def _motor_count(value: Any, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"expected a motor count >= 0, found {value!r}", key=key)
    return value


def _motor_dofs(value: Any, key: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple) or any(
        not isinstance(d, str) or "." not in d for d in value
    ):
        raise ConfigError(f"expected a list of 'body.rz' names, found {value!r}", key=key)
    return tuple(value)


def _band(value: Any, key: str) -> tuple[float, float]:
    """[low, high] (Hz), 0 <= low < high <= MAX_BAND_HZ."""
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ConfigError(f"expected [low_hz, high_hz], found {value!r}", key=key)
    lo = as_float(value[0], f"{key}[0]", nonnegative=True)
    hi = as_float(value[1], f"{key}[1]", positive=True)
    if hi <= lo:
        raise ConfigError(f"need low < high, found {value!r}", key=key)
    if hi > MAX_BAND_HZ:
        raise ConfigError(
            f"the generator synthesises up to {MAX_BAND_HZ:g} Hz, found {hi:g}", key=key
        )
    return lo, hi


def _interval(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False) -> Any:
    """The kind of a number in [lo, hi] ("(" / ")": that end excluded)."""
    text = f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}"

    def parse(value: Any, key: str) -> float:
        x = as_float(value, key)
        if x < lo or x > hi or (open_lo and x == lo) or (open_hi and x == hi):
            raise ConfigError(f"must be in {text}, found {x:g}", key=key)
        return x

    return parse


def _motor_balance(value: Any, key: str) -> str:
    how = as_str(value, key)
    if how not in ("mean", "instantaneous"):
        raise ConfigError(f"unknown motor_balance '{how}'; valid: mean, instantaneous", key=key)
    return how


def _numbers(nonnegative: bool) -> Any:
    """The kind of a list of numbers (>= 0 if ``nonnegative``) of an explicit layout."""

    def parse(value: Any, key: str) -> tuple[float, ...]:
        if not isinstance(value, list):
            raise ConfigError(
                "give both radii_m and angles_deg as lists", key=key.rsplit(".", 1)[0]
            )
        return tuple(
            as_float(x, f"{key}[{i}]", nonnegative=nonnegative) for i, x in enumerate(value)
        )

    return parse


# -- cutters mode ----------------------------------------------------------------------------
# defaults: class II rock (BQ 451-550, UCS ~100 MPa), 19-inch cutters, 8.53 m head
@dataclass(frozen=True, kw_only=True)
class Rock:
    """Rock strength (MPa)."""

    ucs_mpa: float = option(100.0, Rule.POSITIVE)
    tensile_mpa: float = option(8.0, Rule.POSITIVE)


@dataclass(frozen=True, kw_only=True)
class Cutter:
    """Disc cutter geometry (m) and the CSM constants C and ψ; spacing None: from the layout."""

    radius_m: float = option(0.2413, Rule.POSITIVE)
    tip_width_m: float = option(0.019, Rule.POSITIVE)
    spacing_m: float | None = option(None, Rule.POSITIVE)
    c: float = option(2.12, Rule.POSITIVE)
    psi: float = option(0.2, _interval(-0.2, 0.2))


@dataclass(frozen=True, kw_only=True)
class Layout:
    """The cutters on the face: a multi-arm spiral, or explicit radii (m) and angles (deg)."""

    count: int = option(55, Rule.COUNT)
    face_radius_m: float = option(4.265, Rule.POSITIVE)
    arms: int = option(6, Rule.COUNT)
    twist_deg: float = option(30.0, Rule.FINITE)
    radii_m: tuple[float, ...] | None = option(None, _numbers(nonnegative=True))
    angles_deg: tuple[float, ...] | None = option(None, _numbers(nonnegative=False))

    def validate(self, key: str) -> None:
        if self.radii_m is None and self.angles_deg is None:
            return
        if self.radii_m is None or self.angles_deg is None or not self.radii_m:
            raise ConfigError("give both radii_m and angles_deg as lists", key=key)
        if len(self.radii_m) != len(self.angles_deg):
            raise ConfigError(
                f"radii_m has {len(self.radii_m)} entries, angles_deg {len(self.angles_deg)}",
                key=key,
            )


@dataclass(frozen=True, kw_only=True)
class Impacts:
    """Occasional cutter impacts: Poisson rate (1/s), peak factor, half-sine duration (s)."""

    rate_hz: float = option(0.2, Rule.NONNEGATIVE)
    factor: float = option(2.0, Rule.NONNEGATIVE)
    duration_s: float = option(0.02, Rule.POSITIVE)


@dataclass(frozen=True, kw_only=True)
class Composite:
    """A soft/hard face: soft rock beyond a straight interface at ``interface_m`` (m) from the
    centre, or covering ``soft_share`` of the face, toward ``direction_deg``."""

    interface_m: float | None = option(None, Rule.FINITE)
    soft_share: float | None = option(None, _interval(0.0, 1.0, open_lo=True, open_hi=True))
    direction_deg: float = option(90.0, Rule.FINITE)
    soft_ucs_mpa: float = option(60.0, Rule.POSITIVE)
    soft_tensile_mpa: float | None = option(None, Rule.POSITIVE)
    hard_coefficient: float = option(1.2438, Rule.POSITIVE)

    def validate(self, key: str) -> None:
        if (self.interface_m is None) == (self.soft_share is None):
            raise ConfigError("give exactly one of interface_m or soft_share", key=key)

    @property
    def soft_tensile(self) -> float:
        """Tensile strength of the soft rock (MPa; default UCS / 12.5)."""
        if self.soft_tensile_mpa is not None:
            return self.soft_tensile_mpa
        return self.soft_ucs_mpa / 12.5


# -- statistical mode ------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Rms:
    """RMS levels (kN, kN·m); None: [A] table 4 at the penetration."""

    torque_knm: float | None = option(None, Rule.NONNEGATIVE)
    axial_kn: float | None = option(None, Rule.NONNEGATIVE)
    lateral_kn: float | None = option(None, Rule.NONNEGATIVE)
    vertical_kn: float | None = option(None, Rule.NONNEGATIVE)
    overturning_y_knm: float | None = option(None, Rule.NONNEGATIVE)
    overturning_x_knm: float | None = option(None, Rule.NONNEGATIVE)


@dataclass(frozen=True, kw_only=True)
class TorqueLaw:
    """Mean torque T_L = a·p + b (kN·m, p in mm/rev)."""

    a_knm: float = option(TORQUE_LAW[0], Rule.FINITE)
    b_knm: float = option(TORQUE_LAW[1], Rule.FINITE)


def _torque_law(value: Any, key: str) -> TorqueLaw | None:
    """false: none; true: [A]'s law; a mapping: its coefficients."""
    if value is False:
        return None
    if value is True:
        return TorqueLaw()
    return from_mapping(TorqueLaw, value, key)


@dataclass(frozen=True, kw_only=True)
class Fluctuation:
    """Fluctuation of torque and axial force, as a fraction of their mean."""

    torque: float = option(0.03, Rule.NONNEGATIVE)
    axial: float = option(0.09, Rule.NONNEGATIVE)


# -- the generator entries -------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class CutterheadLoads:
    """The keys of a ``cutterhead_loads`` entry common to both modes."""

    generator: str = option("cutterhead_loads", ("cutterhead_loads",))
    mode: str = option("cutters", MODES)
    penetration_mm: float = option(5.0, Rule.POSITIVE)
    rpm: float = option(5.0, Rule.POSITIVE)
    seed: int = option(0, Rule.WHOLE)
    body: str = option("cutterhead", Kind.STR)
    components: tuple[str, ...] = option(COMPONENTS, _components)
    motors: int | None = option(None, _motor_count)
    motor_dofs: tuple[str, ...] | None = option(None, _motor_dofs)
    ring_teeth: int = option(174, Rule.COUNT)
    pinion_teeth: int = option(14, Rule.COUNT)
    reducer_ratio: float = option(22.0, Rule.POSITIVE)
    gear_efficiency: float = option(1.0, _interval(0.0, 1.0, open_lo=True))
    motor_balance: str = option("mean", _motor_balance)
    motor_ripple: float = option(0.01, Rule.NONNEGATIVE)
    load_scale: float = option(1.0, Rule.NONNEGATIVE)
    include_mean: bool = option(True, Kind.BOOL)
    ramp_s: float = option(1.0, Rule.NONNEGATIVE)
    band_hz: tuple[float, float] = option((0.2, 80.0), _band)

    def validate(self, key: str) -> None:
        if self.motors is not None and self.motor_dofs is not None:
            raise ConfigError("give motors (a count) or motor_dofs (names), not both", key=key)

    @property
    def motor_dof_names(self) -> list[str]:
        """The motors' DOFs: ``motor_dofs``, else ``motor_1.rz`` … (``motors``, default 8)."""
        if self.motor_dofs is not None:
            return list(self.motor_dofs)
        return [f"motor_{i}.rz" for i in range(1, (8 if self.motors is None else self.motors) + 1)]

    @property
    def gear_ratio(self) -> float:
        """Cutterhead torque per unit motor torque: reducer × ring/pinion teeth × efficiency."""
        return self.reducer_ratio * self.ring_teeth / self.pinion_teeth * self.gear_efficiency


@dataclass(frozen=True, kw_only=True)
class CutterLoads(CutterheadLoads):
    """``mode: cutters``: every disc cutter's CSM force, fluctuation and impacts."""

    mode: str = option("cutters", ("cutters",))
    fluctuation: float = option(0.35, Rule.NONNEGATIVE)
    face_offset_m: float = option(0.8, Rule.FINITE)
    rock: Rock = option(kind=Rock, factory=Rock)
    cutter: Cutter = option(kind=Cutter, factory=Cutter)
    layout: Layout = option(kind=Layout, factory=Layout)
    impacts: Impacts = option(kind=Impacts, factory=Impacts)
    composite: Composite | None = option(None, Composite)

    def validate(self, key: str) -> None:
        super().validate(key)
        if self.penetration_mm / 1000.0 >= self.cutter.radius_m:
            raise ConfigError(
                f"penetration {self.penetration_mm} mm/rev must be below the cutter radius",
                key=f"{key}.penetration_mm",
            )


@dataclass(frozen=True, kw_only=True)
class StatisticalLoads(CutterheadLoads):
    """``mode: statistical``: mean + broadband + periodic part at RMS levels."""

    mode: str = option("statistical", ("statistical",))
    periodic_share: float = option(0.3, _interval(0.0, 1.0))
    fluctuation: Fluctuation = option(kind=Fluctuation, factory=Fluctuation)
    torque_law: TorqueLaw | None = option(None, _torque_law)
    rms: Rms = option(kind=Rms, factory=Rms)

    def validate(self, key: str) -> None:
        super().validate(key)
        if self.torque_law is not None and self.rms.torque_knm is not None:
            raise ConfigError(
                "give rms.torque_knm or torque_law, not both", key=f"{key}.torque_law"
            )
        missing = [
            f.name
            for f in dataclasses.fields(Rms)
            if getattr(self.rms, f.name) is None
            and not (f.name == "torque_knm" and self.torque_law is not None)
        ]
        if missing and not 3.0 <= self.penetration_mm <= 7.0:
            raise ConfigError(
                f"[A] table 4 covers 3-7 mm/rev, found {self.penetration_mm}; give rms values "
                "for " + ", ".join(missing),
                key=f"{key}.penetration_mm",
            )


@dataclass(frozen=True, kw_only=True)
class ActuatorImpacts:
    """An ``actuator_impacts`` entry: peak forces (kN) of the axial and horizontal actuators,
    Poisson rate (1/s), half-sine duration (s), peak spread (fraction)."""

    body: str = option("cutterhead", Kind.STR)
    seed: int = option(0, Rule.WHOLE)
    rate_hz: float = option(2.0, Rule.POSITIVE)
    duration_s: float = option(0.02, Rule.POSITIVE)
    spread: float = option(0.5, _interval(0.0, 1.0))
    axial_kn: float | None = option(None, Rule.POSITIVE)
    horizontal_kn: float | None = option(None, Rule.POSITIVE)
    load_scale: float = option(1.0, Rule.NONNEGATIVE)

    def validate(self, key: str) -> None:
        if self.axial_kn is None and self.horizontal_kn is None:
            raise ConfigError("give axial_kn, horizontal_kn or both (peak force, kN)", key=key)


def cutterhead_spec(
    entry: Mapping[str, Any], key: str = "excitation[0]"
) -> CutterLoads | StatisticalLoads:
    """A ``cutterhead_loads`` entry (with or without its ``generator`` key) as a spec;
    ConfigError naming ``<key>.<field>`` for a bad one."""
    if not isinstance(entry, Mapping):
        raise ConfigError(f"expected a mapping, found {entry!r}", key=key)
    mode = as_str(entry.get("mode", "cutters"), f"{key}.mode")
    if mode not in MODES:
        raise ConfigError(f"unknown mode '{mode}'; valid: cutters, statistical", key=f"{key}.mode")
    return from_mapping(CutterLoads if mode == "cutters" else StatisticalLoads, entry, key)


def impacts_spec(entry: Mapping[str, Any], key: str = "excitation[0]") -> ActuatorImpacts:
    """An ``actuator_impacts`` entry (without its ``generator`` key) as a spec."""
    if not isinstance(entry, Mapping):
        raise ConfigError(f"expected a mapping, found {entry!r}", key=key)
    return from_mapping(ActuatorImpacts, entry, key)


def spec_class(generator: Any, mode: Any = "cutters") -> type | None:
    """The spec class of a generator entry: by its ``mode`` for ``cutterhead_loads`` (the
    common keys' class for an unknown mode), None for an unknown generator."""
    if generator == "actuator_impacts":
        return ActuatorImpacts
    if generator != "cutterhead_loads":
        return None
    return {"cutters": CutterLoads, "statistical": StatisticalLoads}.get(
        mode if isinstance(mode, str) else "", CutterheadLoads
    )


def numeric_keys(cls: type, prefix: str = "") -> list[tuple[str, bool]]:
    """The numeric keys of spec ``cls`` in declaration order, nested ones dotted
    (``rock.ucs_mpa``): (key, whether it is an integer)."""
    hints = typing.get_type_hints(cls)
    out: list[tuple[str, bool]] = []
    for name, f in keys_of(cls).items():
        hint = hints[f.name]
        union = typing.get_origin(hint) in (typing.Union, types.UnionType)
        args = [a for a in (typing.get_args(hint) if union else (hint,)) if a is not type(None)]
        nested = [a for a in args if dataclasses.is_dataclass(a)]
        if nested:
            out += numeric_keys(nested[0], f"{prefix}{name}.")
        elif args and all(a in (int, float) for a in args):
            out.append((prefix + name, int in args))
    return out


#: the last part of every integer key of every generator (seed, motors, layout.count ...)
INTEGER_KEYS = frozenset(
    k.rsplit(".", 1)[-1]
    for cls in (CutterLoads, StatisticalLoads, ActuatorImpacts)
    for k, is_int in numeric_keys(cls)
    if is_int
)
