"""Config sections as typed, frozen specs, each read once from its mapping.

A section is a frozen dataclass whose fields are declared with :func:`option`; the allowed
keys are its fields (a key that is accepted but never read cannot exist), the kind of each
value is in its declaration, and :func:`from_mapping` builds it, raising ConfigError that
names the key path, what was expected and what was found::

    @dataclass(frozen=True)
    class Output:
        dir: str | None = option(None, Kind.STR)
        plots: bool = option(True, Kind.BOOL)

    out = from_mapping(Output, data.get("output"), "output")

Kinds (:data:`OptionKind`): a number's :class:`~tbmcal.value_rules.Rule` (``Rule.POSITIVE``:
> 0, ``Rule.FRACTION``: 0 <= x < 1, ``Rule.COUNT``: an integer >= 1, ...), a :class:`Kind`
(``STR`` non-empty, ``BOOL``, ``MAP`` any mapping, copied, ``FLOATS`` a list of numbers,
``SEED`` 0 .. 2**32 - 1), a tuple of allowed strings, another spec class (a nested section), or
a callable ``parse(value, key) -> value`` for anything else. Strings are
not kinds (``Rule.OPEN_FRACTION``, 0 < x < 1, is not a fraction: one word, one rule).
A YAML ``null`` means the default.
A spec may define ``validate(self, key)`` for rules between fields; it runs after the fields
are read.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any, TypeVar

from ._validate import as_float, as_str, check_keys, suggestion
from .exceptions import ConfigError
from .value_rules import Rule

T = TypeVar("T")

SEED_MAX = 2**32 - 1  # numpy's SeedSequence/RandomState take 0 .. 2**32 - 1


class Kind(Enum):
    """The kinds of a config value that are not numbers (those are a :class:`Rule`)."""

    STR = "str"
    BOOL = "bool"
    MAP = "map"
    FLOATS = "floats"
    SEED = "seed"


#: what ``option(kind=...)`` takes
OptionKind = Rule | Kind | tuple[str, ...] | type | Callable[[Any, str], Any]


def option(default: Any = dataclasses.MISSING, kind: OptionKind = Kind.STR, *,
           key: str | None = None, factory: Callable[[], Any] | None = None) -> Any:  # fmt: skip
    """A config key of a spec: its default (absent: required), its kind, and its name in the
    file when that is not the field's name."""
    meta = {"kind": kind, "key": key}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@functools.cache
def keys_of(cls: type) -> dict[str, dataclasses.Field]:
    """The config keys of a spec class -> their fields."""
    return {f.metadata.get("key") or f.name: f for f in dataclasses.fields(cls)}


def _required(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


@functools.cache
def _required_keys(cls: type) -> tuple[str, ...]:
    return tuple(k for k, f in keys_of(cls).items() if _required(f))


def from_mapping(cls: type[T], data: Any, key: str) -> T:
    """Build spec ``cls`` from ``data`` (a mapping, or None for all defaults) at ``key``."""
    data = {} if data is None else data
    fields = keys_of(cls)
    check_keys(data, key, fields, required=_required_keys(cls))
    kw = {}
    for k, f in fields.items():
        path = f"{key}.{k}" if key else k
        if data.get(k) is None:
            if _required(f):
                raise ConfigError(f"missing required key '{k}'", key=path)
            continue
        kw[f.name] = parse(data[k], f.metadata.get("kind", Kind.STR), path)
    obj = cls(**kw)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(key)
    return obj


@dataclass(frozen=True, kw_only=True)
class Segment:
    """A compared window: from ``start_s`` (s) for ``duration_s`` (s; None: to the end) —
    ``measurement.segment`` counts from the log's first sample, ``targets.segment`` (no log)
    from the simulation's start."""

    start_s: float = option(0.0, Rule.NONNEGATIVE)
    duration_s: float | None = option(None, Rule.POSITIVE)


def parse(value: Any, kind: OptionKind, key: str) -> Any:
    """One value of the given kind (see the module docstring)."""
    if isinstance(kind, Rule):
        return kind.check(value, key)
    if isinstance(kind, Kind):
        return _parse_kind(value, kind, key)
    if isinstance(kind, tuple):
        if value not in kind:
            raise ConfigError(
                f"expected one of {', '.join(map(str, kind))}, found {value!r}; "
                f"{suggestion(str(value), kind)}",
                key=key,
            )
        return value
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        return from_mapping(kind, value, key)
    if callable(kind):
        return kind(value, key)
    raise TypeError(f"unknown option kind {kind!r}")  # a programming error, not a config one


def _parse_kind(value: Any, kind: Kind, key: str) -> Any:
    if kind is Kind.STR:
        return as_str(value, key)
    if kind is Kind.BOOL:
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, found {value!r}", key=key)
        return value
    if kind is Kind.MAP:
        if not isinstance(value, Mapping):
            raise ConfigError(f"expected a mapping, found {value!r}", key=key)
        return dict(value)
    if kind is Kind.FLOATS:
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
            raise ConfigError(f"expected a list of numbers, found {value!r}", key=key)
        return tuple(as_float(v, f"{key}[{i}]") for i, v in enumerate(value))
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= SEED_MAX:
        raise ConfigError(f"expected a whole number 0 .. {SEED_MAX}, found {value!r}", key=key)
    return int(value)
