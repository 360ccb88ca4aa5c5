"""The ``model:`` section as typed specs, read once (tbmcal/_spec.py).

:func:`read_model` reads the section into a :class:`ModelSpec`; a ``template`` is expanded to
its explicit bodies, springs and damping, which are read by the same specs. The DOF references
of the springs are checked against the bodies when the model is built (:mod:`.build`). Keys,
units and defaults: docs/config.md ("model").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._spec import Kind, Rule, from_mapping, option
from .._validate import as_float, as_str, check_keys, suggestion
from ..exceptions import ConfigError
from . import templates
from .model import DIRECTIONS, GROUND, INTEGRATORS, ROTATIONS


# -- value kinds ------------------------------------------------------------------------------
def _body_name(value: Any, key: str) -> str:
    name = as_str(value, key)
    if name == GROUND or "." in name:
        raise ConfigError(f"invalid body name '{name}' ('ground' is reserved, no dots)", key=key)
    return name


def _mass(value: Any, key: str) -> float:
    """A mass in kg, > 0."""
    mass = as_float(value, key)
    if mass <= 0:
        raise ConfigError(f"mass must be > 0 kg, found {value!r}", key=key)
    return mass


def _directions(value: Any, key: str) -> tuple[str, ...]:
    """A non-empty list of distinct directions (x y z rx ry rz)."""
    if not isinstance(value, list) or not value:
        raise ConfigError("expected a non-empty list of directions", key=key)
    for d in value:
        if d not in DIRECTIONS:
            raise ConfigError(f"unknown direction '{d}'; {suggestion(str(d), DIRECTIONS)}", key=key)
    if len(set(value)) != len(value):
        raise ConfigError("repeated direction", key=key)
    return tuple(value)


def _inertia(value: Any, key: str) -> dict[str, float]:
    """``{rx, ry, rz}`` in kg·m² (those given)."""
    check_keys(value, key, ROTATIONS)
    return {d: as_float(value[d], f"{key}.{d}") for d in ROTATIONS if d in value}


def _between(value: Any, key: str) -> tuple[Any, Any]:
    """``[dof_a, dof_b]`` as given; the model checks the references."""
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"expected [dof_a, dof_b], found {value!r}", key=key)
    return value[0], value[1]


def _gauge(value: Any, key: str) -> dict[Any, float]:
    """``{dof: coefficient}`` (references as given, coefficients as numbers)."""
    if not isinstance(value, Mapping) or not value:
        raise ConfigError("expected a mapping {dof: coefficient}", key=key)
    return {dof: as_float(c, f"{key}.{dof}") for dof, c in value.items()}


def _integrator(value: Any, key: str) -> str:
    name = as_str(value, key)
    if name not in INTEGRATORS:
        raise ConfigError(f"unknown integrator '{name}'; {suggestion(name, INTEGRATORS)}", key=key)
    return name


def _entries(cls: type, value: Any, key: str, what: str, noun: str = "") -> tuple[Any, ...]:
    """The list ``value`` of ``what`` as ``cls`` specs at ``key[i]``; with a ``noun``, their
    names are distinct."""
    if not isinstance(value, list):
        raise ConfigError(f"expected a list of {what}", key=key)
    out: list[Any] = []
    names: set[str] = set()
    for i, item in enumerate(value):
        spec = from_mapping(cls, item, f"{key}[{i}]")
        if noun:
            if spec.name in names:
                raise ConfigError(f"duplicate {noun} name '{spec.name}'", key=f"{key}[{i}].name")
            names.add(spec.name)
        out.append(spec)
    return tuple(out)


# -- the section's parts ----------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class BodySpec:
    """A rigid body: mass (kg), inertias about its axes (kg·m²), its DOFs."""

    name: str = option(kind=_body_name)
    mass: float = option(kind=_mass)
    dofs: tuple[str, ...] = option(kind=_directions)
    inertia: Mapping[str, float] = option(kind=_inertia, factory=dict)

    def validate(self, key: str) -> None:
        for d in self.dofs:
            if d in ROTATIONS and self.inertia.get(d, 0.0) <= 0:
                raise ConfigError(
                    f"rotational DOF '{d}' needs an inertia > 0 kg·m² "
                    f"(found {self.inertia.get(d)!r})",
                    key=f"{key}.inertia.{d}",
                )


@dataclass(frozen=True, kw_only=True)
class MeshErrorSpec:
    """A sinusoidal mesh error: amplitude (m), frequency (Hz), phase (deg)."""

    amplitude: float = option(kind=Rule.FINITE)
    frequency_hz: float = option(kind=Rule.NONNEGATIVE)
    phase_deg: float = option(0.0, Rule.FINITE)


def _mesh_errors(value: Any, key: str) -> tuple[MeshErrorSpec, ...]:
    return _entries(MeshErrorSpec, value, key, "mesh errors")


@dataclass(frozen=True, kw_only=True)
class MeshSpec:
    """A time-varying mesh stiffness k·(1 + eps·cos(2π f t + phase)) (f in Hz, phase in deg)
    and its mesh errors."""

    eps: float = option(0.0, Rule.FRACTION)
    frequency_hz: float = option(0.0, Rule.NONNEGATIVE)
    phase_deg: float = option(0.0, Rule.FINITE)
    errors: tuple[MeshErrorSpec, ...] = option((), _mesh_errors)

    def validate(self, key: str) -> None:
        if self.eps > 0 and self.frequency_hz == 0:
            raise ConfigError(
                "a varying mesh stiffness needs frequency_hz > 0", key=f"{key}.frequency_hz"
            )


@dataclass(frozen=True, kw_only=True)
class SpringSpec:
    """A spring-damper on ``between: [a, b]`` or a ``gauge`` {dof: coefficient} (references as
    given): k (N/m), c (N·s/m), backlash (half clearance, m), mesh stiffness."""

    name: str = option(kind=Kind.STR)
    between: tuple[Any, Any] | None = option(None, _between)
    gauge: Mapping[Any, float] | None = option(None, _gauge)
    k: float = option(kind=Rule.NONNEGATIVE)
    c: float = option(0.0, Rule.NONNEGATIVE)
    backlash: float | None = option(None, Rule.NONNEGATIVE)
    mesh: MeshSpec | None = option(None, MeshSpec)

    def validate(self, key: str) -> None:
        if (self.between is None) == (self.gauge is None):
            raise ConfigError("give exactly one of 'between' or 'gauge'", key=key)


def _bodies(value: Any, key: str) -> tuple[BodySpec, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError("expected a non-empty list of bodies", key=key)
    return _entries(BodySpec, value, key, "bodies", "body")


def _springs(value: Any, key: str) -> tuple[SpringSpec, ...]:
    return _entries(SpringSpec, value, key, "springs", "spring")


@dataclass(frozen=True, kw_only=True)
class RayleighSpec:
    """Rayleigh damping C += alpha·M + beta·K: alpha in 1/s, beta in s."""

    alpha: float = option(0.0, Rule.NONNEGATIVE)
    beta: float = option(0.0, Rule.NONNEGATIVE)


@dataclass(frozen=True, kw_only=True)
class DampingSpec:
    """Global damping: Rayleigh and/or a modal damping ratio (None: none)."""

    rayleigh: RayleighSpec = option(kind=RayleighSpec, factory=RayleighSpec)
    modal_zeta: float | None = option(None, Rule.FRACTION)


@dataclass(frozen=True, kw_only=True)
class NewmarkSpec:
    """Newmark-β constants: 0 <= beta <= 0.5, gamma >= 0.5."""

    beta: float = option(0.25, Rule.NONNEGATIVE)
    gamma: float = option(0.5, Rule.POSITIVE)

    def validate(self, key: str) -> None:
        if self.beta > 0.5 or self.gamma < 0.5:
            raise ConfigError(
                f"need 0 <= beta <= 0.5 and gamma >= 0.5 (found beta={self.beta}, "
                f"gamma={self.gamma}); gamma < 0.5 adds negative numerical damping",
                key=key,
            )


# -- the section ------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class ModelSpec:
    """The ``model:`` section (without ``solver``, config/sections.py's :class:`SolverSpec`).

    ``bodies``, ``springs``, ``damping``, ``newmark`` and ``integrator`` are None when not
    given (the integrator is then ``exact``); after :func:`read_model` a template's bodies,
    springs and damping are in place. ``dt`` and ``duration_s`` in s.
    """

    template: str | None = option(None, Kind.STR)
    parameters: Mapping[str, Any] = option(kind=Kind.MAP, factory=dict)
    bodies: tuple[BodySpec, ...] | None = option(None, _bodies)
    springs: tuple[SpringSpec, ...] | None = option(None, _springs)
    damping: DampingSpec | None = option(None, DampingSpec)
    dt: float = option(0.005, Rule.POSITIVE)
    newmark: NewmarkSpec | None = option(None, NewmarkSpec)
    integrator: str | None = option(None, _integrator)
    duration_s: float | None = option(None, Rule.POSITIVE)

    def validate(self, key: str) -> None:
        if self.template is not None:
            if self.bodies is not None or self.springs is not None:
                raise ConfigError(
                    "give either a template or explicit bodies/springs, not both", key=key
                )
        elif self.parameters:
            raise ConfigError("'parameters' needs a 'template'", key=f"{key}.parameters")
        elif self.bodies is None:
            raise ConfigError("missing 'bodies' (or a 'template')", key=key)
        if self.newmark is not None and self.integrator != "newmark":
            raise ConfigError(
                f"beta and gamma apply to integrator newmark, and the integrator is "
                f"{self.integrator or 'exact (the default)'}: add integrator: newmark "
                "to use them, or remove this key",
                key=f"{key}.newmark",
            )


def read_model(data: Any, key: str = "model") -> ModelSpec:
    """The ``model:`` mapping ``data`` as a :class:`ModelSpec`, a template expanded (its
    ``parameters`` over the template's defaults; a ``damping`` given overrides the
    template's); ConfigError naming the key path otherwise."""
    spec = from_mapping(ModelSpec, data, key)
    if spec.template is None:
        return spec
    explicit = templates.expand(spec.template, spec.parameters, key=key)
    damping = spec.damping
    if damping is None:
        damping = from_mapping(DampingSpec, explicit.get("damping"), f"{key}.damping")
    return dataclasses.replace(
        spec,
        bodies=_bodies(explicit["bodies"], f"{key}.bodies"),
        springs=_springs(explicit.get("springs") or [], f"{key}.springs"),
        damping=damping,
    )
