"""Building an optimizer from the config's ``calibrate.optimizer`` section (see the package)."""

from __future__ import annotations

from collections.abc import Mapping
from importlib import import_module
from typing import Any

from ..._spec import from_mapping, keys_of
from ..._validate import as_str, check_keys, suggestion
from ...exceptions import ConfigError
from . import REGISTRY
from .base import Optimizer

__all__ = ["get_optimizer", "optimizer_class", "optimizer_section"]


def optimizer_class(name: str) -> type[Optimizer]:
    """The optimizer class registered under ``name`` (a :data:`REGISTRY` name)."""
    module, cls = REGISTRY[name]
    if module.endswith(":"):  # registered from elsewhere (register_optimizer): a full name
        return getattr(import_module(module[:-1]), cls)
    return getattr(import_module(f".{module}", __package__), cls)


def optimizer_section(value: Any, key: str = "calibrate.optimizer") -> dict[str, Any]:
    """The optimizer section as a mapping: None -> ``{name: auto}``, a bare name -> ``{name:
    NAME}``, a mapping copied; anything else is a ConfigError naming the key. The names and
    keys are checked when the optimizer is built (:func:`get_optimizer`)."""
    if value is None:
        return {"name": "auto"}
    if isinstance(value, str):
        return {"name": value}
    if not isinstance(value, Mapping):
        raise ConfigError(f"expected an optimizer name or a mapping {{name: ..., ...}}, found "
                          f"{value!r}", key=key)  # fmt: skip
    return dict(value)


def _option_keys(cls: type[Optimizer]) -> Mapping[str, Any]:
    """The config keys of an optimizer's options (``keys_of``)."""
    options: type = cls.Options  # (mypy reads a dataclass's __hash__ as the class's own)
    return keys_of(options)


def get_optimizer(spec: Mapping[str, Any] | str, key: str = "calibrate.optimizer") -> Optimizer:
    """Build an optimizer from the config's ``optimizer:`` section (or just a name): its
    options class reads the keys other than ``name``.

    Unknown names and keys, and bad values, raise ConfigError naming the key path and the
    nearest valid name.
    """
    section = optimizer_section(spec, key)
    classes = {name: optimizer_class(name) for name in REGISTRY}
    every = {k for cls in classes.values() for k in _option_keys(cls)}
    check_keys(section, key, {"name", *every}, ["name"])  # a key no optimizer has
    name = as_str(section["name"], f"{key}.name")
    if name not in classes:
        raise ConfigError(
            f"unknown optimizer '{name}'; {suggestion(name, classes)}", key=f"{key}.name"
        )
    cls = classes[name]
    own = set(_option_keys(cls))
    for k in section:
        if k != "name" and k not in own:  # another optimizer's setting (check_keys passed)
            owners = sorted(n for n, c in classes.items() if k in _option_keys(c))
            raise ConfigError(
                f"unknown key '{k}' for {name}: it is a setting of {' and '.join(owners)}; "
                f"{name} takes {', '.join(sorted(own))}",
                key=f"{key}.{k}",
            )
    options = from_mapping(cls.Options, {k: v for k, v in section.items() if k != "name"}, key)
    return cls.from_options(options)
