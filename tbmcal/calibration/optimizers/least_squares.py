"""Local refinement: bounded least squares on the residual vector, or a direct-search fallback.

With ``residuals_batch``: ``scipy.optimize.least_squares`` (trust-region reflective) on the unit
cube, the finite-difference Jacobian computed as ONE batch of n perturbed points (forward
differences of size ``fd_step``, stepping inward at an upper bound), the variables scaled by
the Jacobian's column norms (``x_scale="jac"``, Moré, "The Levenberg-Marquardt algorithm:
implementation and theory", 1978): a waveform's stiffnesses move its phase hundreds of times
more than a damping ratio moves its amplitude, and a trust region of one radius in the unit
cube crawls along the damping (the 3-story's sine record: objective 0.753 after 1500
evaluations with one radius, 0.662 with the scaled one). A non-finite residual is
replaced by a large value so the trust region rejects the step. Without residuals:
``scipy.optimize.minimize`` with Nelder-Mead (or Powell), bounded to the unit cube. The best
point by the *objective* is returned; the evaluation budget covers residual and objective
evaluations alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize

from ..._spec import option
from ...exceptions import ConfigError
from ...value_rules import Rule
from ..result import STATUS_CONVERGED, STATUS_MAX_EVALS, OptimizeResult
from .base import Optimizer, OptimizerOptions, Start, Tracker, at, guarded, has_residuals

__all__ = ["FALLBACKS", "LeastSquares", "LeastSquaresOptions"]

FALLBACKS = ("nelder-mead", "powell")
METHODS = ("trf", "dogbox")


@dataclass(frozen=True, kw_only=True)
class LeastSquaresOptions(OptimizerOptions):
    """The keys of least squares: fd_step (finite-difference step in unit coordinates, < 0.5);
    method ('trf' or 'dogbox'); xtol/ftol/gtol (scipy's tolerances); fallback (FALLBACKS,
    without residuals); initial_simplex (size of the fallback's start simplex / Powell's start
    step, unit space)."""

    max_evals: int = option(500, Rule.COUNT)
    fd_step: float = option(1e-6, Rule.POSITIVE)
    method: str = option("trf", METHODS)
    xtol: float = option(1e-10, Rule.POSITIVE)
    ftol: float = option(1e-10, Rule.POSITIVE)
    gtol: float = option(1e-10, Rule.POSITIVE)
    fallback: str = option("nelder-mead", FALLBACKS)
    initial_simplex: float = option(0.05, Rule.UNIT)

    def validate(self, key: str) -> None:
        if self.fd_step >= 0.5:
            raise ConfigError(f"must be in (0, 0.5), found {self.fd_step}",
                              key=at(key, "fd_step"))  # fmt: skip


class LeastSquares(Optimizer):
    """Bounded least squares from x0 (or a Nelder-Mead/Powell fallback without residuals;
    options: :class:`LeastSquaresOptions`)."""

    name = "least-squares"
    Options = LeastSquaresOptions
    options: LeastSquaresOptions

    stores_residuals = True  # its Jacobian asks for residuals at points evaluated before

    def search(self, start: Start) -> OptimizeResult:
        return self.run(start.tracker(self.name), start.x0)

    def run(self, tr: Tracker, x0: np.ndarray) -> OptimizeResult:
        """Run on an existing Tracker (shared cache and budget)."""
        use_lsq = has_residuals(tr.problem)
        name = self.name if use_lsq else f"{self.name}/{self.options.fallback}"
        tr.begin_run()
        step = self._lsq if use_lsq else self._direct
        status, message = guarded(tr, lambda: step(tr, np.asarray(x0, dtype=float)))
        return tr.run_result(status, message, name)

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

        o = self.options
        h = o.fd_step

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
            fun, x0, jac=jac, bounds=(0.0, 1.0), method=o.method,
            xtol=o.xtol, ftol=o.ftol, gtol=o.gtol, max_nfev=10 * tr.max_evals + 10,
            x_scale="jac",
        )  # fmt: skip
        return STATUS_CONVERGED if sol.status > 0 else STATUS_MAX_EVALS, self._words(sol)

    def _words(self, sol: Any) -> str:
        """scipy's termination message in an engineer's words (the tolerance it met)."""
        o = self.options
        words = {
            1: f"converged: the gradient is flat (below gtol = {o.gtol:g})",
            2: "converged: the last step improved the objective by less than "
            f"{o.ftol:g} of its value (ftol)",
            3: "converged: the parameters changed by less than "
            f"{o.xtol:g} of the search range in the last step (xtol)",
            4: "converged: the last step changed neither the objective (ftol = "
            f"{o.ftol:g}) nor the parameters (xtol = {o.xtol:g}) noticeably",
            0: "stopped: the evaluation budget was used up before convergence",
        }
        return words.get(int(sol.status), str(sol.message))

    def _direct(self, tr: Tracker, x0: np.ndarray) -> tuple[int, str]:
        n, size = len(x0), self.options.initial_simplex

        def f(x: np.ndarray) -> float:
            v = float(tr.evaluate(x[None])[0])
            return v if np.isfinite(v) else 1e300

        opts: dict[str, Any] = {"maxfev": 10 * tr.max_evals + 10}
        if self.options.fallback == "nelder-mead":
            simplex = [x0]
            for i in range(n):
                e = np.zeros(n)
                e[i] = size if x0[i] + size <= 1 else -size
                simplex.append(x0 + e)
            opts.update(initial_simplex=np.array(simplex), xatol=1e-8, fatol=1e-12)
            method = "Nelder-Mead"
        else:
            opts.update(direc=np.eye(n) * size, xtol=1e-8, ftol=1e-12)
            method = "Powell"
        sol = scipy.optimize.minimize(
            f, x0, method=method, bounds=[(0.0, 1.0)] * n, options=opts,
            callback=lambda *_: tr.iteration(),
        )  # fmt: skip
        return STATUS_CONVERGED if sol.success else STATUS_MAX_EVALS, str(sol.message)
