"""What ``tbmcal sweep`` can vary: a model value (spring, body, damping, template parameter,
``load_scale``) or a numeric key of an excitation entry, named as the CLI names it, with its
unit and the rule its values must follow."""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .._validate import nearest
from ..config import Config
from ..exceptions import ConfigError, TbmcalWarning
from ..model import values as model_values
from ..model.model import ROTATIONS
from ..simulation.load_specs import INTEGER_KEYS, numeric_keys, spec_class
from .scenario import Scenario, build_scenario

_EXPLICIT = re.compile(r"^excitation\[(\d+)\]\.(.+)$")


@dataclass(frozen=True)
class SweepParam:
    """A resolved ``--param``: what it sets and its unit.

    ``kind`` is ``"model"`` (a model value or template parameter, set like ``--params``) or
    ``"load"`` (key ``path`` of excitation entry ``entry``); ``key`` is its config key path.
    """

    name: str
    kind: str
    key: str
    unit: str
    entry: int | None = None
    path: tuple[str, ...] = ()
    integer: bool = False


def parse_values(text: str | Sequence[float]) -> list[float]:
    """``"V1,V2,..."`` → floats; ConfigError naming ``--values`` for an empty list, an empty
    item or a non-numeric / non-finite one."""
    if not isinstance(text, str):
        items = list(text)
    else:
        items = [s.strip() for s in text.split(",")]
        if not text.strip():
            raise ConfigError(
                "expected a comma-separated list of numbers, found ''", key="--values"
            )
    if not items:
        raise ConfigError("expected at least one value", key="--values")
    out = []
    for i, s in enumerate(items):
        if isinstance(s, str) and not s:
            raise ConfigError(f"item {i + 1} of {text!r} is empty", key="--values")
        try:
            x = float(s)
        except (TypeError, ValueError):
            raise ConfigError(
                f"expected a number, found {s!r} (item {i + 1})", key="--values"
            ) from None
        if not math.isfinite(x):
            raise ConfigError(f"expected a finite number, found {s!r}", key="--values")
        out.append(x)
    return out


def _entries(cfg: Config) -> list[Mapping[str, Any]]:
    return list(cfg.excitation_entries)


def _numeric_leaves(d: Mapping[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            out += _numeric_leaves(v, (*prefix, str(k)))
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out.append((*prefix, str(k)))
    return out


def _entry_keys(e: Mapping[str, Any]) -> list[tuple[str, ...]]:
    """The numeric keys of an excitation entry: its own, plus the generator's known ones."""
    keys = _numeric_leaves({k: v for k, v in e.items() if k != "generator"})
    cls = spec_class(e.get("generator"), e.get("mode", "cutters"))
    known = [name for name, _ in numeric_keys(cls)] if cls is not None else []
    for name in known:
        path = tuple(name.split("."))
        if path not in keys and not _blocked(e, path):
            keys.append(path)
    return keys


def _blocked(e: Mapping[str, Any], path: tuple[str, ...]) -> bool:
    """True when a parent of ``path`` in ``e`` is a non-mapping (fluctuation: 0.3 vs .axial)."""
    node: Any = e
    for part in path[:-1]:
        node = node.get(part) if isinstance(node, Mapping) else None
        if node is None:
            return False
        if not isinstance(node, Mapping):
            return True
    return isinstance(node, Mapping) and isinstance(node.get(path[-1]), Mapping)


def model_names(scenario: Scenario) -> list[str]:
    """The model values and numeric template parameters a sweep (or ``--params``) can set."""
    return list(_model_values(scenario))


def _model_values(scenario: Scenario) -> dict[str, model_values.ValueName]:
    names = model_values.names(scenario.model).items()
    return {n: v for n, v in names if v.numeric}


def load_names(cfg: Config) -> list[str]:
    """Every explicit load parameter name, ``excitation[i].KEY``."""
    return [
        f"excitation[{i}]." + ".".join(p)
        for i, e in enumerate(_entries(cfg))
        for p in _entry_keys(e)
    ]


def resolve_param(cfg: Config, name: str, scenario: Scenario | None = None) -> SweepParam:
    """What ``name`` sets (module docstring: the naming rules); ConfigError naming ``--param``
    with the nearest valid name for an unknown or ambiguous one."""
    sc = scenario or build_scenario(cfg)
    mvalues = _model_values(sc)
    if name in mvalues:
        also = [
            f"excitation[{i}]." + ".".join(q)
            for i, e in enumerate(_entries(cfg))
            if "generator" in e
            for q in _entry_keys(e)
            if ".".join(q) == name or q[-1] == name
        ]
        if also:
            warnings.warn(
                f"'{name}' is a model parameter and also a load parameter: sweeping the "
                f"model's (give {also[0]} for the load's)",
                TbmcalWarning,
                stacklevel=2,
            )
        v = mvalues[name]
        return SweepParam(name, "model", v.key, v.unit, integer=v.integer)
    entries = _entries(cfg)
    m = _EXPLICIT.match(name)
    if m:
        i, path = int(m.group(1)), tuple(m.group(2).split("."))
        if i >= len(entries):
            raise ConfigError(
                f"unknown parameter '{name}': the config has {len(entries)} excitation "
                f"entr{'y' if len(entries) == 1 else 'ies'}",
                key="--param",
                file=cfg.file,
            )
        if path in _entry_keys(entries[i]):
            return _load_param(name, i, path)
    else:
        hits = []
        for i, e in enumerate(entries):
            if "generator" not in e:
                continue
            for path in _entry_keys(e):
                if ".".join(path) == name or path[-1] == name:
                    hits.append((i, path))
        if len(hits) == 1:
            return _load_param(name, *hits[0])
        if len(hits) > 1:
            opts = ", ".join(f"excitation[{i}]." + ".".join(p) for i, p in hits)
            raise ConfigError(
                f"'{name}' is ambiguous: it is a key of several excitation entries; use one "
                f"of {opts}",
                key="--param",
                file=cfg.file,
            )
    raise ConfigError(_unknown_message(name, sc, cfg), key="--param", file=cfg.file)


def _load_param(name: str, entry: int, path: tuple[str, ...]) -> SweepParam:
    key = f"excitation[{entry}]." + ".".join(path)
    unit = model_values.suffix_unit(key)
    return SweepParam(name, "load", key, unit, entry, path, integer=path[-1] in INTEGER_KEYS)


def _unknown_message(name: str, sc: Scenario, cfg: Config) -> str:
    mnames = model_names(sc)
    lnames = load_names(cfg)
    plain = [
        ".".join(p) if len(p) == 1 else p[-1]
        for e in _entries(cfg)
        if "generator" in e
        for p in _entry_keys(e)
    ]
    near = nearest(name, mnames + lnames + plain)
    head = f"unknown parameter '{name}'; " + (f"did you mean '{near}'? " if near else "")
    tp = model_values.template_names(sc.model)
    springs = [s.name for s in sc.model.springs]
    bodies = [b.name for b in sc.model.bodies]

    def few(xs: list[str], n: int = 8) -> str:
        return ", ".join(xs[:n]) + (f", ... ({len(xs)} in all)" if len(xs) > n else "")

    parts = []
    if tp:
        parts.append(f"template parameters {few(tp)}")
    parts.append(f"springs {few(springs)} (or SPRING.{', .'.join(model_values.SPRING_FIELDS)})")
    parts.append(f"bodies {few(bodies)} as BODY.mass, BODY.inertia.{'|'.join(ROTATIONS)}")
    parts.append(", ".join([*model_values.DAMPING, model_values.LOAD_SCALE]))
    gens = [i for i, e in enumerate(_entries(cfg)) if "generator" in e]
    if len(gens) == 1:
        keys = [".".join(p) for p in _entry_keys(_entries(cfg)[gens[0]])]
        parts.append(f"load parameters {few(keys, 12)} (or excitation[{gens[0]}].KEY)")
    elif lnames:
        parts.append(f"load parameters {few(lnames, 12)}")
    return head + "valid: " + "; ".join(parts)
