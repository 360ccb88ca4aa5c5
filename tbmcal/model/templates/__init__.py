"""Built-in model templates: physical parameters → the explicit model form (a plain dict).

``expand(name, parameters)`` returns ``{"bodies": [...], "springs": [...]}`` plus
``"damping"`` when the template sets global damping (``modal_zeta > 0``); that dict is exactly
what ``tbmcal check --expand`` prints, so the expansion *is* the template. ``defaults(name)``
maps every parameter name to its default value. Parameters and defaults: docs/templates.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..._validate import suggestion
from ...exceptions import ConfigError
from ._common import Param, resolve
from .main_drive import (
    MAIN_DRIVE_PARAMS,
    REDUCED_PARAMS,
    build_main_drive,
    build_reduced,
    mesh_gauge,
)


@dataclass(frozen=True)
class Template:
    """A named template: its parameters and the function building the explicit form."""

    name: str
    description: str
    parameters: Mapping[str, Param]
    build: Callable[[dict[str, Any], str], dict[str, Any]]


TEMPLATES: dict[str, Template] = {
    "tbm_main_drive": Template(
        "tbm_main_drive",
        "coupled main drive ([A], [B]; docs/templates.md): cutterhead, ring gear, N pinions and "
        "motors, support shell, main beam front and middle, gripper; 56 DOFs for N = 8",
        MAIN_DRIVE_PARAMS,
        build_main_drive,
    ),
    "tbm_reduced": Template(
        "tbm_reduced",
        "cutterhead, shield, main beam front and middle, gripper: axial, lateral, vertical "
        "and overturning DOFs (20), for test beds and quick studies",
        REDUCED_PARAMS,
        build_reduced,
    ),
}


def register_template(template: Template) -> Template:
    """Make ``template`` the ``model.template`` of its name (returns it)."""
    TEMPLATES[template.name] = template
    return template


def _template(name: str, key: str) -> Template:
    if name not in TEMPLATES:
        raise ConfigError(
            f"unknown template '{name}'; {suggestion(str(name), TEMPLATES)}",
            key=f"{key}.template",
        )
    return TEMPLATES[name]


def expand(name: str, parameters: Mapping[str, Any] | None, *, key: str = "model") -> dict:
    """The explicit model form of template ``name`` with ``parameters`` over its defaults.

    Raises ConfigError naming ``<key>.template`` for an unknown template and
    ``<key>.parameters.<name>`` for an unknown parameter (with the nearest valid name) or a bad
    value (non-positive mass or stiffness, wrong type, ...).
    """
    t = _template(name, key)
    values, _ = resolve(t.parameters, parameters or {}, key)
    return t.build(values, key)


def defaults(name: str, *, key: str = "model") -> dict[str, Any]:
    """Every parameter name of template ``name`` → its default value (derived ones resolved)."""
    values, _ = resolve(_template(name, key).parameters, {}, key)
    return values


def describe(name: str, *, key: str = "model") -> list[dict[str, Any]]:
    """One row per parameter: name, default, unit, doc (for ``check`` and the docs)."""
    d = defaults(name, key=key)
    return [
        {"name": p.name, "default": d[p.name], "unit": p.unit, "doc": p.doc}
        for p in _template(name, key).parameters.values()
    ]


__all__ = [
    "TEMPLATES",
    "Template",
    "defaults",
    "describe",
    "expand",
    "mesh_gauge",
    "register_template",
]
