"""The default strategy ``auto`` (alias ``global+refine``): screen globally, search locally, refine.

1. Screening: one batch of ``n_screen`` space-filling points over the whole unit cube
   (scrambled Sobol by default, or a Latin hypercube; seeded), plus the start point x0. With
   ``screen: tpe`` the global phase is an optuna TPE study of ``n_screen`` trials instead.
   Default ``n_screen``: the power of two >= max(16, 10·n); never more than half the budget.
2. Starts: the best screened point, then further points in the order of their objective that
   lie at least ``min_distance`` (unit cube, max-norm) from every start taken, up to
   ``n_starts``. Starting from several separated good points is what keeps a multimodal
   objective from trapping the search in the basin around the middle of the bounds.
3. Hooke-Jeeves from each start, in order, sharing one cache and the budget: the starts share
   half of the local budget (each an equal part of what is left; what one does not use passes
   on); if the best of them ran out of its share before converging, Hooke-Jeeves continues
   from its point and step with the other half. The initial step is ``step`` (default: half
   the typical spacing of the screening points, n_screen^(-1/n) / 2).
4. Refinement from the overall best (a fifth of the budget left after screening is kept for
   it when there is a refiner): bounded least squares on the residuals when the problem
   has them (``refine: auto`` or ``least-squares``), ``nelder-mead`` if asked, or ``none``.
   Without residuals ``auto`` skips refinement: Hooke-Jeeves has already converged to ``tol``.

The result is the best point of all phases; ``info`` records each phase (nfev, best objective).
Deterministic for a given seed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..._spec import option
from ...value_rules import Rule
from ..result import STATUS_CALLBACK, STATUS_MAX_EVALS, OptimizeResult
from .base import Optimizer, OptimizerOptions, Start, StopRequested, Tracker, guarded, has_residuals
from .hooke_jeeves import HookeJeeves
from .least_squares import LeastSquares

__all__ = ["GlobalRefine", "GlobalRefineOptions"]

SCREENS = ("sobol", "lhs", "tpe")
REFINES = ("auto", "least-squares", "nelder-mead", "none")
#: ``smooth: auto``: a fit whose target is a waveform or PSD comparison runs the staged strategy
#: (a global search on the logs' FRF or modes first, see staged.py); ``none``: this one only
SMOOTHS = ("auto", "none")


@dataclass(frozen=True, kw_only=True)
class GlobalRefineOptions(OptimizerOptions):
    """The keys of ``auto``: screen (SCREENS), n_screen (None: the power of two >= max(16,
    10·n)), n_starts, min_distance (unit cube, max-norm), step (None: half the screen's
    spacing), shrink/tol/stall (Hooke-Jeeves'), refine (REFINES), fd_step and batch_size (the
    refiner's finite-difference step, TPE's batch), smooth (SMOOTHS), smooth_evals (the most
    the staged strategy spends on each stand-in, at most 10 × max_evals: staged.stand_in_budget)."""

    max_evals: int = option(2000, Rule.COUNT)
    screen: str = option("sobol", SCREENS)
    n_screen: int | None = option(None, Rule.COUNT)
    n_starts: int = option(3, Rule.COUNT)
    min_distance: float = option(0.2, Rule.NONNEGATIVE)
    step: float | None = option(None, Rule.UNIT)
    shrink: float = option(0.5, Rule.OPEN_FRACTION)
    tol: float = option(1e-6, Rule.POSITIVE)
    stall: int = option(50, Rule.WHOLE)
    refine: str = option("auto", REFINES)
    fd_step: float = option(1e-6, Rule.POSITIVE)
    batch_size: int = option(8, Rule.COUNT)
    smooth: str = option("auto", SMOOTHS)
    smooth_evals: int = option(3000, Rule.COUNT)


class GlobalRefine(Optimizer):
    """Screening batch -> multi-start Hooke-Jeeves -> least-squares refinement (module doc;
    options: :class:`GlobalRefineOptions`)."""

    name = "auto"
    Options = GlobalRefineOptions
    options: GlobalRefineOptions

    def stages_on_stand_ins(self) -> bool:
        return self.options.smooth == "auto"

    def screen_size(self, n: int) -> int:
        if self.options.n_screen is not None:
            return int(self.options.n_screen)
        return 2 ** math.ceil(math.log2(max(16, 10 * n)))

    def search(self, start: Start) -> OptimizeResult:
        tr = start.tracker("screen")
        phases: list[dict[str, Any]] = []
        status, message = guarded(tr, lambda: self._phases(start, tr, phases))
        return tr.result(status, message, self.name, phases=phases)

    def _phases(self, start: Start, tr: Tracker, phases: list[dict[str, Any]]) -> tuple[int, str]:
        """Screen, local searches, refinement (module doc); each phase into ``phases``."""
        n, o, budget = tr.dim, self.options, start.budget
        m = min(self.screen_size(n), max(budget // 2, 1))  # half the budget at most: the
        # local searches need the rest (a 512-point dense screen took all of a 300 budget)
        pts, vals = self._screen(tr, start.x0, m, start.seed)
        phases.append({"phase": o.screen, "nfev": tr.nfev, "fun": tr.best_f})
        step = o.step if o.step is not None else 0.5 * max(m, 1) ** (-1.0 / n)
        hj = HookeJeeves(max_evals=budget, step=min(max(step, 1e-3), 1.0),
                         shrink=o.shrink, tol=o.tol, stall=o.stall)  # fmt: skip
        starts = self._starts(pts, vals)
        refine = self._refiner(start.problem)
        reserve = tr.remaining // 5 if refine is not None else 0
        hj_end = tr.nfev + tr.remaining - reserve  # the local phases end here
        best_run = self._local(tr, hj, starts, hj_end, start, phases)
        status, message = STATUS_MAX_EVALS, f"max_evals={budget} reached"
        if best_run is not None:
            status, message = best_run.status, best_run.message
            if status == STATUS_MAX_EVALS:
                message = f"evaluation budget spent (max_evals={budget})"
        if refine is not None and tr.remaining > 0 and tr.best_x is not None:
            tr.phase = "refine"
            r = refine.run(tr, tr.best_x.copy())
            phases.append({"phase": r.optimizer, "nfev": tr.nfev, "fun": r.fun,
                           "status": r.status})  # fmt: skip
            if r.status == STATUS_CALLBACK:
                raise StopRequested
            if r.status != STATUS_MAX_EVALS:
                status, message = r.status, r.message
        return status, message

    def _local(
        self,
        tr: Tracker,
        hj: HookeJeeves,
        starts: list[np.ndarray],
        hj_end: int,
        start: Start,
        phases: list[dict[str, Any]],
    ) -> OptimizeResult | None:
        """Hooke-Jeeves from each start, then the best continued (module doc, step 3): the
        best run (None: no start)."""
        o = self.options
        explore = (hj_end - tr.nfev) // 2  # half for the starts, half to finish the best
        explore_end = tr.nfev + explore
        best_run: OptimizeResult | None = None
        for i, s in enumerate(starts):
            share = (explore_end - tr.nfev) // (len(starts) - i)
            tr.phase = f"hooke-jeeves[{i}]"
            with _limit(tr, max(share, 0)):
                run = hj.run(tr, s, checkpoint=start.checkpoint)
            phases.append({"phase": tr.phase, "nfev": tr.nfev, "fun": run.fun,
                           "x": run.x.tolist(), "status": run.status})  # fmt: skip
            if run.status == STATUS_CALLBACK:
                raise StopRequested
            if best_run is None or run.fun < best_run.fun:
                best_run = run
        if best_run is not None and best_run.status == STATUS_MAX_EVALS:
            # the best start ran out of its share: continue it with its current step
            tr.phase = "hooke-jeeves[best]"
            cont = HookeJeeves(max_evals=start.budget, step=min(best_run.info["step"], 1.0),
                               shrink=o.shrink, tol=o.tol, stall=o.stall)  # fmt: skip
            with _limit(tr, max(hj_end - tr.nfev, 0)):
                run = cont.run(tr, best_run.x.copy(), checkpoint=start.checkpoint)
            phases.append({"phase": tr.phase, "nfev": tr.nfev, "fun": run.fun,
                           "status": run.status})  # fmt: skip
            if run.status == STATUS_CALLBACK:
                raise StopRequested
            best_run = run
        return best_run

    # -- phases ------------------------------------------------------------------------------
    def _screen(self, tr: Tracker, x0: np.ndarray, m: int, seed: int | None):
        n = tr.dim
        if m <= 0:
            return x0[None], tr.evaluate(x0[None])
        if self.options.screen == "tpe":
            return self._tpe(tr, x0, m, seed)
        if self.options.screen == "sobol":
            # a prefix of the scrambled sequence (the same points as random(m)); Sobol's
            # power-of-2 balance matters for integration, not for spreading a screen
            eng = qmc.Sobol(n, scramble=True, seed=seed)
            S = eng.random_base2(int(np.ceil(np.log2(m))))[:m]
        else:
            S = qmc.LatinHypercube(n, seed=seed).random(m)
        pts = np.vstack([x0[None], S])
        return pts, tr.evaluate(pts)

    def _tpe(self, tr: Tracker, x0: np.ndarray, m: int, seed: int | None):
        import optuna
        from optuna.trial import TrialState

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        names = [f"x{i}" for i in range(tr.dim)]
        dist: dict[str, optuna.distributions.BaseDistribution] = {
            nm: optuna.distributions.FloatDistribution(0.0, 1.0) for nm in names
        }
        sampler = optuna.samplers.TPESampler(
            seed=seed, multivariate=True, constant_liar=self.options.batch_size > 1
        )
        study = optuna.create_study(sampler=sampler, direction="minimize")
        study.enqueue_trial(dict(zip(names, (float(v) for v in x0), strict=True)))
        pts: list[np.ndarray] = []
        vals: list[float] = []
        while len(pts) < m + 1:
            k = min(self.options.batch_size, m + 1 - len(pts))
            asked = [study.ask(dist) for _ in range(k)]
            X = np.array([[t.params[nm] for nm in names] for t in asked])
            F = tr.evaluate(X)
            for t, f in zip(asked, F, strict=True):
                if np.isfinite(f):
                    study.tell(t, float(f))
                else:
                    study.tell(t, state=TrialState.FAIL)
            pts.extend(X)
            vals.extend(F)
            tr.iteration()
        return np.array(pts), np.array(vals)

    def _starts(self, pts: np.ndarray, vals: np.ndarray) -> list[np.ndarray]:
        order = np.argsort(vals, kind="stable")
        starts: list[np.ndarray] = []
        for i in order:
            if not np.isfinite(vals[i]) and starts:
                break
            p = pts[i]
            if all(np.max(np.abs(p - s)) >= self.options.min_distance for s in starts):
                starts.append(p.copy())
            if len(starts) == self.options.n_starts:
                break
        return starts

    def _refiner(self, problem: Any) -> LeastSquares | None:
        if self.options.refine == "none":
            return None
        if self.options.refine == "auto" and not has_residuals(problem):
            return None
        return LeastSquares(fd_step=self.options.fd_step, fallback="nelder-mead")


@contextmanager
def _limit(tr: Tracker, budget: int) -> Iterator[None]:
    """Temporarily lower the tracker's budget to ``budget`` more evaluations."""
    saved = tr.max_evals
    tr.max_evals = min(saved, tr.nfev + int(budget))
    try:
        yield
    finally:
        tr.max_evals = saved
