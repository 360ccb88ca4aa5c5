"""The rules a number obeys (sign, range, whole or not): one vocabulary for every checker.

The config specs (:func:`tbmcal._spec.option`), the template parameters
(:class:`tbmcal.model.templates.Param`), the calibrated names
(:class:`tbmcal.model.values.ValueName`), the parameter space's bound checks and the write-back
of calibrated values all name their rule from :class:`Rule`. A rule has no unit: the value that
obeys it declares its own (a mass in kg and a stiffness in N/m are both :attr:`Rule.POSITIVE`).

A *fraction* is 0 <= v < 1 (:attr:`Rule.FRACTION`): a damping ratio or a mesh stiffness
variation may be 0 (none) and must stay below 1 (critical damping; a stiffness that reaches
zero). A factor that must also stay above 0 (a step shrink factor) is :attr:`Rule.OPEN_FRACTION`.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Any

from ._validate import as_float, as_int
from .exceptions import ConfigError

__all__ = ["Rule"]


class Rule(Enum):
    """A number's rule: ``text`` (how messages say it), the range lo .. hi (``lo_closed`` /
    ``hi_closed``: that end allowed), ``integer`` (whole numbers only). Always finite."""

    FINITE = ("finite", -math.inf, math.inf, False, False, False)
    POSITIVE = ("> 0", 0.0, math.inf, False, False, False)
    NONNEGATIVE = (">= 0", 0.0, math.inf, True, False, False)
    FRACTION = ("in [0, 1)", 0.0, 1.0, True, False, False)
    OPEN_FRACTION = ("in (0, 1)", 0.0, 1.0, False, False, False)
    UNIT = ("in (0, 1]", 0.0, 1.0, False, True, False)
    COUNT = (">= 1", 1.0, math.inf, True, False, True)
    WHOLE = (">= 0", 0.0, math.inf, True, False, True)

    def __init__(self, text: str, lo: float, hi: float, lo_closed: bool, hi_closed: bool,
                 integer: bool) -> None:  # fmt: skip
        self.text = text
        self.lo = lo
        self.hi = hi
        self.lo_closed = lo_closed
        self.hi_closed = hi_closed
        self.integer = integer

    def __str__(self) -> str:
        return self.text

    @property
    def signed(self) -> bool:
        """True when the rule says nothing about the sign (:attr:`FINITE`)."""
        return self.lo == -math.inf

    def admits(self, x: float) -> bool:
        """Whether the number ``x`` obeys the rule (integers: any whole float counts)."""
        if not math.isfinite(x) or (self.integer and x != int(x)):
            return False
        above = x > self.lo or (self.lo_closed and x == self.lo)
        return above and (x < self.hi or (self.hi_closed and x == self.hi))

    def check(self, value: Any, key: str) -> Any:
        """``value`` read as a number obeying the rule (an int for :attr:`integer` rules);
        ConfigError naming ``key``: "expected a number", "must be > 0, found ...", "must be in
        [0, 1), found ..."."""
        if self.integer:
            return as_int(value, key, minimum=int(self.lo))
        at_zero = self.lo == 0.0
        x = as_float(value, key, positive=at_zero and not self.lo_closed,
                     nonnegative=at_zero and self.lo_closed)  # fmt: skip
        if not self.admits(x):
            raise ConfigError(f"must be {self.text}, found {value!r}", key=key)
        return x
