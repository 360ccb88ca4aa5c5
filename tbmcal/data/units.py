"""Physical units of measured channels: parsing, validation and the factor to SI."""

from __future__ import annotations

from typing import Any

from ..exceptions import ConfigError

#: Standard gravity (m/s²), used for g -> m/s².
G0 = 9.80665

QUANTITIES = ("acceleration", "force", "moment")

# canonical unit -> (quantity, factor to SI)
_UNITS: dict[str, tuple[str, float]] = {
    "g": ("acceleration", G0),
    "m/s2": ("acceleration", 1.0),
    "mm/s2": ("acceleration", 1e-3),
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "MN": ("force", 1e6),
    "N*m": ("moment", 1.0),
    "kN*m": ("moment", 1e3),
    "MN*m": ("moment", 1e6),
}

_ALIASES = {
    "g": "g",
    "gn": "g",
    "g0": "g",
    "m/s2": "m/s2",
    "m/s^2": "m/s2",
    "m/s²": "m/s2",
    "m s-2": "m/s2",
    "m*s^-2": "m/s2",
    "ms-2": "m/s2",
    "ms^-2": "m/s2",
    "mm/s2": "mm/s2",
    "mm/s^2": "mm/s2",
    "mm/s²": "mm/s2",
    "n": "N",
    "kn": "kN",
    "mn": "MN",
    "n*m": "N*m",
    "n·m": "N*m",
    "nm": "N*m",
    "n.m": "N*m",
    "n m": "N*m",
    "kn*m": "kN*m",
    "kn·m": "kN*m",
    "knm": "kN*m",
    "kn.m": "kN*m",
    "kn m": "kN*m",
    "mn*m": "MN*m",
    "mn·m": "MN*m",
    "mnm": "MN*m",
}


def normalize_unit(unit: str) -> str | None:
    """The canonical spelling of a known unit (``"m/s^2"`` -> ``"m/s2"``), else None."""
    u = str(unit).strip()
    if u in _UNITS:  # exact, case-sensitive first (``mN`` vs ``MN`` is not worth guessing)
        return u
    return _ALIASES.get(u.lower())


def units_for(quantity: str) -> list[str]:
    """Canonical units accepted for a quantity."""
    return [u for u, (q, _) in _UNITS.items() if q == quantity]


def check_unit(value: Any, key: str, quantity: str = "acceleration") -> str:
    """Validate a unit given in a config (e.g. a per-sensor ``units: g``).

    Returns the canonical unit; raises ConfigError naming ``key`` with the accepted units.
    """
    if quantity not in QUANTITIES:
        raise ConfigError(f"unknown quantity '{quantity}'; expected one of {QUANTITIES}", key=key)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(
            f"expected a unit ({' | '.join(units_for(quantity))}), found {value!r}", key=key
        )
    u = normalize_unit(value)
    if u is None or _UNITS[u][0] != quantity:
        what = "unknown unit" if u is None else f"'{u}' is a {_UNITS[u][0]} unit"
        raise ConfigError(
            f"{what} {value!r} for {quantity}; expected one of {' | '.join(units_for(quantity))}",
            key=key,
        )
    return u


def si_factor(unit: str) -> float:
    """Multiply a value in ``unit`` (canonical) by this to get SI."""
    return _UNITS[unit][1]


def unit_quantity(unit: str) -> str | None:
    """The quantity of a known unit string (any spelling), else None."""
    u = normalize_unit(unit)
    return None if u is None else _UNITS[u][0]
