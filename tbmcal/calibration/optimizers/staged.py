"""``auto`` with a smooth stand-in objective: find the basin on it, then refine on the target.

A waveform (or PSD) objective over a long record is a phase comparison: its basin around the
truth is about as wide, in relative frequency, as the modal damping ratio, far narrower than any
screening grid, so a global search on it ends in a wrong basin. The FRF distance or the
identified modes of the same logs (``smooth``: one problem per stand-in, by name) vary smoothly
with the parameters and are cheap (no time integration). So:

1. per stand-in (``frf``, ``modal``): the whole :class:`GlobalRefine` strategy (screen,
   multi-start Hooke-Jeeves, least squares) with a budget of its own (:func:`stand_in_budget`),
   a denser screen (the power of two >= 100·n points) and at least 6 starts: its evaluations
   cost no simulation;
2. ``candidates``: up to ``n_candidates`` distinct points of each stand-in and the start point,
   scored on the target. First the end points of the stand-in's local searches (each the bottom
   of a basin it found, best first), then its best evaluated points; distinct means at least
   ``min_distance`` apart (unit cube, max-norm) in the parameters the stand-in depends on. A
   parameter it does not depend on (the modes do not move with a damping ratio: a probe of
   ±``FLAT_PROBE`` around its optimum leaves it unchanged) neither makes two points distinct nor
   takes the stand-in's arbitrary value: it keeps the start point's. Stand-ins disagree where
   the model's form cannot fit the FRF (the shake table's antiresonances), and the modes of a
   chain may be matched by two stiffness distributions (the 3-story's: the frequencies alike,
   the shapes at three sensors not enough to choose): the target decides;
3. ``local[i]``: bounded least squares on the target's residuals (Nelder-Mead without them)
   from each candidate in the order of their target objective, ``PROBE_ITERATIONS`` steps each
   (a candidate whose start is already above ``SKIP_FACTOR`` × the best refined objective lies
   in another basin and is skipped); ``local[best<i>]``: the probes within ``CONTINUE`` × the
   best continue to convergence, sharing the rest of the budget; ``local[more<i>]``: with
   budget left, the other unfinished probes within ``SKIP_FACTOR`` × the best continue too,
   in the order of their objective.
   Before they continue, ``local[sibling<i>]``: given ``siblings`` (a point -> the other points
   whose model has its frequencies: app.siblings), the best probe's siblings are scored and
   probed alike (those starting within SKIP_FACTOR × the best probe). No stand-in need lead
   to them: the 3-story's sine record has k1-k3 = 2215, 3288, 5363 N/m and 1989, 5370, 3656
   with the same three frequencies, and the FRF and the modes of four of five seeds led only
   to the first, which fits the waveform worse (0.727 against 0.662).

Budgets: ``max_evals`` bounds the target's evaluations; each stand-in has its own,
:func:`stand_in_budget` (``smooth_evals``, at most :data:`STAND_IN_FACTOR` × ``max_evals``).
``info["smooth_nfev"]`` holds each stand-in's count, ``info["nfev_total"]`` all of them (what
fit.json, the summary line and the report count).

The target's evaluations go through ``problem`` (history.csv, the cache, resume); the smooth
problem's evaluations are cheap and deterministic, so a resumed fit recomputes them. Each stage
is recorded in ``info["phases"]`` with its objective, evaluations and point.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ...exceptions import TbmcalWarning
from ..objective import PENALTY
from ..result import STATUS_CALLBACK, STATUS_MAX_EVALS, OptimizeResult
from .auto import GlobalRefine, GlobalRefineOptions, _limit
from .base import Optimizer, Start, StopRequested, Tracker, guarded, point_key
from .least_squares import LeastSquares

__all__ = ["Staged"]

#: a further candidate is refined only if it starts below this × the best refined objective
SKIP_FACTOR = 2.0
#: least-squares steps each candidate gets before the best ones continue
PROBE_ITERATIONS = 6
#: probes within this factor of the best probe all continue (a basin whose bottom is close to
#: another's, like the shake table's 43 Hz third mode at 0.503 against 38.9 Hz at 0.499; the
#: 3-story's sine record: a probe at 0.803, 5.6 % above the best probe, ends at 0.706, below it)
CONTINUE = 1.1
#: each stand-in may spend at most this many times max_evals (and at most smooth_evals)
STAND_IN_FACTOR = 10
#: the unit-cube step of the probe that finds the parameters a stand-in does not depend on
FLAT_PROBE = 0.05


def stand_in_budget(max_evals: int, smooth_evals: int) -> int:
    """The evaluations each stand-in may spend: smooth_evals, at most STAND_IN_FACTOR ×
    max_evals (a small fit stays small; 300 or more leaves the default 3000)."""
    return max(min(int(smooth_evals), STAND_IN_FACTOR * int(max_evals)), 1)


def dense(base: GlobalRefine, n: int, max_evals: int) -> GlobalRefine:
    """``base`` for an objective whose evaluations cost no simulation: a dense screen (the power
    of two >= 100·n points) and at least 6 starts, within max_evals."""
    screen = 2 ** int(np.ceil(np.log2(max(64, 100 * n))))
    return GlobalRefine(base.options, smooth="none", n_screen=screen, max_evals=max_evals,
                        n_starts=max(base.options.n_starts, 6))  # fmt: skip


class _Recorded:
    """A problem that keeps every point it evaluates (for picking candidates)."""

    def __init__(self, problem: Any):
        self.problem = problem
        self.dim = int(problem.dim)
        self.X: list[np.ndarray] = []
        self.F: list[float] = []
        if callable(getattr(problem, "residuals_batch", None)):
            self.residuals_batch = problem.residuals_batch

    @property
    def stage(self) -> str:
        """The stand-in search's phase (its problem's, for history.csv)."""
        return str(getattr(self.problem, "stage", ""))

    @stage.setter
    def stage(self, value: str) -> None:
        if hasattr(self.problem, "stage"):
            self.problem.stage = value

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        F = np.asarray(self.problem.evaluate_batch(X), dtype=float)
        self.X.extend(np.atleast_2d(X))
        self.F.extend(F.tolist())
        return F

    def evaluate_new(self, X: np.ndarray) -> np.ndarray:
        """Objective values of X, evaluating only the points not evaluated before."""
        seen = {point_key(x): f for x, f in zip(self.X, self.F, strict=True)}
        keys = [point_key(x) for x in X]
        new = list({k: i for i, k in enumerate(keys) if k not in seen}.values())
        if new:
            seen.update(zip([keys[i] for i in new], self.evaluate_batch(X[new]), strict=True))
        return np.array([seen[k] for k in keys])


class Staged(Optimizer):
    """Global search on a smooth stand-in, local refinement on the target (module doc)."""

    name = "auto"
    options: GlobalRefineOptions
    stores_residuals = True  # least squares from candidates the target has scored before

    def __init__(
        self,
        base: GlobalRefine,
        smooth: Mapping[str, Any],
        *,
        n_candidates: int = 3,
        min_distance: float = 0.1,
        siblings: Callable[[np.ndarray], list[np.ndarray]] | None = None,
    ):
        super().__init__(base.options)  # its settings are the base's
        if not smooth:
            raise ValueError("give at least one smooth stand-in problem")
        self.base, self.smooth = base, dict(smooth)
        self.n_candidates, self.min_distance = int(n_candidates), float(min_distance)
        self.siblings = siblings

    def stand_ins(self) -> Mapping[str, Any]:
        return self.smooth

    def stand_in_evals(self) -> int:
        return stand_in_budget(self.max_evals, self.options.smooth_evals)

    def search(self, start: Start) -> OptimizeResult:
        budget = start.budget
        phases: list[dict[str, Any]] = []
        cands, smooth_nfev = self._stand_in_candidates(start, phases)
        tr = start.tracker("candidates")
        status, message = guarded(tr, lambda: self._refine(tr, cands, start.x0, phases))
        if status == STATUS_MAX_EVALS and tr.nfev < budget:  # a probe's share, not max_evals
            message = (f"the last refinement stopped at its share of the budget ({tr.nfev} of "
                       f"max_evals={budget} used)")  # fmt: skip
        total = tr.nfev + sum(smooth_nfev.values())
        return tr.result(status, message, self.name, phases=phases, smooth_nfev=smooth_nfev,
                         nfev_total=total)  # fmt: skip

    def _stand_in_candidates(
        self, start: Start, phases: list[dict[str, Any]]
    ) -> tuple[np.ndarray, dict[str, int]]:
        """Every stand-in searched (module doc, step 1) and their candidates interleaved by
        rank, near-duplicates dropped; with each stand-in's evaluation count."""
        pool_x, pool_f, smooth_nfev = [], [], {}
        cap = stand_in_budget(start.budget, self.options.smooth_evals)
        for name, smooth in self.smooth.items():
            c, smooth_nfev[name] = self._stand_in(name, smooth, start, cap, phases)
            pool_x += list(c)
            pool_f += list(range(len(c)))  # rank within its own stand-in
        order = np.argsort(pool_f, kind="stable")
        cands = self._distinct([pool_x[i] for i in order], len(self.smooth) * self.n_candidates)
        return cands, smooth_nfev

    def _stand_in(
        self, name: str, smooth: Any, start: Start, cap: int, phases: list[dict[str, Any]]
    ) -> tuple[np.ndarray, int]:
        """One stand-in's global search within ``cap`` evaluations: its candidates and its
        evaluation count (with the flatness probe)."""
        x0, dim = start.x0, int(start.problem.dim)
        rec = _Recorded(smooth)
        probe = 2 * dim + 1  # the flatness probe, within the stand-in's budget
        probe = probe if cap >= 4 * probe else 0
        glob = dense(self.base, dim, cap - probe)
        r1 = glob.minimize(rec, x0=x0, seed=start.seed)
        phases += [
            {"phase": f"{name}:{p['phase']}", "nfev": p["nfev"], "fun": p["fun"],
             "objective": name}
            for p in r1.info.get("phases", [])
        ]  # fmt: skip
        phases.append({"phase": name, "nfev": r1.nfev, "fun": r1.fun, "x": r1.x.tolist(),
                       "objective": name})  # fmt: skip
        F_all = np.array(rec.F)
        if F_all.size and not np.any(np.isfinite(F_all) & (F_all < PENALTY)):
            warnings.warn(
                f"the '{name}' stand-in stage failed on all {F_all.size} of its evaluations "
                "(no candidate from it): the search relies on the other stages",
                TbmcalWarning,
                stacklevel=5,  # the caller of minimize
            )
        n_found = len(rec.F)
        c = self._candidates(rec, r1, x0, probe=bool(probe))
        return c, int(r1.nfev) + len(rec.F) - n_found

    def _refine(
        self, tr: Tracker, cands: np.ndarray, x0: np.ndarray, phases: list[dict[str, Any]]
    ) -> tuple[int, str]:
        """The candidates scored on the target and refined (module doc, step 3)."""
        F = tr.evaluate(np.vstack([x0[None], cands]))
        phases.append({"phase": "candidates", "nfev": tr.nfev, "fun": float(np.min(F)),
                       "candidates": [{"x": c.tolist(), "fun": float(f)}
                                      for c, f in zip(cands, F[1:], strict=True)]})  # fmt: skip
        order = np.argsort(F[1:], kind="stable")
        local = LeastSquares(fd_step=self.options.fd_step, fallback="nelder-mead")
        probe = PROBE_ITERATIONS * (tr.dim + 1)  # LS: n + 1 evaluations a step
        runs: list[OptimizeResult] = []

        def run(x: np.ndarray, budget_left: int) -> OptimizeResult:
            with _limit(tr, budget_left):
                r = local.run(tr, x.copy())
            phases.append({"phase": tr.phase, "nfev": tr.nfev, "fun": r.fun,
                           "x": r.x.tolist(), "status": r.status})  # fmt: skip
            if r.status == STATUS_CALLBACK:
                raise StopRequested
            return r

        for i, j in enumerate(order):
            if runs and F[1 + j] > SKIP_FACTOR * min(r.fun for r in runs):
                continue  # starts far above what a refined candidate reached: another basin
            tr.phase = f"local[{i}]"
            runs.append(run(cands[j], min(probe, tr.remaining)))
        if not runs:
            return STATUS_MAX_EVALS, f"max_evals={tr.max_evals} reached"
        best = min(runs, key=lambda r: r.fun)
        sibs = self.siblings(best.x) if self.siblings is not None and tr.remaining > 0 else []
        if sibs:  # scored first, probed like the candidates: not from far above the best
            tr.phase = "siblings"
            S = np.array(sibs, dtype=float)[: tr.remaining]
            F_s = tr.evaluate(S)
            for i in np.argsort(F_s, kind="stable"):
                if tr.remaining <= 0 or F_s[i] > SKIP_FACTOR * best.fun:
                    break
                tr.phase = f"local[sibling{i}]"
                runs.append(run(S[i], min(probe, tr.remaining)))
        best = min(runs, key=lambda r: r.fun)  # the probes close to the best continue
        near = CONTINUE * best.fun
        going = [r for r in sorted(runs, key=lambda r: r.fun)
                 if r.status == STATUS_MAX_EVALS and r.fun <= near]  # fmt: skip
        # budget left: the other unfinished probes continue too, the best first (a basin
        # whose probe started higher can end lower: the 3-story's 38.9 Hz mode)
        far = SKIP_FACTOR * best.fun
        rest = [r for r in sorted(runs, key=lambda r: r.fun)
                if r.status == STATUS_MAX_EVALS and near < r.fun <= far]  # fmt: skip
        for label, group in (("best", going), ("more", rest)):
            for i, r0 in enumerate(group):
                if tr.remaining <= 0:
                    break
                tr.phase = f"local[{label}{i}]"
                r = run(r0.x, tr.remaining // (len(group) - i))
                best = r if r.fun < best.fun else best
        return best.status, best.message

    def _candidates(
        self, rec: _Recorded, r1: OptimizeResult, x0: np.ndarray, *, probe: bool = True
    ) -> np.ndarray:
        """Up to n_candidates distinct points of one stand-in's search (module doc, step 2):
        its local searches' end points, then its best valid evaluations; the parameters it
        does not depend on set to x0's values (probe False: no probe, all count)."""
        X, F = np.array(rec.X), np.array(rec.F)
        if not F.size or not np.any(np.isfinite(F) & (F < PENALTY)):
            return np.empty((0, x0.size))
        live = ~_flat(rec, np.asarray(r1.x, dtype=float)) if probe else np.ones(x0.size, bool)
        ends = [(float(p["fun"]), np.asarray(p["x"], dtype=float))
                for p in r1.info.get("phases", []) if "x" in p]  # fmt: skip
        ends.append((float(r1.fun), np.asarray(r1.x, dtype=float)))
        ends = [e for e in ends if np.isfinite(e[0]) and e[0] < PENALTY]
        order = [i for i in np.argsort(F, kind="stable") if np.isfinite(F[i]) and F[i] < PENALTY]
        points = [x for _, x in sorted(ends, key=lambda e: e[0])] + [X[i] for i in order]
        points = [np.where(live, x, x0) for x in points]
        return self._distinct(points, self.n_candidates, X.shape[1], live)

    def _distinct(
        self, points: list, limit: int, dim: int | None = None, live: np.ndarray | None = None
    ) -> np.ndarray:
        """Up to ``limit`` of the points, in order, each ``min_distance`` from those taken
        (max-norm over the ``live`` parameters, default all)."""
        out: list[np.ndarray] = []
        for x in points:
            d = [np.abs(x - c) if live is None else np.abs(x - c)[live] for c in out]
            if all(np.max(v, initial=0.0) >= self.min_distance for v in d):
                out.append(np.clip(x, 0.0, 1.0))
            if len(out) == limit:
                break
        n = dim if dim is not None else (len(out[0]) if out else 0)
        return np.array(out).reshape(len(out), n)


def _flat(rec: _Recorded, x: np.ndarray) -> np.ndarray:
    """The parameters (bool mask) a stand-in does not depend on near its optimum x: moving
    each by ±FLAT_PROBE (unit cube) leaves its objective unchanged to 1e-9 relative."""
    n = x.size
    X = np.repeat(x[None], 2 * n, axis=0)
    for j in range(n):
        X[2 * j, j] = min(x[j] + FLAT_PROBE, 1.0)
        X[2 * j + 1, j] = max(x[j] - FLAT_PROBE, 0.0)
    F = rec.evaluate_new(np.vstack([x[None], X]))
    tol = 1e-9 * max(abs(float(F[0])), 1e-12)
    if not np.all(np.isfinite(F)):
        return np.zeros(n, dtype=bool)
    return np.abs(F[1:] - F[0]).reshape(n, 2).max(axis=1) <= tol
