"""The calibrated parameters: bounds, scale, ties, and the map to the optimizer's unit cube.

A config's ``calibrate.parameters`` section is a mapping ``name -> spec``::

    k_hdl1: {bounds: [3.0e8, 2.5e9], scale: log}
    k_adl1: {bounds: [3.0e9, 2.0e10], scale: log,
             drives: [k_adl1_1, k_adl1_2, k_adl1_3, k_adl1_4], split: equal}
    load_scale: {bounds: [0.5, 2.0], initial: 1.0}
    c_mesh: {value: 2.0e5, fixed: true}

Optimizers see only the *free* (non-fixed) parameters, as a point ``x`` in the unit cube
``[0, 1]^n`` (``n = len(space.free_names)``, config order). ``u = (v - lo) / (hi - lo)`` for
``scale: linear`` and ``u = (ln v - ln lo) / (ln hi - ln lo)`` for ``scale: log``. Values are in
the units of the model quantity they set (SI: N/m, kg, ...).

Ties: ``drives`` lists the model names one calibrated value sets. ``split: equal`` gives each
driven name ``value / len(drives)`` (the bounds hold for the total), ``split: same`` gives each
the value itself. Without ``drives`` a parameter drives the model name it is called by.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tbmcal._spec import Kind, Rule, from_mapping, option
from tbmcal._validate import as_float, as_str, suggestion
from tbmcal.exceptions import ConfigError

if TYPE_CHECKING:
    from tbmcal.model.values import ValueName

__all__ = ["Parameter", "ParameterSpace", "ParameterSpec", "read_parameters"]

_SCALES = ("linear", "log")
_SPLITS = ("equal", "same")


@dataclass(frozen=True)
class Parameter:
    """One calibrated quantity: bounds ``lo <= value <= hi``, scale, start value, ties."""

    name: str
    lo: float
    hi: float
    scale: str = "linear"
    initial: float = math.nan
    fixed: bool = False
    drives: tuple[str, ...] = ()
    split: str = "same"

    @property
    def targets_names(self) -> tuple[str, ...]:
        """The model names this parameter sets."""
        return self.drives or (self.name,)

    def to_unit(self, value: Any) -> np.ndarray:
        """Physical value(s) -> unit coordinate(s) (not clipped)."""
        v = np.asarray(value, dtype=float)
        if self.hi == self.lo:
            return np.zeros_like(v)
        if self.scale == "log":
            return (np.log(v) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: Any) -> np.ndarray:
        """Unit coordinate(s) -> physical value(s); u = 0 gives exactly lo, u = 1 exactly hi."""
        u = np.asarray(u, dtype=float)
        if self.scale == "log":
            v = np.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            v = self.lo + u * (self.hi - self.lo)
        v = np.where(u == 0.0, self.lo, v)
        return np.where(u == 1.0, self.hi, v)

    def split_value(self, value: float) -> dict[str, float]:
        """The value each driven model name gets."""
        names = self.targets_names
        share = value / len(names) if self.split == "equal" else value
        return {t: float(share) for t in names}

    def to_dict(self) -> dict[str, Any]:
        """Plain dict in config form (``from_config`` reads it back)."""
        d: dict[str, Any] = {"bounds": [self.lo, self.hi], "scale": self.scale}
        d["initial"] = self.initial
        if self.fixed:
            d["fixed"] = True
        if self.drives:
            d["drives"] = list(self.drives)
            d["split"] = self.split
        return d


class ParameterSpace:
    """An ordered set of Parameters and the map between the unit cube and physical values."""

    def __init__(self, parameters: Sequence[Parameter]):
        self.parameters: tuple[Parameter, ...] = tuple(parameters)
        self._free = tuple(p for p in self.parameters if not p.fixed)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_config(
        cls,
        parameters: Any,
        *,
        key: str = "calibrate.parameters",
        known_names: Collection[str] | Mapping[str, ValueName] | None = None,
    ) -> ParameterSpace:
        """The space of a ``calibrate.parameters`` mapping (:func:`read_parameters`, then
        :meth:`from_specs`); ConfigError names the key path."""
        return cls.from_specs(read_parameters(parameters, key), key=key, known_names=known_names)

    @classmethod
    def from_specs(
        cls,
        specs: Mapping[str, ParameterSpec],
        *,
        key: str = "calibrate.parameters",
        known_names: Collection[str] | Mapping[str, ValueName] | None = None,
    ) -> ParameterSpace:
        """The space of parameter specs read by :func:`read_parameters`.

        ``known_names``: the model names a parameter may drive (springs, body properties,
        template parameters); an unknown one is an error suggesting the nearest. Given as the
        model's ValueNames (:func:`tbmcal.model.values.names`), each name's declared rule
        checks the bounds (:func:`value_kind`). Bounds that let a positive quantity reach zero
        (a fraction reach 1), and a name driven twice, are errors too.
        """
        if not specs:
            raise ConfigError("no parameters to calibrate", key=key)
        known: Collection[str] | None = None  # a mapping keeps its declared rules
        if isinstance(known_names, Mapping):
            known = known_names
        elif known_names is not None:
            known = set(known_names)
        out: list[Parameter] = []
        driven_by: dict[str, str] = {}
        for name, spec in specs.items():
            pkey = f"{key}.{name}"
            p = spec.parameter(name)
            for i, t in enumerate(p.targets_names):
                tkey = f"{pkey}.drives[{i}]" if p.drives else pkey
                if known is not None and t not in known:
                    raise ConfigError(
                        f"'{t}' is not a parameter of the model; {suggestion(t, known)}",
                        key=tkey,
                    )
                _check_sign(p, t, spec.bounds is not None, pkey, known)
                if t in driven_by:
                    other = driven_by[t]
                    where = "twice in this list" if other == name else f"also by '{other}'"
                    raise ConfigError(f"'{t}' is driven {where}", key=tkey)
                driven_by[t] = name
            out.append(p)
        return cls(out)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain dict in config form; ``ParameterSpace.from_config(space.to_dict())`` equals it."""
        return {p.name: p.to_dict() for p in self.parameters}

    # -- names ----------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Every calibrated name (fixed ones included), config order."""
        return [p.name for p in self.parameters]

    @property
    def free_names(self) -> list[str]:
        """Names of the free parameters: the coordinates of x, in order."""
        return [p.name for p in self._free]

    @property
    def target_names(self) -> list[str]:
        """Every model name the space sets."""
        return [t for p in self.parameters for t in p.targets_names]

    @property
    def dim(self) -> int:
        """Number of free parameters (the optimizer's dimension)."""
        return len(self._free)

    def __len__(self) -> int:
        return self.dim

    def __getitem__(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ParameterSpace) and self.parameters == other.parameters

    def __repr__(self) -> str:
        return f"ParameterSpace({', '.join(self.names)}; {self.dim} free)"

    # -- mapping --------------------------------------------------------------------------
    def x0(self) -> np.ndarray:
        """The unit-cube point of the initial values."""
        return np.array([float(p.to_unit(p.initial)) for p in self._free])

    def to_unit(self, values: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
        """Physical values of the free parameters -> unit cube.

        ``values``: a mapping by name (extra names such as fixed ones are ignored) or an array
        ``(..., n)`` in ``free_names`` order.
        """
        if isinstance(values, Mapping):
            missing = [n for n in self.free_names if n not in values]
            if missing:
                raise KeyError(f"values lack free parameter(s) {missing}")
            arr = np.array([float(values[n]) for n in self.free_names])
        else:
            arr = np.asarray(values, dtype=float)
        self._check_shape(arr)
        cols = [p.to_unit(arr[..., i]) for i, p in enumerate(self._free)]
        return np.stack(cols, axis=-1) if cols else np.zeros(arr.shape)

    def from_unit(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """Unit cube -> physical values of the free parameters, same shape ``(..., n)``."""
        arr = np.asarray(x, dtype=float)
        self._check_shape(arr)
        cols = [p.from_unit(arr[..., i]) for i, p in enumerate(self._free)]
        return np.stack(cols, axis=-1) if cols else np.zeros(arr.shape)

    def clip(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """Project onto the unit cube (NaN is an error, not clipped)."""
        arr = np.asarray(x, dtype=float)
        if np.isnan(arr).any():
            raise ValueError("x contains NaN")
        return np.clip(arr, 0.0, 1.0)

    def values(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """Every calibrated name -> physical value at the unit point x (fixed at their value)."""
        phys = self.from_unit(np.asarray(x, dtype=float).reshape(-1))
        it = iter(phys)
        return {p.name: float(p.initial if p.fixed else next(it)) for p in self.parameters}

    def targets(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """Every driven model name -> value after ties (split) at the unit point x."""
        return self.expand(self.values(x))

    def expand(self, values: Mapping[str, float]) -> dict[str, float]:
        """Every driven model name -> value after ties (split), from each parameter's value."""
        out: dict[str, float] = {}
        for p in self.parameters:
            out.update(p.split_value(values[p.name]))
        return out

    def at_bounds(self, x: Sequence[float] | np.ndarray, tol: float = 1e-6) -> list[str]:
        """Free names whose unit coordinate is within tol of 0 or 1."""
        arr = np.asarray(x, dtype=float).reshape(-1)
        self._check_shape(arr)
        return [n for n, u in zip(self.free_names, arr, strict=True) if u <= tol or u >= 1 - tol]

    def _check_shape(self, arr: np.ndarray) -> None:
        if arr.ndim == 0 or arr.shape[-1] != self.dim:
            raise ValueError(f"expected shape (..., {self.dim}), found {arr.shape}")


#: what a model name is, by its ValueName's field (spring, body) or kind
_WHAT = {
    "k": "a stiffness",
    "c": "a damping coefficient",
    "backlash": "a backlash clearance",
    "mass": "a mass",
    "damping": "a damping value",
    "load_scale": "a load scale",
    "level": "an excitation level",
}


def value_kind(
    target: str, known: Collection[str] | Mapping[str, ValueName] | None
) -> tuple[Rule, str] | None:
    """(rule, what) for a model name a parameter drives: the rule its values obey and what the
    quantity is ("a stiffness"); None when it has no sign rule (a signed template parameter).

    With ``known`` a mapping name → :class:`~tbmcal.model.values.ValueName` (what
    :func:`tbmcal.model.values.names` gives), a name it holds takes the rule the model
    declares. Any other name (``known`` only names, or None) is read by its suffix: ``.k``, or
    a name with a ``NAME.k``, a stiffness (> 0); ``.c``, ``.backlash`` and the damping names
    >= 0; ``.mass``, ``.inertia.*`` > 0; else a parameter of a template, by its rule.
    """
    declared = known.get(target) if isinstance(known, Mapping) else None
    if declared is not None:
        return _declared_kind(declared)
    head, _, rest = target.partition(".")
    if target in ("modal_zeta", "rayleigh.alpha", "rayleigh.beta"):
        return Rule.FRACTION if target == "modal_zeta" else Rule.NONNEGATIVE, "a damping value"
    if rest in ("c", "backlash"):
        return Rule.NONNEGATIVE, _WHAT[rest]
    if rest in ("k", "mass") or (not rest and known is not None and f"{target}.k" in known):
        return Rule.POSITIVE, _WHAT[rest or "k"]
    if rest.startswith("inertia."):
        return Rule.POSITIVE, "an inertia"
    if not rest and (known is None or target in known):
        from tbmcal.model.templates import TEMPLATES

        for t in TEMPLATES.values():
            p = t.parameters.get(target)
            if p is not None and isinstance(p.kind, Rule) and not p.kind.signed:
                return p.kind, f"a template parameter ({p.unit})" if p.unit else "a value"
    return None


def _declared_kind(v: ValueName) -> tuple[Rule, str] | None:
    """(rule, what) of a name the model declares; None for a signed one."""
    if v.rule.signed:
        return None
    if v.kind == "template":
        return v.rule, f"a template parameter ({v.unit})" if v.unit else "a value"
    if v.field.startswith("inertia."):
        return v.rule, "an inertia"
    return v.rule, _WHAT.get(v.field) or _WHAT.get(v.kind) or "a value"


def _within(rule: Rule, x: float) -> bool:
    """Whether a bound ``x`` obeys ``rule`` (a whole-number rule: only its lower end)."""
    return x >= rule.lo if rule.integer else rule.admits(x)


def _check_sign(p: Parameter, target: str, bounded: bool, key: str,
                known: Collection[str] | None) -> None:  # fmt: skip
    """Bounds (or, not ``bounded``, a fixed value) that let a quantity break its rule (a
    positive one reach zero, a fraction reach 1): an error now, not a failed fit later."""
    kind = value_kind(target, known)
    if kind is None:
        return
    rule, what = kind
    n = len(p.targets_names) if p.split == "equal" else 1
    low_ok = _within(rule, p.lo / n)
    if low_ok and _within(rule, p.hi / n):
        return
    about = "" if target == p.name else f" ('{target}' it drives)"
    k = f"{key}.bounds" if bounded else f"{key}.value"
    found = f"[{p.lo:g}, {p.hi:g}]" if bounded else f"{p.lo:g}"
    raise ConfigError(
        f"{what}{about} must be {rule}, but the "
        f"{'bounds reach' if bounded else 'value is'} {found}; "
        f"give a range {'above zero' if not low_ok else rule}",
        key=k,
    )


def _bounds(raw: Any, key: str) -> tuple[float, float]:
    """``[lo, hi]``, two numbers (their order and sign: :meth:`ParameterSpec.validate`)."""
    if isinstance(raw, str) or not isinstance(raw, Sequence) or len(raw) != 2:
        raise ConfigError(f"expected [lo, hi], found {raw!r}", key=key)
    return as_float(raw[0], f"{key}[0]"), as_float(raw[1], f"{key}[1]")


def _drives(raw: Any, key: str) -> tuple[str, ...]:
    if isinstance(raw, str) or not isinstance(raw, Sequence) or not raw:
        raise ConfigError(f"expected a non-empty list of model names, found {raw!r}", key=key)
    return tuple(as_str(t, f"{key}[{i}]") for i, t in enumerate(raw))


@dataclass(frozen=True, kw_only=True)
class ParameterSpec:
    """One ``calibrate.parameters.NAME`` entry as read: ``bounds`` [lo, hi] (the quantity's
    unit), ``scale``, the start (``initial``, or ``value`` held when ``fixed``), ``drives`` (the
    model names it sets) and ``split`` (equal or same). :meth:`parameter` makes the
    :class:`Parameter`."""

    bounds: tuple[float, float] | None = option(None, _bounds)
    scale: str = option("linear", _SCALES)
    initial: float | None = option(None, Rule.FINITE)
    value: float | None = option(None, Rule.FINITE)
    fixed: bool = option(False, Kind.BOOL)
    drives: tuple[str, ...] = option((), _drives)
    split: str | None = option(None, _SPLITS)

    @property
    def start(self) -> float | None:
        """The given start value (``value`` or ``initial``), None for the default."""
        return self.value if self.value is not None else self.initial

    def validate(self, key: str) -> None:
        """The rules between the keys: one start value, inside bounds that are ordered and not
        empty (unless fixed), > 0 with scale: log; a split needs drives, several drives one."""
        if self.initial is not None and self.value is not None:
            raise ConfigError("give 'initial' or 'value', not both", key=f"{key}.value")
        start = self.start
        start_key = f"{key}.{'value' if self.value is not None else 'initial'}"
        log = self.scale == "log"
        if self.bounds is not None:
            lo, hi = self.bounds
            bkey = f"{key}.bounds"
            if lo > hi:
                raise ConfigError(f"inverted bounds: lo {lo!r} > hi {hi!r}", key=bkey)
            if lo == hi and not self.fixed:
                raise ConfigError(
                    f"empty bounds [{lo!r}, {hi!r}]: give lo < hi, or 'fixed: true'", key=bkey
                )
            if log and lo <= 0:
                raise ConfigError(f"scale: log needs bounds > 0, found [{lo!r}, {hi!r}]", key=bkey)
        elif self.fixed and start is not None:
            lo = hi = start
        else:
            need = "'bounds: [lo, hi]'" + (" or 'value'" if self.fixed else "")
            raise ConfigError(f"missing required key {need}", key=key)
        if start is not None:
            if log and start <= 0:
                raise ConfigError(f"must be > 0 with scale: log, found {start!r}", key=start_key)
            if not lo <= start <= hi:
                raise ConfigError(
                    f"{start!r} is outside the bounds [{lo!r}, {hi!r}]", key=start_key
                )
        if self.split is not None and not self.drives:
            raise ConfigError("'split' needs 'drives'", key=f"{key}.split")
        if self.split is None and len(self.drives) > 1:
            raise ConfigError(
                "a parameter that drives several names needs 'split: equal' (each gets an equal "
                "share of the total) or 'split: same' (each gets the value)",
                key=f"{key}.split",
            )

    def parameter(self, name: str) -> Parameter:
        """The Parameter ``name``: without a start value, the middle of the bounds (geometric
        for scale: log)."""
        start = self.start
        lo, hi = self.bounds if self.bounds is not None else (start, start)
        if start is None:
            start = math.sqrt(lo * hi) if self.scale == "log" else 0.5 * (lo + hi)
            start = min(max(start, lo), hi)
        return Parameter(name=name, lo=lo, hi=hi, scale=self.scale, initial=float(start),
                         fixed=self.fixed, drives=self.drives,
                         split=self.split or "same")  # fmt: skip


def read_parameters(parameters: Any, key: str = "calibrate.parameters") -> dict[str, ParameterSpec]:
    """A ``calibrate.parameters`` mapping ``name -> spec`` read into :class:`ParameterSpec`
    (empty when it is empty); ConfigError naming ``key.NAME...`` otherwise."""
    if not isinstance(parameters, Mapping):
        raise ConfigError(
            f"expected a mapping of parameter name -> spec, found "
            f"{type(parameters).__name__} {parameters!r}",
            key=key,
        )
    return {
        as_str(name, f"{key}.{name}"): from_mapping(ParameterSpec, spec, f"{key}.{name}")
        for name, spec in parameters.items()
    }
