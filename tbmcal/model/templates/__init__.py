"""Built-in model templates: physical parameters → the explicit model form (a plain dict).

``expand(name, parameters)`` returns ``{"bodies": [...], "springs": [...]}`` plus
``"damping"`` when the template sets global damping (``modal_zeta > 0``); that dict is exactly
what ``tbmcal check --expand`` prints, so the expansion *is* the template. ``defaults(name)``
maps every parameter name to its default value. Parameters and defaults: docs/templates.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ..._validate import suggestion
from ...exceptions import ConfigError
from . import main_drive, reduced
from ._common import Param, Template, resolve
from .main_drive import mesh_gauge

#: the templates by name (:func:`register_template` adds one)
TEMPLATES: dict[str, Template] = {}


def register_template(
    name: str,
    build: Callable[[dict[str, Any], str], dict[str, Any]],
    parameters: Mapping[str, Param] | None = None,
    description: str = "",
    *,
    replace: bool = False,
) -> Template:
    """Add template ``name`` (config ``model.template: NAME``): ``build(values, key)`` turns
    its resolved ``parameters`` (name → :class:`Param`; none by default) into the explicit form
    ``{"bodies": [...], "springs": [...]}`` (a ConfigError naming ``key.parameters.NAME`` for a
    bad value). ValueError when the name is taken, unless ``replace``."""
    if name in TEMPLATES and not replace:
        raise ValueError(f"a template '{name}' is already registered")
    TEMPLATES[name] = Template(name, description, {} if parameters is None else parameters, build)
    return TEMPLATES[name]


register_template(main_drive.NAME, main_drive.build, main_drive.PARAMS, main_drive.DESCRIPTION)
register_template(reduced.NAME, reduced.build, reduced.PARAMS, reduced.DESCRIPTION)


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
    "Param",
    "Template",
    "defaults",
    "describe",
    "expand",
    "mesh_gauge",
    "register_template",
]
