"""Small helpers for validating plain-dict input (config sections) with located messages."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from typing import Any

from .exceptions import ConfigError


def nearest(name: str, valid: Iterable[str]) -> str | None:
    """The valid name closest to ``name`` (or None when nothing is close)."""
    match = difflib.get_close_matches(str(name), list(valid), n=1, cutoff=0.5)
    return match[0] if match else None


def suggestion(name: str, valid: Iterable[str]) -> str:
    valid = sorted(valid)
    near = nearest(name, valid)
    if near:
        return f"did you mean '{near}'?"
    return "valid: " + ", ".join(valid)


def check_keys(
    d: Mapping[str, Any],
    key: str,
    allowed: Iterable[str],
    required: Iterable[str] = (),
) -> None:
    """Raise ConfigError for an unknown key (naming the nearest valid one) or a missing one."""
    if not isinstance(d, Mapping):
        raise ConfigError(f"expected a mapping, found {type(d).__name__} {d!r}", key=key or None)
    allowed = set(allowed)
    for k in d:
        if k not in allowed:
            path = f"{key}.{k}" if key else str(k)
            raise ConfigError(f"unknown key '{k}'; {suggestion(str(k), allowed)}", key=path)
    for k in required:
        if k not in d:
            raise ConfigError(f"missing required key '{k}'", key=key or None)


def as_float(
    value: Any,
    key: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
) -> float:
    """A finite float, optionally > 0 or >= 0; ConfigError naming ``key`` otherwise."""
    if isinstance(value, bool):  # YAML true/false: not 1.0/0.0
        raise ConfigError(f"expected a number, found {value!r}", key=key)
    if not isinstance(value, (int, float)):
        try:
            value = float(value)  # YAML 1.1 reads "1e9" as a string
        except (TypeError, ValueError):
            raise ConfigError(f"expected a number, found {value!r}", key=key) from None
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"expected a finite number, found {value!r}", key=key)
    if positive and x <= 0:
        raise ConfigError(f"must be > 0, found {value!r}", key=key)
    if nonnegative and x < 0:
        raise ConfigError(f"must be >= 0, found {value!r}", key=key)
    return x


def as_int(value: Any, key: str, *, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"expected an integer, found {value!r}", key=key)
    if minimum is not None and value < minimum:
        raise ConfigError(f"must be >= {minimum}, found {value}", key=key)
    return int(value)


def as_str(value: Any, key: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"expected a non-empty string, found {value!r}", key=key)
    return value
