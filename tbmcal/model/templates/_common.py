"""Shared machinery of the templates: typed parameters, spring and gauge helpers, damping.

A :class:`Template` is a set of named :class:`Param` (with defaults) plus a function that turns
the resolved parameter values into the explicit model form (bodies, springs, damping).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from ..._validate import as_float, suggestion
from ...exceptions import ConfigError
from ...value_rules import Rule

GROUND = "ground"
ROTATIONS = ("rx", "ry", "rz")


#: the kinds of a template parameter that is not a number: a flag, a list of angles (deg)
Flag = Literal["bool", "angles"]


@dataclass(frozen=True)
class Param:
    """One template parameter.

    ``kind``: a number's :class:`~tbmcal.value_rules.Rule` (``Rule.POSITIVE``: > 0,
    ``Rule.NONNEGATIVE``, ``Rule.FINITE``, ``Rule.FRACTION``: 0 <= v < 1, ``Rule.COUNT``: an
    integer >= 1), or ``"bool"``, ``"angles"`` (a list of degrees).
    ``derived``: default computed from the other (resolved) parameters when the user does not
    give this one (e.g. ``k_adl1_1 = k_adl1/4``, ``k_cyl`` from bore and stroke).
    """

    name: str
    default: Any
    unit: str
    doc: str
    kind: Rule | Flag = Rule.POSITIVE
    derived: Callable[[dict[str, Any]], Any] | None = field(default=None, compare=False)

    @property
    def numeric(self) -> bool:
        """Whether the parameter is a number (a calibration may set it)."""
        return isinstance(self.kind, Rule)


@dataclass(frozen=True)
class Template:
    """A named template: its parameters and the function building the explicit form from the
    resolved values and the config key (``build(values, key) -> dict``)."""

    name: str
    description: str
    parameters: Mapping[str, Param]
    build: Callable[[dict[str, Any], str], dict[str, Any]]


def _coerce(p: Param, value: Any, key: str) -> Any:
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, found {value!r}", key=key)
        return value
    if p.kind == "angles":
        if not isinstance(value, list | tuple) or not value:
            raise ConfigError(f"expected a list of angles in degrees, found {value!r}", key=key)
        return [as_float(v, f"{key}[{i}]") for i, v in enumerate(value)]
    return p.kind.check(value, key)


def resolve(
    params: Mapping[str, Param], given: Mapping[str, Any], key: str
) -> tuple[dict[str, Any], set[str]]:
    """Validate ``given`` against ``params``; return (values for every name, names given).

    Plain defaults are filled first, then derived ones in declaration order (so a derived
    value may use earlier derived values).
    """
    if given is None:
        given = {}
    if not isinstance(given, Mapping):
        raise ConfigError(f"expected a mapping, found {given!r}", key=f"{key}.parameters")
    values: dict[str, Any] = {}
    for name, value in given.items():
        pkey = f"{key}.parameters.{name}"
        if name not in params:
            raise ConfigError(
                f"unknown template parameter '{name}'; {suggestion(str(name), params)}",
                key=pkey,
            )
        values[name] = _coerce(params[name], value, pkey)
    out: dict[str, Any] = {}
    for name, p in params.items():
        if name in values:
            out[name] = values[name]
        elif p.derived is None:
            out[name] = list(p.default) if isinstance(p.default, list) else p.default
    for name, p in params.items():
        if name not in values and p.derived is not None:
            out[name] = p.derived(out)
    return {name: out[name] for name in params}, set(values)


def body(name: str, mass: float, dofs: list[str], **inertia: float) -> dict[str, Any]:
    """A body of the explicit form (mass kg, inertias kg·m² only for its rotational DOFs)."""
    b: dict[str, Any] = {"name": name, "mass": float(mass)}
    inert = {d: float(inertia[d]) for d in ROTATIONS if d in dofs}
    if inert:
        b["inertia"] = inert
    b["dofs"] = list(dofs)
    return b


def four_point(a: str, b: str, arm_v: float, arm_h: float) -> list[dict[str, float]]:
    """Gauges of the four axial points lower, left, upper, right (in that order, 1..4).

    A point at (px, py) in the x-y plane moves axially by u_z = z + rx·py − ry·px; the
    deformation is u_z(a) − u_z(b) (coefficients of rotations in m). ``b`` may be
    ``"ground"``. Rotational DOFs a body lacks are dropped by :func:`prune`.
    """
    points = [(0.0, -arm_v), (-arm_h, 0.0), (0.0, arm_v), (arm_h, 0.0)]
    gauges = []
    for px, py in points:
        g: dict[str, float] = {}
        for body_name, sign in ((a, 1.0), (b, -1.0)):
            if body_name == GROUND:
                continue
            g[f"{body_name}.z"] = sign
            if py:
                g[f"{body_name}.rx"] = sign * py
            if px:
                g[f"{body_name}.ry"] = -sign * px
        gauges.append(g)
    return gauges


def prune(gauge: Mapping[str, float], dofs: set[str]) -> dict[str, float]:
    """Drop gauge entries of DOFs that are not modelled (e.g. rx of a 3-DOF body)."""
    return {d: float(c) for d, c in gauge.items() if d in dofs and c != 0.0}


def effective_mass(gauge: Mapping[str, float], masses: Mapping[str, float]) -> float:
    """Mass the spring sees: 1/Σ(g_j²/m_j) (kg; kg·m² for a pure torsion gauge).

    Exact for one spring between rigid bodies with diagonal mass matrix; ``masses`` maps DOF
    name → mass (translations) or inertia (rotations).
    """
    s = sum(c * c / masses[d] for d, c in gauge.items())
    return 1.0 / s


def spring(
    name: str,
    gauge: Mapping[str, float],
    k: float,
    zeta: float,
    masses: Mapping[str, float],
    **extra: Any,
) -> dict[str, Any]:
    """A spring of the explicit form with c = 2ζ·sqrt(k·m_e) ([A], [C]; docs/templates.md).

    Two-DOF gauges {a: 1, b: −1} and one-DOF gauges {a: 1} are written as ``between``.
    """
    s: dict[str, Any] = {"name": name}
    items = list(gauge.items())
    if len(items) == 2 and items[0][1] == 1.0 and items[1][1] == -1.0:
        s["between"] = [items[0][0], items[1][0]]
    elif len(items) == 1 and items[0][1] == 1.0:
        s["between"] = [items[0][0], GROUND]
    else:
        s["gauge"] = {d: float(c) for d, c in items}
    s["k"] = float(k)
    s["c"] = float(2.0 * zeta * math.sqrt(k * effective_mass(gauge, masses))) if zeta else 0.0
    s.update(extra)
    return s


def dof_masses(bodies: list[dict[str, Any]]) -> dict[str, float]:
    """DOF name → mass (translations) or inertia (rotations) of the explicit bodies."""
    out = {}
    for b in bodies:
        for d in b["dofs"]:
            out[f"{b['name']}.{d}"] = b["inertia"][d] if d in ROTATIONS else b["mass"]
    return out


def check_positive(values: Mapping[str, Any], names: list[str], key: str) -> None:
    """Derived values must stay positive (e.g. a dead length that a stroke cannot undo)."""
    for n in names:
        if not values[n] > 0:
            raise ConfigError(f"must be > 0, found {values[n]!r}", key=f"{key}.parameters.{n}")
