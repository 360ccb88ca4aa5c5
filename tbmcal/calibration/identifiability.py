"""Which parameters do the data determine? Local sensitivities at the optimum.

J is the Jacobian of the residual vector with respect to the free parameters in the optimizer's
unit space (central differences, one-sided at a bound, all 2n points in one batch). From it:

- sensitivities: ‖J[:, j]‖, how strongly the residuals respond to each parameter;
- the SVD J = U Σ Vᵀ: a direction whose singular value is below ``weak`` × σ_max (or missing
  because there are fewer residuals than parameters) is not determined by the data; a parameter
  is *undetermined* when more than half of its variance lies in such directions;
- the correlation matrix of the (Gauss-Newton) covariance s²(JᵀJ)⁺, s² = ‖r‖²/max(m − n, 1),
  and each parameter's standard error in unit space (``unit_std``);
- parameters at a bound of the search range.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

WEAK = 1e-3
STEP = 1e-3
AT_BOUND = 1e-6
#: a target counts among a parameter's sources from this share of its squared sensitivity
INFORMED_SHARE = 0.05


@dataclass(frozen=True)
class Identifiability:
    """The analysis at one point (names: the free parameters, in order)."""

    names: tuple[str, ...]
    sensitivities: np.ndarray  # (n,)
    singular_values: np.ndarray  # (n,) zeros where m < n
    singular_vectors: np.ndarray  # (n, n) columns = directions in unit space
    correlation: np.ndarray  # (n, n)
    unit_std: np.ndarray  # (n,)
    determined: tuple[str, ...]
    undetermined: tuple[str, ...]
    at_bound: tuple[str, ...]
    n_residuals: int
    warning: str
    #: per parameter, the targets its sensitivity comes from: [(residual label, share of
    #: ‖J[:, j]‖²), ...], largest first, shares ≥ INFORMED_SHARE (empty: labels not known)
    informed_by: dict[str, list[tuple[str, float]]] = field(default_factory=dict)

    def to_dict(self) -> dict:
        def clean(a):
            return np.where(np.isfinite(a), a, np.nan).round(12).tolist()

        return {
            "parameters": list(self.names),
            "sensitivities": dict(zip(self.names, clean(self.sensitivities), strict=True)),
            "singular_values": clean(self.singular_values),
            "singular_vectors": clean(self.singular_vectors),
            "correlation": clean(self.correlation),
            "unit_std": dict(zip(self.names, clean(self.unit_std), strict=True)),
            "determined": list(self.determined),
            "undetermined": list(self.undetermined),
            "at_bound": list(self.at_bound),
            "n_residuals": self.n_residuals,
            "warning": self.warning,
            **({"informed_by": {n: [[lab, round(float(sh), 4)] for lab, sh in v]
                                for n, v in self.informed_by.items()}}
               if self.informed_by else {}),
        }  # fmt: skip


def jacobian(
    residuals_batch: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = STEP
) -> np.ndarray:
    """Central-difference Jacobian (m, n) of residuals at x in the unit cube; one batch call."""
    n = x.size
    lo = np.maximum(x - step, 0.0)
    hi = np.minimum(x + step, 1.0)
    X = np.empty((2 * n, n))
    for j in range(n):
        X[2 * j] = x
        X[2 * j, j] = hi[j]
        X[2 * j + 1] = x
        X[2 * j + 1, j] = lo[j]
    R = np.asarray(residuals_batch(X), dtype=float)
    J = np.empty((R.shape[1], n))
    for j in range(n):
        J[:, j] = (R[2 * j] - R[2 * j + 1]) / (hi[j] - lo[j])
    return J


def analyse(
    names: Sequence[str],
    x: np.ndarray,
    J: np.ndarray,
    r: np.ndarray,
    *,
    weak: float = WEAK,
    labels: Sequence[str] | None = None,
) -> Identifiability:
    """Identifiability from the Jacobian J (m, n) and residuals r (m,) at x (unit space);
    ``labels`` (m,): what each residual measures, for ``informed_by``."""
    names = tuple(names)
    m, n = J.shape
    finite = np.all(np.isfinite(J))
    if not finite:
        J = np.nan_to_num(J, nan=0.0, posinf=0.0, neginf=0.0)
    sens = np.linalg.norm(J, axis=0)
    _, s, vt = np.linalg.svd(J, full_matrices=m < n)  # Vᵀ is n × n either way
    sv = np.zeros(n)
    sv[: s.size] = s
    V = vt.T
    smax = sv.max() if sv.size and sv.max() > 0 else 1.0
    weak_dirs = sv < weak * smax
    share_weak = (V[:, weak_dirs] ** 2).sum(axis=1)
    undetermined = tuple(nm for nm, w in zip(names, share_weak, strict=True) if w > 0.5)
    determined = tuple(nm for nm in names if nm not in undetermined)
    s2 = float(r @ r) / max(m - n, 1)
    cov = np.linalg.pinv(J.T @ J) * s2
    d = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(d, d)
    corr = np.where(np.outer(d, d) > 0, corr, np.nan)
    np.fill_diagonal(corr, 1.0)
    at_bound = tuple(
        nm for nm, xi in zip(names, x, strict=True) if xi <= AT_BOUND or xi >= 1 - AT_BOUND
    )
    warn = []
    if m < n:
        warn.append(f"{m} target values cannot determine {n} parameters")
    if undetermined:
        warn.append(
            "not determined by the data: "
            + ", ".join(undetermined)
            + " (add spectral targets, more sensors or operating conditions, or fix "
            "them)"
        )
    if not finite:
        warn.append("some sensitivities could not be computed (failed simulations near x)")
    informed: dict[str, list[tuple[str, float]]] = {}
    if labels is not None and len(labels) == m:
        for j, nm in enumerate(names):
            tot = float(np.sum(J[:, j] ** 2))
            share = J[:, j] ** 2 / tot if tot > 0 else np.zeros(m)
            order = np.argsort(-share)
            informed[nm] = [(str(labels[i]), float(share[i])) for i in order
                            if share[i] >= INFORMED_SHARE]  # fmt: skip
    return Identifiability(
        names,
        sens,
        sv,
        V,
        corr,
        d,
        determined,
        undetermined,
        at_bound,
        m,
        "; ".join(warn),
        informed,
    )
