"""The optimizer interface: problems, budget/cache tracking, the Optimizer base class.

A *problem* works in the unit cube ``[0, 1]^n`` and evaluates whole batches (the core runs a
batch of parameter sets in one parallel call)::

    problem.dim                       # n
    problem.evaluate_batch(X)         # X (k, n) -> objective values (k,)
    problem.residuals_batch(X)        # optional: X (k, n) -> residual vectors (k, m)

A failed evaluation (diverged simulation) returns inf, NaN or a large finite penalty; every
optimizer treats NaN as inf, never crashes on either, and prefers any finite value. A problem
with ``residuals_batch`` must make ``evaluate_batch`` at a point whose residuals it has just
computed free (the evaluation log caches both), because optimizers ask for the objective too.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ..._spec import Kind, option, parse
from ...value_rules import Rule
from ..evaluations import point_key
from ..result import STATUS_ALL_FAILED, STATUS_CALLBACK, STATUS_MAX_EVALS, OptimizeResult

__all__ = [
    "BudgetExhausted",
    "FunctionProblem",
    "IterationState",
    "Optimizer",
    "OptimizerOptions",
    "Problem",
    "Start",
    "Tracker",
    "guarded",
    "point_key",
]


@runtime_checkable
class Problem(Protocol):
    """What optimizers minimise (see the module docstring)."""

    dim: int

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray: ...


def has_residuals(problem: Any) -> bool:
    """True when the problem provides ``residuals_batch``."""
    return callable(getattr(problem, "residuals_batch", None))


class FunctionProblem:
    """A problem from plain callables on unit-cube points (tests, scripts, small models).

    fun: ``f(x) -> float`` (or ``f(X) -> (k,)`` with ``vectorized=True``); residuals: optional
    ``r(x) -> (m,)`` (``r(X) -> (k, m)`` when vectorized). With only residuals the objective is
    ``sum(r**2)``. ``calls`` counts points passed to the callables.
    """

    def __init__(
        self,
        fun: Callable[[np.ndarray], Any] | None,
        dim: int,
        *,
        residuals: Callable[[np.ndarray], Any] | None = None,
        vectorized: bool = False,
    ):
        if fun is None and residuals is None:
            raise ValueError("give fun, residuals or both")
        self.dim = int(dim)
        self._fun = fun
        self._res = residuals
        self._vec = vectorized
        self.calls = 0
        if residuals is not None:
            self.residuals_batch = self._residuals_batch

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        self.calls += len(X)
        if self._fun is None:
            assert self._res is not None  # (__init__ asks for one of them)
            R = self._eval(self._res, X)
            return np.sum(R**2, axis=1)
        return np.asarray(self._eval(self._fun, X), dtype=float).reshape(len(X))

    def _residuals_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        assert self._res is not None  # (set only with residuals)
        return np.atleast_2d(np.asarray(self._eval(self._res, X), dtype=np.float64))

    def _eval(self, f: Callable, X: np.ndarray) -> np.ndarray:
        if self._vec:
            return np.asarray(f(X), dtype=float)
        return np.array([np.asarray(f(x), dtype=float) for x in X])


class BudgetExhausted(Exception):
    """Raised inside an optimizer when ``max_evals`` is spent (caught by the optimizer)."""


class StopRequested(Exception):
    """The callback returned True."""


@dataclass(frozen=True)
class IterationState:
    """Passed to ``callback`` after each iteration: nit, nfev, best fun, best x (unit cube)."""

    nit: int
    nfev: int
    fun: float
    x: np.ndarray
    phase: str = ""


class Tracker:
    """Wraps a problem for one optimizer run: projection, cache, budget, best point, history.

    Points are clipped into the unit cube; a point seen before (rounded to 12 decimals) is never
    evaluated again; ``nfev`` counts distinct points (starting at ``nfev0`` for a resumed run);
    when a batch needs more new points than the budget has left, the ones that fit are
    evaluated and BudgetExhausted is raised.
    """

    def __init__(
        self,
        problem: Any,
        max_evals: int,
        *,
        callback: Callable[[IterationState], Any] | None = None,
        nfev0: int = 0,
        phase: str = "",
    ):
        self.problem = problem
        self.dim = int(problem.dim)
        self.max_evals = int(max_evals)
        self.callback = callback
        self.nfev = int(nfev0)
        self.nit = 0
        self._phase = ""
        self.phase = phase
        self.cache: dict[bytes, float] = {}
        self.rcache: dict[bytes, np.ndarray] = {}
        self.best_x: np.ndarray | None = None
        self.best_f = np.inf
        self.history: list[tuple[int, float]] = []
        # the best point of the current run (begin_run): a local search's own end point, which
        # on a tracker shared by several runs is not the best of all
        self.run_x: np.ndarray | None = None
        self.run_f = np.inf

    @property
    def phase(self) -> str:
        """The search's current phase; also the problem's ``stage`` (history.csv) if it has one."""
        return self._phase

    @phase.setter
    def phase(self, value: str) -> None:
        self._phase = value
        if value and hasattr(self.problem, "stage"):
            self.problem.stage = value

    @property
    def remaining(self) -> int:
        return max(self.max_evals - self.nfev, 0)

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values (k,) of the points X (k, n); NaN comes back as inf."""
        X = self._prepare(X)
        keys = [point_key(x) for x in X]
        new = self._new_indices(keys, self.cache)
        take, short = self._take(new)
        if take:
            F = _clean(self.problem.evaluate_batch(X[take]), len(take))
            self._record(X[take], F, [keys[i] for i in take])
        self._note_run(X, keys)
        if short:
            raise BudgetExhausted
        return np.array([self.cache[k] for k in keys])

    def begin_run(self) -> None:
        """Start a run: run_result reports the best point evaluated from now on."""
        self.run_x, self.run_f = None, np.inf

    def _note_run(self, X: np.ndarray, keys: list[bytes]) -> None:
        for x, k in zip(X, keys, strict=True):
            f = self.cache.get(k)
            if f is not None and f < self.run_f:
                self.run_x, self.run_f = x.copy(), float(f)

    def residuals(self, X: np.ndarray) -> np.ndarray:
        """Residual vectors (k, m) of the points X (k, n); the objective is recorded too."""
        X = self._prepare(X)
        keys = [point_key(x) for x in X]
        new = self._new_indices(keys, self.rcache)
        fresh = [i for i in new if keys[i] not in self.cache]
        budget_ok = len(fresh) <= self.remaining
        if not budget_ok:
            allowed = set(fresh[: self.remaining])
            new = [i for i in new if keys[i] in self.cache or i in allowed]
        if new:
            R = np.atleast_2d(np.asarray(self.problem.residuals_batch(X[new]), dtype=float))
            if R.shape[0] != len(new):
                raise ValueError(f"residuals_batch returned shape {R.shape} for {len(new)} points")
            for i, r in zip(new, R, strict=True):
                self.rcache[keys[i]] = r
            need_f = [i for i in new if keys[i] not in self.cache]
            if need_f:
                F = _clean(self.problem.evaluate_batch(X[need_f]), len(need_f))
                self._record(X[need_f], F, [keys[i] for i in need_f])
        self._note_run(X, keys)
        if not budget_ok:
            raise BudgetExhausted
        return np.array([self.rcache[k] for k in keys])

    def iteration(self) -> None:
        """Mark the end of an iteration: history entry and callback (may raise StopRequested)."""
        self.nit += 1
        self.history.append((self.nfev, float(self.best_f)))
        if self.callback is not None and self.best_x is not None:
            state = IterationState(
                self.nit, self.nfev, float(self.best_f), self.best_x.copy(), self.phase
            )
            if self.callback(state) is True:
                raise StopRequested

    def run_result(self, status: int, message: str, name: str, **info: Any) -> OptimizeResult:
        """An OptimizeResult of the best point of the current run (see begin_run)."""
        r = self.result(status, message, name, **info)
        if self.run_x is None:
            return r
        return r.replace(x=self.run_x.copy(), fun=self.run_f)

    def result(
        self, status: int, message: str, name: str, *, success: bool | None = None, **info: Any
    ) -> OptimizeResult:
        """An OptimizeResult of the best point seen."""
        x = self.best_x if self.best_x is not None else np.full(self.dim, np.nan)
        if not np.isfinite(self.best_f):
            status, message, success = (
                STATUS_ALL_FAILED,
                "no evaluation gave a finite objective",
                False,
            )
        if success is None:
            success = status not in (STATUS_MAX_EVALS, STATUS_ALL_FAILED, STATUS_CALLBACK)
        return OptimizeResult(
            x=x,
            fun=self.best_f,
            nfev=self.nfev,
            nit=self.nit,
            success=success,
            status=status,
            message=message,
            optimizer=name,
            history=tuple(self.history),
            info=info,
        )

    # -- internals --------------------------------------------------------------------------
    def _prepare(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.dim:
            raise ValueError(f"expected points of dimension {self.dim}, found {X.shape}")
        if np.isnan(X).any():
            raise ValueError("optimizer produced a NaN point")
        return np.clip(X, 0.0, 1.0)

    @staticmethod
    def _new_indices(keys: list[bytes], cache: Mapping) -> list[int]:
        seen: set[bytes] = set()
        new = []
        for i, k in enumerate(keys):
            if k not in cache and k not in seen:
                seen.add(k)
                new.append(i)
        return new

    def _take(self, new: list[int]) -> tuple[list[int], bool]:
        if len(new) <= self.remaining:
            return new, False
        return new[: self.remaining], True

    def _record(self, X: np.ndarray, F: np.ndarray, keys: list[bytes]) -> None:
        for x, f, k in zip(X, F, keys, strict=True):
            self.cache[k] = float(f)
            self.nfev += 1
            if f < self.best_f or self.best_x is None:
                if f < self.best_f:
                    self.best_f = float(f)
                self.best_x = x.copy()


def _clean(F: Any, k: int) -> np.ndarray:
    F = np.asarray(F, dtype=float).reshape(-1)
    if F.shape[0] != k:
        raise ValueError(f"evaluate_batch returned {F.shape[0]} values for {k} points")
    return np.where(np.isnan(F), np.inf, F)


@dataclass(frozen=True, kw_only=True)
class OptimizerOptions:
    """The keys every optimizer takes; each optimizer's options class adds its own.

    max_evals: the evaluation budget (distinct points); seed: the random seed (``minimize``'s
    seed argument overrides it; None: unseeded). Values are checked by their kinds
    (``tbmcal._spec``) when the options are made, in Python as from a config; ``validate``
    holds the rules between keys.
    """

    max_evals: int = option(1000, Rule.COUNT)
    seed: int | None = option(None, Kind.SEED)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.default is None:  # an optional key left out
                continue
            object.__setattr__(self, f.name, parse(value, f.metadata["kind"], f.name))

    def validate(self, key: str) -> None:
        """ConfigError naming ``key.<option>`` for a rule between values (none here)."""

    def settings(self) -> dict[str, Any]:
        """The options as config keys (seed only when set)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if d["seed"] is None:
            del d["seed"]
        return d


def at(key: str, name: str) -> str:
    """The key path of option ``name`` under ``key`` (just ``name`` at the top)."""
    return f"{key}.{name}" if key else name


@dataclass(frozen=True)
class Start:
    """One run's checked inputs: the problem, the start point x0 (unit cube, clipped), the
    evaluation budget, the seed and what ``minimize`` was given for callback and checkpoint."""

    problem: Any
    x0: np.ndarray
    budget: int
    seed: int | None
    callback: Callable[[IterationState], Any] | None = None
    checkpoint: str | Path | None = None

    def tracker(self, phase: str, *, nfev0: int = 0) -> Tracker:
        """A Tracker of this run's problem, budget and callback, in ``phase``."""
        return Tracker(self.problem, self.budget, callback=self.callback, nfev0=nfev0,
                       phase=phase)  # fmt: skip


def guarded(tr: Tracker, body: Callable[[], tuple[int, str]]) -> tuple[int, str]:
    """``body()``'s (status, message), or the budget's or the callback's when one of them
    stops the search (BudgetExhausted, StopRequested)."""
    try:
        return body()
    except BudgetExhausted:
        return STATUS_MAX_EVALS, f"max_evals={tr.max_evals} reached"
    except StopRequested:
        return STATUS_CALLBACK, "stopped by the callback"


class Optimizer(abc.ABC):
    """One small interface for every optimizer (see ``get_optimizer`` for the config).

    Built from its options (``HookeJeeves(opts)``, ``HookeJeeves.from_options(opts)``) or from
    keywords (``HookeJeeves(max_evals=30)``); the options read as attributes (``hj.step``).

    A new optimizer implements :meth:`search` (``minimize`` is the template that checks the
    start point, budget and seed first) and declares what a fit must know of it in the class
    attributes and capability methods below, whose defaults suit a plain in-memory search.
    """

    name: ClassVar[str] = ""
    Options: ClassVar[type[OptimizerOptions]] = OptimizerOptions
    #: asks for the residual vectors of points evaluated before (a resumed fit must read them
    #: from its log, not simulate them again: the log stores every one)
    stores_residuals: ClassVar[bool] = False
    #: the options key of its persistent storage (a fit that writes defaults it to the run
    #: directory's own file); None: it has none
    storage_option: ClassVar[str | None] = None
    #: the options keys that hold its budget, the one a max_evals override sets first
    budget_options: ClassVar[tuple[str, ...]] = ("max_evals",)

    def __init__(self, options: OptimizerOptions | None = None, /, **kw: Any):
        if options is None:
            options = self.Options(**kw)
        elif not isinstance(options, self.Options):
            raise TypeError(f"{type(self).__name__} takes {self.Options.__name__}, found "
                            f"{type(options).__name__}")  # fmt: skip
        elif kw:
            options = dataclasses.replace(options, **kw)
        options.validate("")
        self.options = options

    @classmethod
    def from_options(cls, options: OptimizerOptions) -> Optimizer:
        """The optimizer of these options."""
        return cls(options)

    def __getattr__(self, attr: str) -> Any:
        options = self.__dict__.get("options")
        if options is not None and attr in {f.name for f in dataclasses.fields(options)}:
            return getattr(options, attr)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {attr!r}")

    def minimize(
        self,
        problem: Any,
        *,
        x0: np.ndarray | None = None,
        max_evals: int | None = None,
        seed: int | None = None,
        callback: Callable[[IterationState], Any] | None = None,
        checkpoint: str | Path | None = None,
    ) -> OptimizeResult:
        """Minimise ``problem`` over the unit cube (the template: checks, then :meth:`search`).

        x0: start point (default: the centre); max_evals/seed: override the configured ones;
        callback: called with an IterationState after each iteration, True stops the run;
        checkpoint: a file where the optimizer may keep its own state (Hooke-Jeeves: JSON).
        """
        return self.search(self._start(problem, x0, max_evals, seed, callback, checkpoint))

    @abc.abstractmethod
    def search(self, start: Start) -> OptimizeResult:
        """The optimizer's own search from a checked :class:`Start` (``minimize``'s step)."""

    # -- capabilities: what a fit asks the optimizer instead of testing its class -----------
    def stages_on_stand_ins(self) -> bool:
        """Searches smooth stand-ins of the target first when the fit offers them
        (``staged.Staged`` then wraps it, or a dense screen replaces it); False here."""
        return False

    def stand_ins(self) -> Mapping[str, Any]:
        """The stand-in problems it searches before the target, by name (none here)."""
        return {}

    def stand_in_evals(self) -> int:
        """The evaluations each stand-in may spend (0: it has none)."""
        return 0

    def storage_url(self) -> str | None:
        """The persistent storage it keeps its own state in (None: none, or in memory)."""
        return None

    def drop_stored(self) -> str:
        """Empty the storage of a fresh run: what was replaced, in words ("": nothing)."""
        return ""

    def settings(self) -> dict[str, Any]:
        """The config section that rebuilds this optimizer (``get_optimizer(o.settings())``)."""
        return {"name": self.name, **self.options.settings()}

    def _start(
        self,
        problem: Any,
        x0: Any,
        max_evals: int | None,
        seed: int | None,
        callback: Callable[[IterationState], Any] | None = None,
        checkpoint: str | Path | None = None,
    ) -> Start:
        n = int(problem.dim)
        x = np.full(n, 0.5) if x0 is None else np.clip(np.asarray(x0, dtype=float).reshape(n), 0, 1)
        budget = self.max_evals if max_evals is None else int(max_evals)
        if budget < 1:
            raise ValueError(f"max_evals must be >= 1, found {budget}")
        seed = self.seed if seed is None else seed
        return Start(problem, x, budget, seed, callback, checkpoint)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.settings().items() if k != "name")
        return f"{type(self).__name__}({args})"
