"""optuna search over the unit cube: samplers by name, persistent studies, batched ask/tell.

Storage: None keeps the study in memory; ``sqlite:///path/study.db`` (or any optuna/SQLAlchemy
URL) and ``journal:PATH`` (optuna's JournalStorage on a file, safe for several local processes)
persist it. A study is created with ``load_if_exists``: resuming counts the finished trials
(complete or failed) toward ``max_evals`` and continues.

Resume replays: a sampler's random state is not in the storage, so continuing the stored study
with a fresh sampler would draw other trials than the uninterrupted run. With a seed, a study
that already has trials is therefore rebuilt: its finished trials are read into the cache, the
study is emptied and the seeded search runs again from its first trial. Every trial the earlier
run finished comes out of the cache (nothing is evaluated twice; in a fit the evaluation log
also holds the trials a killed process had evaluated but not told), so the resumed study, its
trials and the result are those of an uninterrupted run. Without a seed the stored study is
continued as it is. Each round asks ``batch_size`` trials,
evaluates them in one ``evaluate_batch`` call and tells the results; a non-finite objective is
told as a FAIL trial (samplers skip it), a finite penalty is told as its value. The start point
is enqueued as the first trial of a new study.
"""

from __future__ import annotations

import importlib.util
import signal
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tbmcal.exceptions import ConfigError

from ..._spec import Kind, option
from ...value_rules import Rule
from ..result import STATUS_CALLBACK, STATUS_MAX_EVALS, OptimizeResult
from .base import Optimizer, OptimizerOptions, Start, StopRequested, Tracker, at

__all__ = ["SAMPLERS", "OptunaSearch", "OptunaSearchOptions", "drop_study", "make_storage"]

DEFAULT_TRIALS = 500

#: sampler name -> (optuna class name, package it needs beyond optuna or None)
SAMPLERS: dict[str, tuple[str, str | None]] = {
    "tpe": ("TPESampler", None),
    "cmaes": ("CmaEsSampler", "cmaes"),
    "random": ("RandomSampler", None),
    "qmc": ("QMCSampler", None),
    "gp": ("GPSampler", "torch"),
    "nsgaii": ("NSGAIISampler", None),
    "nsgaiii": ("NSGAIIISampler", None),
}


def check_sampler(name: str, key: str = "calibrate.optimizer.sampler") -> None:
    """ConfigError for an unknown sampler or one whose extra package is missing."""
    from tbmcal._validate import suggestion

    if name not in SAMPLERS:
        raise ConfigError(f"unknown sampler '{name}'; {suggestion(name, SAMPLERS)}", key=key)
    need = SAMPLERS[name][1]
    if need and importlib.util.find_spec(need) is None:
        raise ConfigError(
            f"sampler '{name}' needs the '{need}' package: pip install {need}", key=key
        )


def make_storage(url: str | None):
    """An optuna storage from a URL: None (in memory), ``journal:PATH``, or an RDB URL."""
    import optuna

    if url is None:
        return None
    if url.startswith("journal:"):
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        path = Path(url[len("journal:") :])
        path.parent.mkdir(parents=True, exist_ok=True)
        return JournalStorage(JournalFileBackend(str(path)))
    if url.startswith("sqlite:///"):
        Path(url[len("sqlite:///") :]).parent.mkdir(parents=True, exist_ok=True)
    return optuna.storages.RDBStorage(url)


def drop_study(url: str | None, study_name: str) -> int:
    """Delete ``study_name`` from the storage at url (a fresh fit must not continue an old
    study); returns how many trials it had (0: there was none)."""
    import optuna

    if url is None:
        return 0
    storage = make_storage(url)
    try:
        study = optuna.load_study(study_name=study_name, storage=storage)
    except KeyError:
        return 0
    n = len(study.get_trials(deepcopy=False))
    optuna.delete_study(study_name=study_name, storage=storage)
    return n


@dataclass(frozen=True, kw_only=True)
class OptunaSearchOptions(OptimizerOptions):
    """The keys of optuna: max_evals or n_trials (the same budget, trials; default 500);
    sampler (a SAMPLERS name); storage (see the module docstring); study_name (the study in the
    storage); batch_size (trials asked and evaluated together); sampler_options (extra keyword
    arguments of the sampler class)."""

    # None here, so that a max_evals and an n_trials that disagree are seen: ``budget`` is it
    max_evals: int | None = option(None, Rule.COUNT)  # type: ignore[assignment]
    n_trials: int | None = option(None, Rule.COUNT)
    sampler: str = option("tpe", tuple(SAMPLERS))
    storage: str | None = option(None, Kind.STR)
    study_name: str = option("tbmcal", Kind.STR)
    batch_size: int = option(8, Rule.COUNT)
    sampler_options: dict[str, Any] = option(kind=Kind.MAP, factory=dict)

    @property
    def budget(self) -> int:
        """The number of trials: n_trials, else max_evals, else 500."""
        return self.n_trials or self.max_evals or DEFAULT_TRIALS

    def validate(self, key: str) -> None:
        n, m = self.n_trials, self.max_evals
        if n is not None and m is not None and n != m:
            raise ConfigError(f"n_trials {n} and max_evals {m} disagree (they are the same "
                              "budget; give one)", key=at(key, "n_trials"))  # fmt: skip
        check_sampler(self.sampler, at(key, "sampler"))

    def settings(self) -> dict[str, Any]:
        d = super().settings()
        d["max_evals"] = self.budget
        del d["n_trials"]
        if not d["sampler_options"]:
            del d["sampler_options"]
        return d


class OptunaSearch(Optimizer):
    """optuna study minimising over [0, 1]^n (options: :class:`OptunaSearchOptions`)."""

    name = "optuna"
    Options = OptunaSearchOptions
    options: OptunaSearchOptions
    storage_option = "storage"  # its study persists there (a fit's own: the run's study.db)
    budget_options = ("n_trials", "max_evals")

    @property
    def max_evals(self) -> int:
        """The number of trials."""
        return self.options.budget

    def make_sampler(self, seed: int | None):
        """The optuna sampler, seeded."""
        import optuna

        cls = getattr(optuna.samplers, SAMPLERS[self.options.sampler][0])
        opts = dict(self.options.sampler_options)
        if self.options.sampler == "tpe":
            opts.setdefault("multivariate", True)
            if self.options.batch_size > 1:
                opts.setdefault("constant_liar", True)
        if self.options.sampler == "qmc":
            opts.setdefault("scramble", True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return cls(seed=seed, **opts)

    def storage_url(self) -> str | None:
        return self.options.storage

    def drop_stored(self) -> str:
        n = drop_study(self.options.storage, self.options.study_name)
        return f"study '{self.options.study_name}' ({n} trials)" if n else ""

    def search(self, start: Start) -> OptimizeResult:
        import optuna
        import optuna.logging
        from optuna.trial import TrialState

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        finished = (TrialState.COMPLETE, TrialState.FAIL)
        names = _param_names(start.problem, int(start.problem.dim))
        dist = {nm: optuna.distributions.FloatDistribution(0.0, 1.0) for nm in names}
        tr, study, done = self._study(start, names, finished)
        budget = start.budget
        status, message = STATUS_MAX_EVALS, f"max_evals={budget} trials finished"
        try:
            while tr.nfev < budget:
                k = min(self.options.batch_size, budget - tr.nfev)
                _round(tr, study, dist, names, finished, k)
        except StopRequested:
            status, message = STATUS_CALLBACK, "stopped by the callback"
        tr.nfev = _count(study, finished)
        return tr.result(
            status,
            message,
            self.name,
            success=status != STATUS_CALLBACK,
            sampler=self.options.sampler,
            study_name=self.options.study_name,
            resumed_trials=done,
        )

    def _study(self, start: Start, names: list[str], finished: tuple) -> tuple[Tracker, Any, int]:
        """The study to run (a seeded resume's rebuilt, see the module doc), a Tracker holding
        its finished trials, and how many there were."""
        import optuna

        storage = make_storage(self.options.storage)

        def create():
            return optuna.create_study(
                study_name=self.options.study_name,
                storage=storage,
                sampler=self.make_sampler(start.seed),
                direction="minimize",
                load_if_exists=True,
            )

        study = create()
        trials = study.get_trials(deepcopy=False)
        done = sum(t.state in finished for t in trials)
        replay = bool(trials) and start.seed is not None
        tr = start.tracker(self.name, nfev0=0 if replay else done)
        _seed_tracker(tr, study, names, finished)
        if replay:  # the seeded search again from its first trial, through the cache
            with _storage_section():
                optuna.delete_study(study_name=self.options.study_name, storage=storage)
                study, trials = create(), []
        if not trials:
            study.enqueue_trial(dict(zip(names, (float(v) for v in start.x0), strict=True)))
        return tr, study, done


@contextmanager
def _storage_section() -> Iterator[None]:
    """Ctrl-C or SIGTERM during a storage call (ask, tell) waits until it is done: the signal
    is raised again right after, so the interrupt lands between trials, never inside a
    database transaction (SQLAlchemy would print a traceback, the study could be left
    half-written). Only in the main thread (where signal handlers run)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    signals = (signal.SIGINT, signal.SIGTERM)
    saved = {s: signal.getsignal(s) for s in signals}
    for s in signals:
        if saved[s] not in (signal.SIG_IGN, None):
            signal.signal(s, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for s in signals:
            if saved[s] is not None:
                signal.signal(s, saved[s])
        if caught:
            signal.raise_signal(caught[0])


def _key(x):
    from ..evaluations import point_key

    return point_key(x)


def _count(study, finished) -> int:
    return sum(t.state in finished for t in study.get_trials(deepcopy=False))


def _param_names(problem: Any, n: int) -> list[str]:
    names = getattr(problem, "names", None)
    if names is not None and len(names) == n and len(set(names)) == n:
        return [str(v) for v in names]
    return [f"x{i}" for i in range(n)]


def _seed_tracker(tr: Tracker, study, names: list[str], finished) -> None:
    """The finished trials of a resumed study into the tracker's cache (a replay takes them
    from there), and its best point, so the result covers the earlier trials too."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False):
        if t.state not in finished or not all(nm in t.params for nm in names):
            continue
        x = np.array([t.params[nm] for nm in names])
        f = float(t.value) if t.state == TrialState.COMPLETE else np.inf
        tr.cache[_key(x)] = f
        if f < tr.best_f or tr.best_x is None:
            tr.best_f = min(f, tr.best_f)
            tr.best_x = x


def _round(tr: Tracker, study: Any, dist: dict, names: list[str], finished: tuple, k: int) -> None:
    """Ask k trials, evaluate them as one batch, tell the results (one iteration)."""
    from optuna.trial import TrialState

    with _storage_section():
        asked = [study.ask(dist) for _ in range(k)]
    X = np.array([[t.params[nm] for nm in names] for t in asked])
    F = tr.evaluate(X)  # k <= remaining: never exhausts the budget
    with _storage_section():
        for t, f in zip(asked, F, strict=True):
            if np.isfinite(f):
                study.tell(t, float(f))
            else:
                study.tell(t, state=TrialState.FAIL)
        tr.nfev = _count(study, finished)  # trials, not distinct points, count
    tr.iteration()
