"""The names of calibrated values, parsed once into a :class:`ValueName`.

A calibration, ``--params`` and ``tbmcal sweep`` set values by name (SI units):

- a spring ``NAME`` (its k) or ``NAME.k`` / ``NAME.c`` / ``NAME.backlash``;
- ``BODY.mass``, ``BODY.inertia.rx`` (ry, rz: the body's rotational DOFs);
- ``modal_zeta``, ``rayleigh.alpha``, ``rayleigh.beta`` (global damping);
- a parameter of the model's template (docs/templates.md), set by rebuilding the template;
- ``load_scale`` (every non-base load times this factor) and the excitation's levels
  (``impact_axial_kn``, ``impact_horizontal_kn``: the config names them, see
  :meth:`tbmcal.config.Scenario.level_names`).

Spring, body and damping values are set on the model directly (:func:`apply`); a template
parameter that is also one of those (``k_adl1_1``, ``cutterhead.mass``) is set directly too.
:class:`ModelFamily` is a model with the means to take any of these values (what a
calibration evaluates).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from ..exceptions import ConfigError
from ..value_rules import Rule
from .build import build_model
from .model import ROTATIONS, Model

#: a name's kind is one of these, set on the model directly (apply), or "template" (set by
#: rebuilding the template), "load_scale" or "level" (set on the loads)
DIRECT = ("spring", "body", "damping")
POSITIVE, NONNEGATIVE, FINITE = Rule.POSITIVE, Rule.NONNEGATIVE, Rule.FINITE
LOAD_SCALE = "load_scale"
#: damping names → the Damping field each sets, its unit, its rule (model.damping's specs)
DAMPING = {
    "modal_zeta": ("modal_zeta", "-", Rule.FRACTION),
    "rayleigh.alpha": ("rayleigh_alpha", "1/s", NONNEGATIVE),
    "rayleigh.beta": ("rayleigh_beta", "s", NONNEGATIVE),
}
SPRING_FIELDS = ("k", "c", "backlash")
#: a key's unit by the suffix of its last part (generator keys, excitation levels)
SUFFIX_UNITS = (
    ("_mm", "mm"),
    ("_mpa", "MPa"),
    ("_knm", "kN·m"),
    ("_kn", "kN"),
    ("_hz", "Hz"),
    ("_deg", "deg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_pa", "Pa"),
)
_CACHE = "_value_names"  # a model's names, kept in its __dict__ and handed on by apply()


@dataclass(frozen=True)
class ValueName:
    """A parsed name: what it sets and how its values are checked.

    ``target`` is the spring or body it belongs to ("" otherwise); ``field`` what it sets: a
    spring's ``k``/``c``/``backlash``, ``mass`` or ``inertia.rx``, a Damping field, the
    template parameter, "" for the loads. ``rule``: the :class:`~tbmcal.value_rules.Rule` its
    values obey (> 0, >= 0, in [0, 1), only finite); ``integer``: whole numbers.
    ``in_template``: a parameter of the model's template (config key
    ``model.parameters.NAME``); ``numeric``: False for a template's flags and lists.
    """

    name: str
    kind: str
    target: str
    field: str
    unit: str
    rule: Rule
    integer: bool = False
    in_template: bool = False
    numeric: bool = True

    @property
    def key(self) -> str:
        """Its config key path: ``model.parameters.NAME`` for a template parameter."""
        return f"model.parameters.{self.name}" if self.in_template else self.name

    def check(self, value: float) -> float:
        """``value`` as a float; a ConfigError (key: the name) if it breaks the rule."""
        x = float(value)
        if not self.rule.admits(x):
            raise ConfigError(f"must be {self.rule} and finite, found {x:g}", key=self.name)
        return x


def _spring_names(model: Model) -> Iterable[ValueName]:
    for s in model.springs:
        rot = all(d.split(".")[1].startswith("r") for d in s.gauge)
        units = {
            "k": "N·m/rad" if rot else "N/m",
            "c": "N·m·s/rad" if rot else "N·s/m",
            "backlash": "rad" if rot else "m",
        }
        yield ValueName(s.name, "spring", s.name, "k", units["k"], POSITIVE)
        for f in SPRING_FIELDS:
            rule = POSITIVE if f == "k" else NONNEGATIVE
            yield ValueName(f"{s.name}.{f}", "spring", s.name, f, units[f], rule)


def _body_names(model: Model) -> Iterable[ValueName]:
    for b in model.bodies:
        yield ValueName(f"{b.name}.mass", "body", b.name, "mass", "kg", POSITIVE)
        for f in (f"inertia.{d}" for d in ROTATIONS if d in b.dofs):
            yield ValueName(f"{b.name}.{f}", "body", b.name, f, "kg·m²", POSITIVE)


def _catalogue(model: Model) -> dict[str, ValueName]:
    names = [ValueName(n, "damping", "", f, unit, r) for n, (f, unit, r) in DAMPING.items()]
    names += [*_spring_names(model), *_body_names(model)]
    out = {v.name: v for v in names}
    if model.template:
        from .templates import TEMPLATES

        for name, p in TEMPLATES[model.template].parameters.items():
            rule = p.kind if isinstance(p.kind, Rule) else FINITE
            out[name] = replace(
                out.get(name) or ValueName(name, "template", "", name, p.unit, rule),
                unit=p.unit,
                integer=rule.integer,
                in_template=True,
                numeric=p.numeric,
            )
    return out


def model_names(model: Model) -> Mapping[str, ValueName]:
    """Every name the model has → its ValueName: damping, springs, bodies, then the template's
    parameters (those that are also spring or body values keep their place). Read-only; kept
    on the model."""
    names = model.__dict__.get(_CACHE)
    if names is None:
        names = model.__dict__[_CACHE] = _catalogue(model)
    return names


_LOAD_SCALE = ValueName(LOAD_SCALE, "load_scale", "", "", "-", NONNEGATIVE)


def names(model: Model, levels: Iterable[str] = ()) -> dict[str, ValueName]:
    """Every name a calibration of ``model`` may set: the model's, ``load_scale`` and the
    excitation ``levels`` (names, kN), then the template parameters that set nothing else."""
    own = model_names(model)
    out = {n: v for n, v in own.items() if v.kind != "template"}
    out[LOAD_SCALE] = _LOAD_SCALE
    for n in levels:
        out[n] = ValueName(n, "level", "", "", suffix_unit(n), NONNEGATIVE)
    out.update({n: v for n, v in own.items() if v.kind == "template"})
    return out


def template_names(model: Model) -> list[str]:
    """The numeric parameters of the model's template, in the template's order."""
    if not model.template:
        return []
    from .templates import TEMPLATES

    own = model_names(model)
    return [n for n in TEMPLATES[model.template].parameters if own[n].numeric]


def storable(model: Model, levels: Iterable[str] = ()) -> list[str]:
    """The names :func:`write_config` can put into the config: all of :func:`names`, but for a
    template model only its parameters, damping, ``load_scale`` and the ``levels``."""
    every = names(model, levels)
    if not model.template:
        return list(every)
    return [n for n, v in every.items() if v.in_template or v.kind not in ("spring", "body")]


def apply(model: Model, values: Mapping[str, float]) -> Model:
    """A copy of ``model`` with spring, body and damping ``values`` (name → SI value) in place;
    KeyError for any other name, ConfigError naming a value that breaks its rule."""
    own = model_names(model)
    springs = {s.name: s for s in model.springs}
    bodies = {b.name: b for b in model.bodies}
    damping = model.damping
    for name, value in values.items():
        v = own.get(name)
        if v is None or v.kind not in DIRECT:
            raise KeyError(name)
        x = v.check(value)
        if v.kind == "damping":
            damping = replace(damping, **{v.field: x})
        elif v.kind == "spring":
            springs[v.target] = replace(springs[v.target], **{v.field: x})
        elif v.field == "mass":
            bodies[v.target] = replace(bodies[v.target], mass=x)
        else:
            b = bodies[v.target]
            bodies[v.target] = replace(b, inertia={**b.inertia, v.field.split(".")[1]: x})
    new = replace(
        model,
        springs=tuple(springs[s.name] for s in model.springs),
        bodies=tuple(bodies[b.name] for b in model.bodies),
        damping=damping,
    )
    for cached in ("_structure", _CACHE):  # values only: the same DOFs, gauges and names
        if cached in model.__dict__:
            new.__dict__[cached] = model.__dict__[cached]
    return new


def read(model: Model, name: str) -> float:
    """The model's current value of a spring, body or damping name (SI); KeyError otherwise."""
    v = model_names(model).get(name)
    if v is None or v.kind not in DIRECT:
        raise KeyError(name)
    if v.kind == "damping":
        return float(getattr(model.damping, v.field) or 0.0)
    if v.kind == "spring":
        return float(getattr(model.spring(v.target), v.field) or 0.0)
    b = model.body(v.target)
    return float(b.mass if v.field == "mass" else b.inertia[v.field.split(".")[1]])


def write_config(data: dict, values: Mapping[str, float], model: Model) -> None:
    """Write calibrated ``values`` into the config mapping ``data`` in place: damping into
    ``model.damping``; a template config's other values into ``model.parameters``, an explicit
    one's into its springs and bodies; ``load_scale`` multiplies every non-base excitation
    entry's ``scale`` (a generator's ``load_scale``). Levels are the caller's
    (:func:`tbmcal.app.scenario.set_load_levels`); KeyError for a name ``model`` lacks,
    ConfigError for a value that breaks its rule (the config would not load again)."""
    spec = data["model"]
    own = model_names(model)
    for name, value in values.items():
        if name == LOAD_SCALE:
            continue
        v = own.get(name)
        if v is None:
            raise KeyError(name)
        _write_model_value(spec, v, v.check(value))
    if LOAD_SCALE in values:
        scale = _LOAD_SCALE.check(values[LOAD_SCALE])
        for e in data.get("excitation") or []:
            if "base" not in e:
                key = "load_scale" if "generator" in e else "scale"
                e[key] = float(e.get(key, 1.0)) * scale


def _write_model_value(spec: dict, v: ValueName, value: float) -> None:
    if v.kind == "damping":
        damping = spec["damping"] = spec.get("damping") or {}
        if v.name == "modal_zeta":
            damping["modal_zeta"] = value
        else:
            damping.setdefault("rayleigh", {})[v.name.split(".")[1]] = value
    elif spec.get("template"):
        spec.setdefault("parameters", {})[v.name] = value
    else:
        entries = spec.get("springs" if v.kind == "spring" else "bodies") or []
        entry = next(e for e in entries if e["name"] == v.target)
        if v.field.startswith("inertia."):
            entry.setdefault("inertia", {})[v.field.split(".")[1]] = value
        else:
            entry[v.field] = value


def check_names(
    given: Iterable[str], valid: Collection[str], *, key: str, file: Any = None
) -> None:
    """ConfigError naming ``key`` (and ``file``) for the first name of ``given`` not in
    ``valid``, with the nearest valid one."""
    from .._validate import suggestion

    valid = set(valid)
    for name in given:
        if name not in valid:
            raise ConfigError(
                f"unknown parameter '{name}'; {suggestion(name, valid)}", key=key, file=file
            )


def suffix_unit(key: str) -> str:
    """The unit a key's last part names by its suffix (``penetration_mm`` → mm; ``rpm`` →
    rev/min), else "-"."""
    last = key.rsplit(".", 1)[-1]
    for suffix, unit in SUFFIX_UNITS:
        if last.endswith(suffix):
            return unit
    return {"rpm": "rev/min", "amplitude": "N or m/s²"}.get(last, "-")


@dataclass
class ModelFamily:
    """A model and how calibrated values change it: ``model`` as built, ``spec`` its ``model:``
    section as given (a template's parameters rebuild it, only when they change), ``levels``
    the excitation levels' names (what the solver scales the loads by, with ``load_scale``)."""

    model: Model
    spec: Mapping[str, Any]
    levels: tuple[str, ...] = ()
    # the last template model built: (its template parameter values, the model)
    _built: tuple[Any, Model] | None = field(default=None, init=False, repr=False, compare=False)

    def load_scales(self, values: Mapping[str, float]) -> float | dict[str, float]:
        """The load scale of ``values`` (default 1), or with excitation levels among them a
        mapping of ``load_scale`` and each level."""
        scale = float(values.get(LOAD_SCALE, 1.0))
        levels = {n: float(values[n]) for n in self.levels if n in values}
        return {LOAD_SCALE: scale, **levels} if levels else scale

    def model_for(self, values: Mapping[str, float]) -> tuple[Model, float | dict[str, float]]:
        """The model with ``values`` (name → SI value) in place, and :meth:`load_scales`."""
        own = model_names(self.model)
        direct, template = {}, {}
        for name, value in values.items():
            if name == LOAD_SCALE or name in self.levels:
                continue
            v = own.get(name)
            if v is not None and v.kind in DIRECT:
                direct[name] = value
            else:  # a template parameter, or an unknown name the template build will name
                template[name] = value
        model = self._template_for(template) if template else self.model
        return apply(model, direct) if direct else model, self.load_scales(values)

    def _template_for(self, parameters: Mapping[str, Any]) -> Model:
        key = tuple(sorted((k, type(v), v) for k, v in parameters.items()))
        if self._built is None or self._built[0] != key:
            spec = dict(self.spec)
            spec["parameters"] = {**(spec.get("parameters") or {}), **parameters}
            spec.pop("solver", None)
            self._built = (key, build_model(spec, check=False))
        return self._built[1]
