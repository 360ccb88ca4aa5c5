"""``auto`` with a smooth stand-in objective: find the basin on it, then refine on the target.

A waveform (or PSD) objective over a long record is a phase comparison: its basin around the
truth is about as wide, in relative frequency, as the modal damping ratio, far narrower than any
screening grid, so a global search on it ends in a wrong basin. The FRF distance or the
identified modes of the same logs (``smooth``) vary smoothly with the parameters and are cheap
(no time integration). So:

1. ``smooth``: the whole :class:`GlobalRefine` strategy (screen, multi-start Hooke-Jeeves, least
   squares) on the smooth problem, with its own budget ``smooth_evals``, a denser screen (the
   power of two >= 100·n points) and at least 6 starts: its evaluations cost no simulation;
2. ``candidates``: the best ``n_candidates`` distinct points it evaluated (at least
   ``min_distance`` apart in the unit cube, max-norm) and the start point, scored on the target;
3. ``local[i]``: bounded least squares on the target's residuals (Nelder-Mead without them)
   from each candidate in the order of their target objective, sharing the budget; the best
   wins. A further candidate whose start is already above ``SKIP_FACTOR`` × the best refined
   objective lies in another basin and is skipped.

The target's evaluations go through ``problem`` (history.csv, the cache, resume); the smooth
problem's evaluations are cheap and deterministic, so a resumed fit recomputes them. Each stage
is recorded in ``info["phases"]`` with its objective, evaluations and point.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..result import STATUS_CALLBACK, STATUS_MAX_EVALS, OptimizeResult
from .auto import GlobalRefine, _limit
from .base import BudgetExhausted, IterationState, Optimizer, StopRequested, Tracker
from .least_squares import LeastSquares

__all__ = ["Staged"]

#: a further candidate is refined only if it starts below this × the best refined objective
SKIP_FACTOR = 2.0


def dense(base: GlobalRefine, n: int, max_evals: int) -> GlobalRefine:
    """``base`` for an objective whose evaluations cost no simulation: a dense screen (the power
    of two >= 100·n points) and at least 6 starts, within max_evals."""
    opts = base.settings()
    opts.pop("name")
    screen = 2 ** int(np.ceil(np.log2(max(64, 100 * n))))
    return GlobalRefine(**{**opts, "smooth": "none", "n_screen": screen, "max_evals": max_evals,
                           "n_starts": max(base.n_starts, 6)})  # fmt: skip


class _Recorded:
    """A problem that keeps every point it evaluates (for picking candidates)."""

    def __init__(self, problem: Any):
        self.problem = problem
        self.dim = int(problem.dim)
        self.X: list[np.ndarray] = []
        self.F: list[float] = []
        if callable(getattr(problem, "residuals_batch", None)):
            self.residuals_batch = problem.residuals_batch

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        F = np.asarray(self.problem.evaluate_batch(X), dtype=float)
        self.X.extend(np.atleast_2d(X))
        self.F.extend(F.tolist())
        return F


class Staged(Optimizer):
    """Global search on a smooth stand-in, local refinement on the target (module doc)."""

    name = "auto"

    def __init__(
        self,
        base: GlobalRefine,
        smooth: Any,
        *,
        n_candidates: int = 3,
        min_distance: float = 0.1,
        smooth_name: str = "smooth",
    ):
        super().__init__(max_evals=base.max_evals, seed=base.seed)
        self.base, self.smooth = base, smooth
        self.smooth_evals, self.n_candidates = base.smooth_evals, int(n_candidates)
        self.min_distance, self.smooth_name = float(min_distance), smooth_name

    def settings(self) -> dict[str, Any]:
        return self.base.settings()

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
        x0, budget, seed = self._start(problem, x0, max_evals, seed)
        rec = _Recorded(self.smooth)
        glob = dense(self.base, int(problem.dim), self.smooth_evals)
        r1 = glob.minimize(rec, x0=x0, seed=seed)
        phases: list[dict[str, Any]] = [
            {"phase": f"{self.smooth_name}:{p['phase']}", "nfev": p["nfev"], "fun": p["fun"],
             "objective": self.smooth_name}
            for p in r1.info.get("phases", [])
        ]  # fmt: skip
        phases.append({"phase": self.smooth_name, "nfev": r1.nfev, "fun": r1.fun,
                       "x": r1.x.tolist(), "objective": self.smooth_name})  # fmt: skip
        cands = self._candidates(np.array(rec.X), np.array(rec.F))
        tr = Tracker(problem, budget, callback=callback, phase="candidates")
        status, message = STATUS_MAX_EVALS, f"max_evals={budget} reached"
        try:
            F = tr.evaluate(np.vstack([x0[None], cands]))
            phases.append({"phase": "candidates", "nfev": tr.nfev, "fun": float(np.min(F)),
                           "candidates": [{"x": c.tolist(), "fun": float(f)}
                                          for c, f in zip(cands, F[1:], strict=True)]})  # fmt: skip
            order = np.argsort(F[1:], kind="stable")
            local = LeastSquares(fd_step=self.base.fd_step, fallback="nelder-mead")
            best: OptimizeResult | None = None
            for i, j in enumerate(order):
                if best is not None and F[1 + j] > SKIP_FACTOR * best.fun:
                    continue  # starts far above what the best candidate reached: another basin
                share = tr.remaining // (len(order) - i)
                tr.phase = f"local[{i}]"
                with _limit(tr, share):
                    r = local.run(tr, cands[j].copy())
                phases.append({"phase": tr.phase, "nfev": tr.nfev, "fun": r.fun,
                               "x": r.x.tolist(), "status": r.status})  # fmt: skip
                if r.status == STATUS_CALLBACK:
                    raise StopRequested
                if best is None or r.fun < best.fun:
                    best = r
            if best is not None:
                status, message = best.status, best.message
        except BudgetExhausted:
            status, message = STATUS_MAX_EVALS, f"max_evals={budget} reached"
        except StopRequested:
            status, message = STATUS_CALLBACK, "stopped by the callback"
        return tr.result(status, message, self.name, phases=phases, smooth_nfev=r1.nfev)

    def _candidates(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        """The best distinct points of the smooth search (finite objective only)."""
        out: list[np.ndarray] = []
        for i in np.argsort(F, kind="stable"):
            if not np.isfinite(F[i]):
                break
            if all(np.max(np.abs(X[i] - c)) >= self.min_distance for c in out):
                out.append(np.clip(X[i], 0.0, 1.0))
            if len(out) == self.n_candidates:
                break
        return np.array(out).reshape(len(out), X.shape[1])
