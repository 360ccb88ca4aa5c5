"""Local refinement: bounded least squares on the residual vector, or a direct-search fallback.

With ``residuals_batch``: ``scipy.optimize.least_squares`` (trust-region reflective) on the unit
cube, the finite-difference Jacobian computed as ONE batch of n perturbed points (forward
differences of size ``fd_step``, stepping inward at an upper bound). A non-finite residual is
replaced by a large value so the trust region rejects the step. Without residuals:
``scipy.optimize.minimize`` with Nelder-Mead (or Powell), bounded to the unit cube. The best
point by the *objective* is returned; the evaluation budget covers residual and objective
evaluations alike.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize

from ..result import STATUS_CALLBACK, STATUS_CONVERGED, STATUS_MAX_EVALS, OptimizeResult
from .base import (
    BudgetExhausted,
    IterationState,
    Optimizer,
    StopRequested,
    Tracker,
    has_residuals,
)

__all__ = ["LeastSquares"]

FALLBACKS = ("nelder-mead", "powell")


class LeastSquares(Optimizer):
    """Bounded least squares from x0 (or a Nelder-Mead/Powell fallback without residuals).

    fd_step: finite-difference step in unit coordinates; method: 'trf' or 'dogbox';
    xtol/ftol/gtol: scipy's tolerances; fallback: 'nelder-mead' or 'powell';
    initial_simplex: size of the fallback's start simplex / Powell's start step (unit space).
    """

    name = "least-squares"

    def __init__(
        self,
        *,
        max_evals: int = 500,
        fd_step: float = 1e-6,
        method: str = "trf",
        xtol: float = 1e-10,
        ftol: float = 1e-10,
        gtol: float = 1e-10,
        fallback: str = "nelder-mead",
        initial_simplex: float = 0.05,
        seed: int | None = None,
    ):
        super().__init__(max_evals=max_evals, seed=seed)
        if method not in ("trf", "dogbox"):
            raise ValueError(f"method must be 'trf' or 'dogbox', found {method!r}")
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {FALLBACKS}, found {fallback!r}")
        if not 0 < fd_step < 0.5:
            raise ValueError(f"fd_step must be in (0, 0.5), found {fd_step}")
        self.fd_step, self.method, self.fallback = float(fd_step), method, fallback
        self.xtol, self.ftol, self.gtol = float(xtol), float(ftol), float(gtol)
        self.initial_simplex = float(initial_simplex)

    def settings(self) -> dict[str, Any]:
        return {
            **super().settings(),
            "fd_step": self.fd_step,
            "method": self.method,
            "xtol": self.xtol,
            "ftol": self.ftol,
            "gtol": self.gtol,
            "fallback": self.fallback,
            "initial_simplex": self.initial_simplex,
        }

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
        x, budget, _ = self._start(problem, x0, max_evals, seed)
        tr = Tracker(problem, budget, callback=callback, phase=self.name)
        return self.run(tr, x)

    def run(self, tr: Tracker, x0: np.ndarray) -> OptimizeResult:
        """Run on an existing Tracker (shared cache and budget)."""
        use_lsq = has_residuals(tr.problem)
        name = self.name if use_lsq else f"{self.name}/{self.fallback}"
        try:
            if use_lsq:
                status, message = self._lsq(tr, np.asarray(x0, dtype=float))
            else:
                status, message = self._direct(tr, np.asarray(x0, dtype=float))
        except BudgetExhausted:
            status, message = STATUS_MAX_EVALS, f"max_evals={tr.max_evals} reached"
        except StopRequested:
            status, message = STATUS_CALLBACK, "stopped by the callback"
        return tr.result(status, message, name)

    def _lsq(self, tr: Tracker, x0: np.ndarray) -> tuple[int, str]:
        r0 = tr.residuals(x0[None])[0]
        finite = r0[np.isfinite(r0)]
        big = 1e3 * max(1.0, float(np.max(np.abs(finite))) if finite.size else 1.0)
        if not np.all(np.isfinite(r0)):
            return STATUS_CONVERGED, "residuals at x0 are not finite: nothing to refine"

        def clean(R: np.ndarray) -> np.ndarray:
            return np.where(np.isfinite(R), R, big)

        def fun(x: np.ndarray) -> np.ndarray:
            r = clean(tr.residuals(x[None])[0])
            tr.iteration()
            return r

        h = self.fd_step

        def jac(x: np.ndarray) -> np.ndarray:
            r = clean(tr.residuals(x[None])[0])  # cached: fun was just called at x
            steps = np.where(x + h <= 1.0, h, -h)
            X = np.clip(x[None, :] + np.diag(steps), 0.0, 1.0)
            R = tr.residuals(X)
            J = (R - r[None, :]).T / steps[None, :]
            bad = ~np.all(np.isfinite(R), axis=1)
            J[:, bad] = 0.0
            return J

        sol = scipy.optimize.least_squares(
            fun, x0, jac=jac, bounds=(0.0, 1.0), method=self.method,
            xtol=self.xtol, ftol=self.ftol, gtol=self.gtol, max_nfev=10 * tr.max_evals + 10,
        )  # fmt: skip
        return STATUS_CONVERGED if sol.status > 0 else STATUS_MAX_EVALS, self._words(sol)

    def _words(self, sol: Any) -> str:
        """scipy's termination message in an engineer's words (the tolerance it met)."""
        words = {
            1: f"converged: the gradient is flat (below gtol = {self.gtol:g})",
            2: "converged: the last step improved the objective by less than "
            f"{self.ftol:g} of its value (ftol)",
            3: "converged: the parameters changed by less than "
            f"{self.xtol:g} of the search range in the last step (xtol)",
            4: "converged: the last step changed neither the objective (ftol = "
            f"{self.ftol:g}) nor the parameters (xtol = {self.xtol:g}) noticeably",
            0: "stopped: the evaluation budget was used up before convergence",
        }
        return words.get(int(sol.status), str(sol.message))

    def _direct(self, tr: Tracker, x0: np.ndarray) -> tuple[int, str]:
        n = len(x0)

        def f(x: np.ndarray) -> float:
            v = float(tr.evaluate(x[None])[0])
            return v if np.isfinite(v) else 1e300

        opts: dict[str, Any] = {"maxfev": 10 * tr.max_evals + 10}
        if self.fallback == "nelder-mead":
            simplex = [x0]
            for i in range(n):
                e = np.zeros(n)
                e[i] = (
                    self.initial_simplex
                    if x0[i] + self.initial_simplex <= 1
                    else -self.initial_simplex
                )
                simplex.append(x0 + e)
            opts.update(initial_simplex=np.array(simplex), xatol=1e-8, fatol=1e-12)
            method = "Nelder-Mead"
        else:
            opts.update(direc=np.eye(n) * self.initial_simplex, xtol=1e-8, ftol=1e-12)
            method = "Powell"
        sol = scipy.optimize.minimize(
            f, x0, method=method, bounds=[(0.0, 1.0)] * n, options=opts,
            callback=lambda *_: tr.iteration(),
        )  # fmt: skip
        return STATUS_CONVERGED if sol.success else STATUS_MAX_EVALS, str(sol.message)
