"""Intervals for the calibrated parameters: Laplace (Gauss-Newton) with an honest noise model.

Pure arrays. From the Jacobian J (m, n) of the residuals in the optimizer's unit cube and the
residuals r (m,) at the optimum:

- noise variance s² = ‖r‖² / (m − n) (without blocks, residuals whose Jacobian row is zero,
  like the fixed cost of an unpaired mode, are left out of m and r: no parameter explains them);
- the number of *independent* residuals m_eff: a waveform residual is autocorrelated, so each
  block (one sensor of one condition) counts its effective sample size
  n_eff = n / τ, τ = 1 + 2 Σ ρ_k, summed with Geyer's initial positive (monotone) sequence;
- covariance s² (JᵀJ)⁺ · m / m_eff in unit space; a 95 % interval x ± 1.96 σ mapped to SI
  through the parameter space (a log-scale parameter's symmetric unit interval is a
  multiplicative one in SI), clipped to the bounds.

A parameter at a bound gets a one-sided 95 % interval (x ∓ 1.645 σ up to the bound) and
``one_sided`` naming the bound the interval runs to (``"lower"``: an upper limit only, the
interval reaches the lower bound; ``"upper"``: a lower limit only); an interval that crosses a
bound is clipped and flagged the same way. An undetermined parameter's interval is its bounds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

Z2 = 1.959963984540054  # two-sided 95 %
Z1 = 1.6448536269514722  # one-sided 95 %
AT_BOUND = 1e-6
NEAR_BOUND = 0.02  # unit-space distance counted as "near a bound" (auto's mcmc trigger)
STRONG_CORRELATION = 0.95
#: relative discretisation bias above which fit.json warns (the intervals include it anyway)
DISCRETISATION_LIMIT = 2e-3


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """Sample autocorrelation ρ_0..ρ_{n−1} of x (demeaned, biased estimator, via FFT)."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    n = x.size
    if n < 2 or not np.any(x):
        return np.ones(max(n, 1))
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(x, size)
    acov = np.fft.irfft(f * np.conj(f), size)[:n]
    return acov / acov[0]


def integrated_time(x: np.ndarray) -> float:
    """Integrated autocorrelation time τ = 1 + 2 Σ ρ_k (Geyer's initial monotone positive
    sequence of pair sums Γ_k = ρ_2k + ρ_2k+1); at least 1/n, so n/τ ≤ n."""
    rho = autocorrelation(x)
    n = rho.size
    if n < 4:
        return 1.0
    pairs = rho[: n - n % 2].reshape(-1, 2).sum(axis=1)
    stop = np.flatnonzero(pairs <= 0)
    pairs = pairs[: stop[0] if stop.size else pairs.size]
    if pairs.size == 0:
        return 1.0
    pairs = np.minimum.accumulate(pairs)
    tau = -1.0 + 2.0 * float(pairs.sum())
    return max(tau, 1.0 / n)


def effective_size(r: np.ndarray, blocks: Sequence[int] | None = None) -> float:
    """Number of independent residuals: Σ over blocks of n_b / τ_b, each at most n_b (blocks:
    lengths in order; None = the residuals are independent, m_eff = m)."""
    r = np.asarray(r, dtype=float)
    if not blocks:
        return float(r.size)
    if sum(blocks) != r.size:
        raise ValueError(f"blocks sum to {sum(blocks)}, residuals have {r.size}")
    total, start = 0.0, 0
    for b in blocks:
        seg = r[start : start + b]
        start += b
        total += min(b, b / integrated_time(seg)) if b > 0 else 0.0
    return max(total, 1.0)


@dataclass(frozen=True)
class Uncertainty:
    """Per free parameter (``names`` order): SI value, 95 % interval, Gaussian std, flags."""

    method: str
    names: tuple[str, ...]
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    std: np.ndarray  # SI, Gaussian (delta method); nan for an undetermined parameter
    unit_std: np.ndarray
    one_sided: tuple[str | None, ...]
    undetermined: tuple[bool, ...]
    n_residuals: int
    n_effective: float
    noise_std: float
    reason: str = ""
    warnings: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)

    def parameter(self, name: str) -> dict:
        """What fit.json's ``parameters.NAME`` gains: interval_95, std, one_sided (where it
        applies), undetermined (where it applies)."""
        i = self.names.index(name)
        out: dict = {
            "interval_95": [_num(self.lower[i]), _num(self.upper[i])],
            "std": _num(self.std[i]),
        }
        if self.one_sided[i]:
            out["one_sided"] = self.one_sided[i]
        if self.undetermined[i]:
            out["undetermined"] = True
        return out

    def to_dict(self) -> dict:
        d = {
            "method": self.method,
            "reason": self.reason,
            "n_residuals": int(self.n_residuals),
            "n_effective": round(float(self.n_effective), 3),
            "inflation": round(float(self.n_residuals / self.n_effective), 6),
            "noise_std": _num(self.noise_std),
            "unit_std": {n: _num(s) for n, s in zip(self.names, self.unit_std, strict=True)},
            "warnings": list(self.warnings),
        }
        d.update(self.extra)
        return d

    def replace(self, **kw) -> Uncertainty:
        from dataclasses import replace

        return replace(self, **kw)


def _num(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def laplace(
    names: Sequence[str],
    x: np.ndarray,
    J: np.ndarray,
    r: np.ndarray,
    from_unit: Callable[[np.ndarray], np.ndarray],
    *,
    blocks: Sequence[int] | None = None,
    undetermined: Sequence[str] = (),
) -> Uncertainty:
    """Laplace intervals at x (unit cube) from J (m, n), r (m,); from_unit maps (..., n) unit
    points to SI values; blocks: the residual's independent-noise blocks (see effective_size)."""
    names = tuple(names)
    x = np.asarray(x, dtype=float)
    J = np.nan_to_num(np.asarray(J, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
    r = np.asarray(r, dtype=float)
    if blocks is None:  # residuals no parameter moves (an unpaired mode's fixed cost) carry no
        live = np.any(J != 0.0, axis=1)  # information and are no noise: left out
        if live.sum() > J.shape[1]:
            J, r = J[live], r[live]
    m, n = J.shape
    s2 = float(r @ r) / max(m - n, 1)
    m_eff = effective_size(r, blocks)
    cov = np.linalg.pinv(J.T @ J) * s2 * (m / m_eff)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    und_list = [nm in undetermined or not np.any(J[:, j]) for j, nm in enumerate(names)]
    lo_u, hi_u, sides = np.empty(n), np.empty(n), []
    for j in range(n):
        side = None
        if und_list[j]:
            lo_u[j], hi_u[j] = 0.0, 1.0
        elif x[j] <= AT_BOUND:
            lo_u[j], hi_u[j], side = 0.0, x[j] + Z1 * sd[j], "lower"
        elif x[j] >= 1 - AT_BOUND:
            lo_u[j], hi_u[j], side = x[j] - Z1 * sd[j], 1.0, "upper"
        else:
            lo_u[j], hi_u[j] = x[j] - Z2 * sd[j], x[j] + Z2 * sd[j]
            if lo_u[j] <= 0.0 and hi_u[j] >= 1.0:  # spans the range: not determined
                lo_u[j], hi_u[j] = 0.0, 1.0
                und_list[j] = True
            elif lo_u[j] <= 0.0:
                side = "lower"
            elif hi_u[j] >= 1.0:
                side = "upper"
        sides.append(side)
    und = tuple(und_list)
    lo_u, hi_u = np.clip(lo_u, 0.0, 1.0), np.clip(hi_u, 0.0, 1.0)
    value = _map(from_unit, x, n)
    lower = np.array([_map(from_unit, _at(x, j, lo_u[j]), n)[j] for j in range(n)])
    upper = np.array([_map(from_unit, _at(x, j, hi_u[j]), n)[j] for j in range(n)])
    std = np.array([np.nan if und[j] else _si_std(from_unit, x, j, sd[j]) for j in range(n)])
    warns = []
    if m <= n:
        warns.append(f"{m} residuals for {n} parameters: the noise level is not estimable")
    return Uncertainty(
        "laplace", names, value, lower, upper, std, sd, tuple(sides), und, m, m_eff,
        math.sqrt(s2), warnings=tuple(warns),
    )  # fmt: skip


def from_samples(
    names: Sequence[str],
    x: np.ndarray,
    samples: np.ndarray,
    from_unit: Callable[[np.ndarray], np.ndarray],
    base: Uncertainty,
) -> Uncertainty:
    """Intervals from posterior samples (k, n) in the unit cube: 2.5/97.5 percentiles (5/100
    or 0/95 for a parameter at a bound) mapped to SI; n_residuals etc. from ``base``."""
    names = tuple(names)
    S = np.asarray(samples, dtype=float)
    n = len(names)
    phys = _map(from_unit, S, n)
    lower, upper, sides = np.empty(n), np.empty(n), []
    for j in range(n):
        col = phys[:, j]
        side = None
        if x[j] <= AT_BOUND:
            lower[j], upper[j], side = np.min(col), np.percentile(col, 95), "lower"
        elif x[j] >= 1 - AT_BOUND:
            lower[j], upper[j], side = np.percentile(col, 5), np.max(col), "upper"
        else:
            lower[j], upper[j] = np.percentile(col, [2.5, 97.5])
            su = np.percentile(S[:, j], [2.5, 97.5])
            if su[0] <= NEAR_BOUND / 10:
                side = "lower"
            elif su[1] >= 1 - NEAR_BOUND / 10:
                side = "upper"
        if side == "lower":
            lower[j] = _map(from_unit, _at(x, j, 0.0), n)[j]
        elif side == "upper":
            upper[j] = _map(from_unit, _at(x, j, 1.0), n)[j]
        sides.append(side)
    return base.replace(
        method="mcmc",
        lower=lower,
        upper=upper,
        std=phys.std(axis=0),
        unit_std=S.std(axis=0),
        one_sided=tuple(sides),
    )


def needs_sampling(
    u: Uncertainty, x: np.ndarray, correlation: np.ndarray | None = None
) -> list[str]:
    """Why the posterior may be far from Gaussian (auto's trigger for mcmc); empty if not."""
    why = []
    for j, nm in enumerate(u.names):
        if u.undetermined[j]:
            why.append(f"{nm} is not determined")
        elif x[j] <= NEAR_BOUND or x[j] >= 1 - NEAR_BOUND or u.one_sided[j]:
            why.append(f"{nm} is at or near a bound")
    if correlation is not None and len(u.names) > 1:
        c = np.nan_to_num(np.asarray(correlation, dtype=float))
        iu = np.triu_indices(len(u.names), 1)
        for a, b in zip(*iu, strict=True):
            if abs(c[a, b]) > STRONG_CORRELATION:
                why.append(f"|corr({u.names[a]}, {u.names[b]})| = {abs(c[a, b]):.3f} > 0.95")
    return why


@dataclass(frozen=True)
class ConditionShape:
    """What one objective evaluation computes for one condition (the cost model's inputs):
    model time steps, DOFs, sensors, nonlinear springs; ``simulated``: a time integration
    (False for the frf/modal metrics); ``resampled``: the signals are resampled or filtered
    from the model grid to the log's (a waveform/PSD comparison with a log)."""

    steps: int
    dofs: int
    sensors: int
    nonlinear: int = 0
    simulated: bool = True
    resampled: bool = False


#: the cost model of one evaluation (s): COST_SET + COST_DOF·n per parameter set (the model's
#: assembly, modes, discretisation and loads), plus per model step COST_STEP·(n + s) (the
#: integration and the sensors) and COST_NONLINEAR·n per nonlinear spring (the dense path), and
#: when the signals are resampled or filtered to the log's grid COST_RESAMPLE +
#: COST_RESAMPLE_SENSOR·s per model step. Fitted to the mcmc cost (CPU time) of every shipped
#: config (benchmarks/bench_uncertainty.py --auto-cost, 2 shared vCPUs: within 0.85-1.15x of
#: it on each); a count, not a clock, so the choice is the same on every machine and resume
COST_SET = 1.1e-3
COST_DOF = 4.2e-4
COST_STEP = 2.9e-9
COST_NONLINEAR = 4.9e-9
COST_RESAMPLE = 3.6e-7
COST_RESAMPLE_SENSOR = 5.8e-9
#: auto samples with mcmc when its predicted cost is at most this plus INTERVAL_SHARE of the
#: fit's (both by the cost model)
INTERVAL_BASE_S = 10.0
INTERVAL_SHARE = 0.10


def evaluation_cost_s(conditions: Sequence[ConditionShape]) -> float:
    """Predicted seconds of one objective evaluation (one parameter set), summed over the
    conditions (see COST_SET and the constants after it)."""
    total = 0.0
    for c in conditions:
        n, s = max(int(c.dofs), 1), max(int(c.sensors), 1)
        total += COST_SET + COST_DOF * n
        if c.simulated:
            per_step = COST_STEP * (n + s) + COST_NONLINEAR * int(c.nonlinear) * n
            if c.resampled:
                per_step += COST_RESAMPLE + COST_RESAMPLE_SENSOR * s
            total += int(c.steps) * per_step
    return total


def mcmc_cost_s(conditions: Sequence[ConditionShape], n_walkers: int, n_steps: int) -> float:
    """Predicted seconds of mcmc: walkers × steps evaluations."""
    return int(n_walkers) * int(n_steps) * evaluation_cost_s(conditions)


def interval_budget_s(conditions: Sequence[ConditionShape], fit_evaluations: int) -> float:
    """What auto may spend on intervals: INTERVAL_BASE_S plus INTERVAL_SHARE of the fit's
    predicted cost (its evaluations of the target)."""
    fit_s = int(fit_evaluations) * evaluation_cost_s(conditions)
    return INTERVAL_BASE_S + INTERVAL_SHARE * fit_s


def unit_covariance(u: Uncertainty, correlation: np.ndarray, cap: float = 0.25) -> np.ndarray:
    """The Laplace covariance (n, n) in the unit cube from u's standard errors and the
    Gauss-Newton correlation; an undetermined (NaN) or huge std capped at ``cap`` (the walkers'
    start for mcmc: near stationarity even along a ridge of correlated parameters)."""
    sd = np.minimum(np.nan_to_num(np.asarray(u.unit_std, dtype=float), nan=cap), cap)
    corr = np.nan_to_num(np.asarray(correlation, dtype=float), nan=0.0)
    np.fill_diagonal(corr, 1.0)
    return corr * np.outer(sd, sd) + np.diag(np.full(sd.size, 1e-12))


def discretisation_bias(dt: float, frequencies_hz: Sequence[float], f_max_hz: float) -> float:
    """Relative bias a step dt may put on a stiffness (or mass): the Newmark average-
    acceleration frequency error (ω dt)²/12 at the highest mode below f_max_hz, doubled (k ∝ ω²);
    0 when no mode is below f_max_hz."""
    f = [float(v) for v in frequencies_hz if 0 < float(v) <= f_max_hz]
    if not f or not dt > 0:
        return 0.0
    return (2 * math.pi * max(f) * dt) ** 2 / 6


def widen(u: Uncertainty, rel, bounds_lo: np.ndarray, bounds_hi: np.ndarray) -> Uncertainty:
    """Each determined parameter's interval widened by a systematic ±|rel| × |value| (rel: one
    number or one per parameter), kept within the bounds; std gains it in quadrature."""
    d = np.abs(np.broadcast_to(np.asarray(rel, dtype=float), u.value.shape)) * np.abs(u.value)
    keep = np.array(u.undetermined, dtype=bool) | ~np.isfinite(d)
    lower = np.maximum(np.where(keep, u.lower, u.lower - d), bounds_lo)
    upper = np.minimum(np.where(keep, u.upper, u.upper + d), bounds_hi)
    std = np.where(keep, u.std, np.hypot(u.std, d))
    return u.replace(lower=lower, upper=upper, std=std)


def _at(x: np.ndarray, j: int, v: float) -> np.ndarray:
    y = np.array(x, dtype=float)
    y[j] = v
    return y


def _map(from_unit, X, n) -> np.ndarray:
    return np.asarray(from_unit(np.asarray(X, dtype=float)), dtype=float).reshape(
        np.shape(X)[:-1] + (n,)
    )


def _si_std(from_unit, x: np.ndarray, j: int, sd: float, h: float = 1e-6) -> float:
    n = x.size
    a, b = max(x[j] - h, 0.0), min(x[j] + h, 1.0)
    if b <= a:
        return math.nan
    dv = (_map(from_unit, _at(x, j, b), n)[j] - _map(from_unit, _at(x, j, a), n)[j]) / (b - a)
    return float(abs(dv) * sd)


def at_least(
    u: Uncertainty,
    x: np.ndarray,
    unit_sd: np.ndarray,
    from_unit: Callable[[np.ndarray], np.ndarray],
    z: float,
) -> Uncertainty:
    """u with each determined, two-sided parameter's interval at least x ± z × unit_sd (unit
    cube, clipped to the bounds); unit_std and std take the larger of the two."""
    n = len(u.names)
    lower, upper = u.lower.copy(), u.upper.copy()
    usd, std = u.unit_std.copy(), u.std.copy()
    for j in range(n):
        sd = float(unit_sd[j])
        if u.undetermined[j] or u.one_sided[j] or not math.isfinite(sd) or sd <= usd[j]:
            continue
        lo = _map(from_unit, _at(x, j, max(x[j] - z * sd, 0.0)), n)[j]
        hi = _map(from_unit, _at(x, j, min(x[j] + z * sd, 1.0)), n)[j]
        lower[j], upper[j] = min(lower[j], lo), max(upper[j], hi)
        usd[j], std[j] = sd, _si_std(from_unit, x, j, sd)
    return u.replace(lower=lower, upper=upper, unit_std=usd, std=std)
