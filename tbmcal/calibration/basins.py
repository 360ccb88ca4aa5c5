"""Global confidence: the other basins a search found, and what they leave undetermined.

Laplace (and MCMC started there) intervals are local: they cannot see a second basin. But a
multi-start search visits several (``auto``: each Hooke-Jeeves start; the staged strategy: each
local run from a stand-in's candidate), and their end points are kept in the result's phases;
the modal metric's jackknife adds its block estimates (fits to the record without one block:
where the data do not tell two basins apart, the blocks fall into both).

A candidate end point c is a **rival** of the best point b when

- it lies in another basin: some free parameter differs from b by more than
  max(``MARGIN`` × sqrt(χ²_{n, 0.95}) × its local standard error, ``MIN_SEPARATION``) in the
  unit cube. Inside one quadratic basin no point of the 95 % region below lies that far (the
  region's extent along parameter j is sqrt(χ²_{n, 0.95}) σ_j), so a point both that far and
  that good is in another basin (or on a valley the local interval does not describe);
- it fits within what the noise allows: β (‖r_c‖² − ‖r_b‖²) ≤ χ²_{n, 0.95}, β = m_eff / (m s²)
  the precision of the Laplace noise model (uncertainty.laplace; s² = ‖r_b‖²/(m − n)), n the
  number of free parameters: c lies inside b's 95 % likelihood-ratio region (Wilks, "The
  large-sample distribution of the likelihood ratio for testing composite hypotheses", 1938);
- or the fit's misfit is mostly model-form error and c is as good as the model allows: for a
  waveform whose objective f_b lies above its noise floor f_0 (the verdict's), the excess
  misfit E = f_b² − f_0² is error of the model's form, not of the data. The likelihood ratio
  above assumes the model is right; here a basin slightly worse over the whole record can be
  clearly better over part of it (the 3-story's Northridge record: k1 4309 N/m over 30 s, 2230
  over its first 19 s, objectives 0.4806 and 0.4850). So c is a rival too when its extra
  misfit f_b² (‖r_c‖²/‖r_b‖² − 1) is at most ``FORM_SHARE`` (10 %) of E and the record does
  not consistently prefer b: cut into ``BLOCKS`` consecutive time blocks (all sensors
  together), the paired differences d_k = ‖r_c‖²_k − ‖r_b‖²_k have a one-sided t statistic
  d̄ / (s_d / √K) below t_{K−1, 0.95} (blocks for the dependence of the residuals: the paired
  comparison of Diebold & Mariano, "Comparing predictive accuracy", J. Bus. Econ. Stat. 13(3),
  1995), and the identified modes (the ``modal`` stand-in: the other evidence of the same
  logs) fit c at least as well as b (app.fit_intervals applies this last test). Under a right
  model (f_b at its floor) this rule never applies. Measured on the shake table: Northridge's
  k1 2129 N/m basin leaves mode 3 out of band (modal objective 0.18 against 0.042: rejected),
  Bonus's k3 5983 N/m puts it 5 % high (0.051 against 0.031: rejected), the sine record's
  k1 2215 N/m has the same modes as its best 1992 (0.0207 against 0.0223: a rival).

Two minima can also lie closer than that margin, both inside one wide local interval: the
5-mass chain without a sensor on its loaded mass has the truth and a sibling (k1 −4 %, k2
−10 %, k3 +23 %) with the same visible modes, and the jackknife's blocks fall into both. The
local interval covers both there, but the point estimate is a coin toss between them and
the Gaussian a wrong shape. A nearer candidate c (some parameter more than ``MIN_SEPARATION``
from b, none beyond the margin) is a **near rival** (:func:`near_rivals`) when, after an
optional polish on the full objective (a local search from c; the ``modal`` metric's, with no
simulation), it still lies that far from b, fits within the noise as above, and the objective
rises between them: at the midpoint β (‖r_mid‖² − max(‖r_b‖², ‖r_c‖²)) ≥ ``RIDGE``, i.e. the
likelihood dips by at least e^(−RIDGE/2) between two modes (one convex basin has no such dip:
its midpoint lies below the higher end). The parameters that move by more than MIN_SEPARATION
between them are not determined.

A search need not visit every basin. Where the logs show as many modes as there are
stiffnesses that move them, the modes' frequencies fix those stiffnesses only up to a finite
set: a spring-mass chain with known masses is determined by two spectra (its own and that of
the chain with its top fixed), not by one (Gladwell, "Inverse Problems in Vibration", 2nd ed.,
2004, ch. 4). The 3-story bench model's k1-k3 = 2215, 3288, 5363 N/m and 1989, 5370, 3656
have the same three frequencies; only the shapes tell them apart, and under model-form error
the waveform barely does. :func:`spectral_siblings` finds these isospectral points (least
squares on the frequencies from Sobol starts; cheap: an eigenproblem each, no simulation);
the staged search probes them, and their end points are candidates like any other.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2, qmc
from scipy.stats import t as student

from .uncertainty import Uncertainty

MARGIN = 1.2
MIN_SEPARATION = 0.02
#: at most this many candidates get their residuals evaluated (the lowest objectives first)
MAX_CANDIDATES = 8
LEVEL = 0.95
#: a waveform record is cut into this many time blocks for the paired comparison
BLOCKS = 8
#: a candidate within this share of the model-form misfit is not rejected by the data alone
FORM_SHARE = 0.1
#: the likelihood-ratio statistic the objective must rise by between two near minima
RIDGE = 1.0
#: the isospectral search: Sobol starts per moving parameter (rounded up to a power of 2, at
#: most SIBLING_STARTS_MAX), evaluations per start per parameter, the frequency match that
#: counts (relative)
SIBLING_STARTS, SIBLING_STARTS_MAX, SIBLING_EVALS, SIBLING_TOL = 8, 32, 20, 1e-4


@dataclass(frozen=True)
class Rival:
    """A candidate end point in another basin that fits within the noise of the best."""

    x: np.ndarray  # unit cube
    objective: float
    statistic: float  # β ΔSSR, against chi2.ppf(LEVEL, n)
    differs: tuple[str, ...]
    block_t: float | None = None  # the paired blocks' t (model-form rule), else None
    by_form: bool = False  # a rival by the model-form rule only (outside the likelihood ratio)


def end_points(phases: Sequence[Mapping[str, Any]]) -> list:
    """(x, objective) of each search phase that records its end point on the target."""
    out = []
    for p in phases:
        if "x" not in p or p.get("objective", "target") != "target":
            continue
        out.append((np.asarray(p["x"], dtype=float), float(p.get("fun", np.inf))))
    return out


def _separated(a: np.ndarray, b: np.ndarray, unit_std: np.ndarray) -> np.ndarray:
    sigmas = MARGIN * np.sqrt(chi2.ppf(LEVEL, unit_std.size))
    tol = np.maximum(sigmas * np.nan_to_num(unit_std, nan=0.0), MIN_SEPARATION)
    return np.abs(a - b) > tol


def _likelihood_scale(unc: Uncertainty) -> tuple[float, float]:
    """β, the precision of the Laplace noise model (m_eff / (m s²)), and the 95 % limit
    χ²_{n, 0.95} of β ΔSSR for the n free parameters."""
    s2 = max(float(unc.noise_std) ** 2, 1e-300)
    beta = unc.n_effective / max(unc.n_residuals, 1) / s2
    return beta, float(chi2.ppf(LEVEL, len(unc.names)))


def find_rivals(
    unc: Uncertainty,
    x_best: np.ndarray,
    r_best: np.ndarray,
    f_best: float,
    candidates: Sequence[tuple[np.ndarray, float]],
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    local_std: np.ndarray | None = None,
    blocks: Sequence[int] | None = None,
    floor: float | None = None,
) -> list[Rival]:
    """The rivals among the candidates (see the module docstring); local_std: the local
    (Laplace) standard errors in the unit cube, default unc.unit_std (an objective value of
    NaN: not known, the residuals decide); blocks: the residual vector's runs of consecutive
    samples (a waveform's: one per sensor and condition), None: no time order; floor: the
    waveform objective the noise alone leaves (the verdict's noise floor), None: not known."""
    x_best = np.asarray(x_best, dtype=float)
    sd = unc.unit_std if local_std is None else np.asarray(local_std, dtype=float)
    pool: list[tuple[np.ndarray, float]] = []
    for x, f in sorted(candidates, key=lambda c: c[1] if np.isfinite(c[1]) else np.inf):
        if np.isinf(f) or not _separated(x, x_best, sd).any():
            continue
        if any(not _separated(x, y, sd).any() for y, _ in pool):
            continue  # the same end point as one taken (two runs into one basin)
        pool.append((x, f))
        if len(pool) == MAX_CANDIDATES:
            break
    if not pool:
        return []
    beta, limit = _likelihood_scale(unc)
    ssr_best = float(r_best @ r_best)
    R = np.atleast_2d(residuals_batch(np.array([x for x, _ in pool])))
    out = []
    for (x, f), r in zip(pool, R, strict=True):
        if r.shape != r_best.shape or not np.all(np.isfinite(r)):
            continue
        stat = beta * (float(r @ r) - ssr_best)
        t = None
        if blocks and floor is not None and f_best > floor:  # the model-form rule
            excess = f_best**2 - floor**2
            if f_best**2 * (float(r @ r) / max(ssr_best, 1e-300) - 1.0) <= FORM_SHARE * excess:
                t = block_t(r, r_best, blocks)
        by_form = stat > limit and t is not None and t < float(student.ppf(LEVEL, BLOCKS - 1))
        if stat <= limit or by_form:
            names = tuple(nm for nm, d in zip(unc.names, _separated(x, x_best, sd),
                                               strict=True) if d)  # fmt: skip
            f_c = f if np.isfinite(f) else f_best * float(np.sqrt((r @ r) / max(ssr_best, 1e-300)))
            out.append(Rival(x, f_c, stat, names, t, by_form))
    return out


def near_rivals(
    unc: Uncertainty,
    x_best: np.ndarray,
    r_best: np.ndarray,
    f_best: float,
    candidates: Sequence[tuple[np.ndarray, float]],
    residuals_batch: Callable[[np.ndarray], np.ndarray],
    local_std: np.ndarray | None = None,
    polish: Callable[[np.ndarray], np.ndarray] | None = None,
) -> list[Rival]:
    """The near rivals among the candidates (see the module docstring): minima nearer to the
    best than find_rivals' margin with a ridge between; polish: a local search on the full
    objective from a candidate (unit cube to unit cube), None: the candidates as they are."""
    x_best = np.asarray(x_best, dtype=float)
    sd = unc.unit_std if local_std is None else np.asarray(local_std, dtype=float)

    def near(x: np.ndarray, y: np.ndarray) -> bool:
        return bool(np.max(np.abs(x - y)) <= MIN_SEPARATION)

    pool: list[np.ndarray] = []
    for x, _ in sorted(candidates, key=lambda c: c[1] if np.isfinite(c[1]) else np.inf):
        x = np.asarray(x, dtype=float)
        if near(x, x_best) or _separated(x, x_best, sd).any():
            continue
        if polish is not None:
            x = np.clip(np.asarray(polish(x), dtype=float), 0.0, 1.0)
            if near(x, x_best) or _separated(x, x_best, sd).any():
                continue  # back into the best's basin, or a far basin (find_rivals' own)
        if any(near(x, y) for y in pool):
            continue
        pool.append(x)
        if len(pool) == MAX_CANDIDATES:
            break
    if not pool:
        return []
    P = np.array(pool)
    R = np.atleast_2d(residuals_batch(np.vstack([P, 0.5 * (P + x_best)])))
    beta, limit = _likelihood_scale(unc)
    ssr_best = float(r_best @ r_best)
    out = []
    for x, r, r_mid in zip(P, R[: len(P)], R[len(P) :], strict=True):
        if r.shape != r_best.shape or not (np.all(np.isfinite(r)) and np.all(np.isfinite(r_mid))):
            continue
        ssr = float(r @ r)
        stat = beta * (ssr - ssr_best)
        ridge = beta * (float(r_mid @ r_mid) - max(ssr, ssr_best))
        if stat <= limit and ridge >= RIDGE:
            names = tuple(nm for nm, d in zip(unc.names, np.abs(x - x_best), strict=True)
                          if d > MIN_SEPARATION)  # fmt: skip
            f_c = f_best * float(np.sqrt(ssr / max(ssr_best, 1e-300)))
            out.append(Rival(x, f_c, stat, names))
    return out


def spectral_siblings(
    freqs: Callable[[np.ndarray], np.ndarray],
    x_best: np.ndarray,
    movable: Sequence[int],
    seed: int = 0,
) -> list[np.ndarray]:
    """Other points of the unit cube whose model has the best point's frequencies: ``freqs``
    maps a point to the compared natural frequencies (Hz); only the parameters ``movable``
    (indices) vary, the rest keep x_best's values. Points within MIN_SEPARATION of x_best or
    of one another are left out."""
    x_best = np.asarray(x_best, dtype=float)
    idx = np.asarray(movable, dtype=int)
    f0 = np.asarray(freqs(x_best), dtype=float)
    if idx.size == 0 or not np.all(np.isfinite(f0)) or np.any(f0 <= 0):
        return []

    def point(z: np.ndarray) -> np.ndarray:
        x = x_best.copy()
        x[idx] = z
        return x

    def mismatch(z: np.ndarray) -> np.ndarray:
        f = np.asarray(freqs(point(z)), dtype=float)
        return np.where(np.isfinite(f), f / f0 - 1.0, 1.0)

    n_starts = min(SIBLING_STARTS * idx.size, SIBLING_STARTS_MAX)
    starts = qmc.Sobol(idx.size, scramble=True, seed=seed).random_base2(
        int(np.ceil(np.log2(n_starts)))
    )
    out: list[np.ndarray] = []
    for z0 in starts:
        r = least_squares(mismatch, z0, bounds=(0.0, 1.0), max_nfev=SIBLING_EVALS * idx.size)
        if np.max(np.abs(r.fun)) > SIBLING_TOL:
            continue
        x = point(np.clip(r.x, 0.0, 1.0))
        if all(np.max(np.abs(x - y)) > MIN_SEPARATION for y in [x_best, *out]):
            out.append(x)
    return out


def block_t(r_c: np.ndarray, r_b: np.ndarray, blocks: Sequence[int]) -> float:
    """The one-sided t statistic of the paired differences ‖r_c‖²_k − ‖r_b‖²_k over BLOCKS
    consecutive time blocks (each run of ``blocks`` cut alike, the runs summed): large where b
    fits better throughout, small where part of the record prefers c."""
    d = np.zeros(BLOCKS)
    i = 0
    for m in blocks:
        edges = (np.arange(BLOCKS + 1) * m) // BLOCKS
        sq = r_c[i : i + m] ** 2 - r_b[i : i + m] ** 2
        d += np.array([sq[a:b].sum() for a, b in zip(edges[:-1], edges[1:], strict=True)])
        i += m
    mean, sd = float(np.mean(d)), float(np.std(d, ddof=1))
    if sd <= 1e-12 * max(abs(mean), 1e-300):
        return np.inf if mean > 0 else -np.inf
    return mean / (sd / np.sqrt(BLOCKS))


def cover(
    unc: Uncertainty,
    points: Sequence[np.ndarray],
    from_unit: Callable[[np.ndarray], np.ndarray],
    names: Sequence[Sequence[str]],
    *,
    undetermined: bool,
) -> Uncertainty:
    """unc with each listed parameter's interval widened to cover its value at the matching
    point (unit cube); undetermined: flag those parameters as not determined (std NaN)."""
    lower, upper, std = unc.lower.copy(), unc.upper.copy(), unc.std.copy()
    und = list(unc.undetermined)
    for x, which in zip(points, names, strict=True):
        v = np.asarray(from_unit(np.asarray(x, dtype=float)), dtype=float).reshape(-1)
        for nm in which:
            j = unc.names.index(nm)
            lower[j], upper[j] = min(lower[j], v[j]), max(upper[j], v[j])
            if undetermined:
                und[j], std[j] = True, np.nan
    return unc.replace(lower=lower, upper=upper, std=std, undetermined=tuple(und))


def rival_reasons(
    rivals: Sequence[Rival],
    names: Sequence[str],
    from_unit: Callable[[np.ndarray], np.ndarray],
    x_best: np.ndarray,
    f_best: float,
) -> list[str]:
    """The verdict's reason for each rival: the parameters it moves, best vs rival."""
    vb = np.asarray(from_unit(np.asarray(x_best, dtype=float)), dtype=float).reshape(-1)
    out = []
    for rv in rivals:
        v = np.asarray(from_unit(rv.x), dtype=float).reshape(-1)
        diffs = ", ".join(
            f"{nm} {v[names.index(nm)]:.4g} against {vb[names.index(nm)]:.4g}" for nm in rv.differs
        )
        out.append(
            f"another basin fits as well (objective {rv.objective:.4g} against {f_best:.4g}, "
            f"within what the noise allows): {diffs}; {', '.join(rv.differs)} "
            f"{'is' if len(rv.differs) == 1 else 'are'} not determined by these data"
        )
    return out


def model_form_gap(unc: Uncertainty, x_best: np.ndarray, x_modal: np.ndarray) -> tuple[str, ...]:
    """The determined parameters whose estimate on the identified modes alone (x_modal) lies
    outside their local interval around x_best: their model-form error shows."""
    out = []
    for j, nm in enumerate(unc.names):
        if unc.undetermined[j]:
            continue
        half = 1.96 * float(np.nan_to_num(unc.unit_std[j], nan=0.0))
        if abs(float(x_modal[j]) - float(x_best[j])) > max(half, 1e-9):
            out.append(nm)
    return tuple(out)
