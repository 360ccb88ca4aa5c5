"""Hooke-Jeeves pattern search in the unit cube, with batched exploratory moves.

Algorithm after R. Hooke and T. A. Jeeves, "'Direct Search' Solution of Numerical and
Statistical Problems", Journal of the ACM 8(2):212-229, 1961 (written from the paper's
description):

* exploratory move around a point c with step h: the textbook tries c ± h·e_i one coordinate
  after the other. Here all 2n points c ± h·e_i (and c itself after a pattern move) are
  evaluated as ONE batch; each coordinate whose better side improves on f(c) contributes its
  move, the combined point is evaluated (one more evaluation, when more than one coordinate
  improved) and the better of the combined point and the best single move is the result;
* pattern move: after a successful exploration from base b to x, jump to p = x + (x - b),
  make b = x and explore around p; keep going while that improves on f(b), else return to
  exploring around b;
* step reduction: an exploration around the base that improves nothing multiplies h by
  ``shrink``.

Bounds by projection: every trial point is clipped onto [0, 1]^n (and put on the 1e-12 grid
of the cache keys, so no rounding drift accumulates), so an optimum on a bound is reached
exactly. A cache (the Tracker) makes sure no point is evaluated twice. Stops: h < tol
(converged), the evaluation budget, or ``stall`` iterations without improvement of the best
objective by more than ``ftol`` (relative). No randomness: the run is a function of x0 and the
settings, which is what makes replaying it through the evaluation cache an exact resume.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._spec import option
from ...value_rules import Rule
from ..evaluations import KEY_DECIMALS, atomic_write_text
from ..result import STATUS_CONVERGED, STATUS_STALLED, OptimizeResult
from .base import Optimizer, OptimizerOptions, Start, Tracker, guarded

__all__ = ["HookeJeeves", "HookeJeevesOptions"]


@dataclass(frozen=True, kw_only=True)
class HookeJeevesOptions(OptimizerOptions):
    """Hooke-Jeeves' keys (``seed`` is accepted and ignored: the search is deterministic).

    step: initial step in unit-cube coordinates (0.1 = a tenth of each parameter's range, in its
    scale); shrink: step factor after a failed exploration (0 < shrink < 1); tol: stop when the
    step is below it; stall: stop after that many iterations without improvement (0: never);
    ftol: relative improvement that counts for ``stall``.
    """

    max_evals: int = option(2000, Rule.COUNT)
    step: float = option(0.1, Rule.UNIT)
    shrink: float = option(0.5, Rule.OPEN_FRACTION)
    tol: float = option(1e-6, Rule.POSITIVE)
    stall: int = option(50, Rule.WHOLE)
    ftol: float = option(0.0, Rule.NONNEGATIVE)


class HookeJeeves(Optimizer):
    """Hooke-Jeeves pattern search (options: :class:`HookeJeevesOptions`)."""

    name = "hooke-jeeves"
    Options = HookeJeevesOptions
    options: HookeJeevesOptions

    def search(self, start: Start) -> OptimizeResult:
        return self.run(start.tracker(self.name), start.x0, checkpoint=start.checkpoint)

    def run(self, tr: Tracker, x0: np.ndarray, *, checkpoint: str | Path | None = None):
        """Run on an existing Tracker (shared cache and budget, as in the ``auto`` strategy)."""
        state: dict[str, Any] = {"h": self.options.step}
        tr.begin_run()
        x = np.asarray(x0, dtype=float)
        status, message = guarded(tr, lambda: self._search(tr, x, state, checkpoint))
        return tr.run_result(status, message, self.name, step=state["h"])

    def _search(self, tr: Tracker, x0: np.ndarray, state: dict, checkpoint) -> tuple[int, str]:
        b = x0.copy()
        fb = float(tr.evaluate(b[None])[0])
        p: np.ndarray | None = None  # pattern point to explore around, None: explore around b
        h = self.options.step
        stall_count, ref = 0, fb
        while True:
            if h < self.options.tol:
                return STATUS_CONVERGED, f"step {h:.3g} < tol {self.options.tol:.3g}"
            if p is None:
                x, fx = self._explore(tr, b, fb, h)
            else:
                x, fx = self._explore(tr, p, None, h)
            if fx < fb:
                p = _project(2.0 * x - b)
                b, fb = x, fx
                if np.array_equal(p, b):
                    p = None
            elif p is not None:
                p = None
            else:
                h *= self.options.shrink
            state["h"] = h
            if _improved(fb, ref, self.options.ftol):  # fb: this run's best (auto shares tr)
                stall_count, ref = 0, fb
            else:
                stall_count += 1
            if checkpoint is not None:
                self._checkpoint(checkpoint, tr, b, fb, p, h, stall_count)
            tr.iteration()
            if self.options.stall and stall_count >= self.options.stall:
                return STATUS_STALLED, f"no improvement in {stall_count} iterations"

    @staticmethod
    def _explore(
        tr: Tracker, c: np.ndarray, fc: float | None, h: float
    ) -> tuple[np.ndarray, float]:
        """Batched exploratory move around c (f(c) evaluated in the same batch when unknown)."""
        n = len(c)
        eye = np.eye(n) * h
        trial = _project(np.concatenate([c + eye, c - eye]))  # rows: +e_0.., then -e_0..
        pts = trial if fc is not None else np.vstack([c[None], trial])
        F = tr.evaluate(pts)
        if fc is None:
            fc, F = float(F[0]), F[1:]
        fplus, fminus = F[:n], F[n:]
        moves: list[tuple[int, np.ndarray, float]] = []  # (coordinate, point, value)
        for i in range(n):
            if fplus[i] < fc and fplus[i] <= fminus[i]:
                moves.append((i, trial[i], float(fplus[i])))
            elif fminus[i] < fc:
                moves.append((i, trial[n + i], float(fminus[i])))
        if not moves:
            return c, fc
        best_single = min(moves, key=lambda m: m[2])  # first of equal values: deterministic
        if len(moves) == 1:
            return best_single[1], best_single[2]
        comb = c.copy()
        for i, pt, _ in moves:
            comb[i] = pt[i]
        fcomb = float(tr.evaluate(comb[None])[0])
        if fcomb < best_single[2]:
            return comb, fcomb
        return best_single[1], best_single[2]

    def _checkpoint(self, path, tr: Tracker, b, fb, p, h, stall_count) -> None:
        state = {
            "optimizer": self.name,
            "settings": self.settings(),
            "nit": tr.nit + 1,
            "nfev": tr.nfev,
            "base": [float(v) for v in b],
            "base_fun": float(fb) if np.isfinite(fb) else repr(float(fb)),
            "pattern": None if p is None else [float(v) for v in p],
            "step": h,
            "stall_count": stall_count,
            "best_fun": float(tr.best_f) if np.isfinite(tr.best_f) else repr(float(tr.best_f)),
            "best_x": None if tr.best_x is None else [float(v) for v in tr.best_x],
        }
        atomic_write_text(path, json.dumps(state, indent=1))


def _project(x: np.ndarray) -> np.ndarray:
    """Clip onto the unit cube, on the 1e-12 grid of the cache keys (a bound is hit exactly)."""
    return np.round(np.clip(x, 0.0, 1.0), KEY_DECIMALS) + 0.0


def _improved(new: float, ref: float, ftol: float) -> bool:
    if not np.isfinite(ref):
        return bool(np.isfinite(new))
    return new < ref - ftol * abs(ref)
