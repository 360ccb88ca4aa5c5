"""Posterior sampling in the optimizer's unit cube: emcee's affine-invariant ensemble.

``sample(log_prob_batch, x0)`` runs an :class:`emcee.EnsembleSampler` with ``vectorize=True``,
so every proposal of the ensemble (half the walkers at a time) is one call of
``log_prob_batch`` — one call of tbmcal's batch kernel. The unit cube [0, 1]^n is the prior's
support: a proposal outside it gets −inf here, without calling ``log_prob_batch``.

The run is resumable: a checkpoint (npz) holds the chain so far, its log-probabilities, the
acceptance counts, the sampler's random state and the settings. It is written atomically every
``CHECKPOINT_EVERY`` steps and at the end; ``sample`` called again with the same settings and
the same checkpoint continues from it, and the chain is identical to an uninterrupted run's
(the steps are always taken in blocks of ``CHECKPOINT_EVERY``, and each block starts from the
stored walker positions, log-probabilities and random state).

Checkpoint keys: ``chain`` (steps, walkers, n), ``log_prob`` (steps, walkers), ``accepted``
(walkers,), ``step``, ``rng_keys``/``rng_pos``/``rng_has_gauss``/``rng_gauss`` (the MT19937
state), and the settings ``n_walkers``, ``n_dim``, ``seed`` (−1: none), ``x0``, ``init_scale``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tbmcal._io import atomic_write_bytes

CHECKPOINT_EVERY = 50
CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class Posterior:
    """The sampler's result; ``samples`` are unit-cube points after burn-in, thinned."""

    samples: np.ndarray  # (k, n)
    acceptance: float  # mean acceptance fraction over walkers
    autocorr_time: np.ndarray  # (n,) integrated autocorrelation time in steps, NaN: not estimable
    rhat: np.ndarray  # (n,) split-R-hat over walkers
    n_effective: int  # walkers × steps after burn-in / max τ (0 when τ is not estimable)
    n_steps: int
    n_walkers: int
    burn_in: int
    thin: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (NaN → None); the samples themselves stay in the checkpoint."""

        def _list(a: np.ndarray) -> list[float | None]:
            return [float(v) if np.isfinite(v) else None for v in np.asarray(a, dtype=float)]

        return {
            "acceptance": float(self.acceptance),
            "autocorr_time": _list(self.autocorr_time),
            "rhat": _list(self.rhat),
            "n_effective": int(self.n_effective),
            "n_steps": int(self.n_steps),
            "n_walkers": int(self.n_walkers),
            "burn_in": int(self.burn_in),
            "thin": int(self.thin),
            "n_samples": int(self.samples.shape[0]),
        }


def default_walkers(n_dim: int) -> int:
    """max(2n + 2, 16), rounded up to an even number."""
    k = max(2 * n_dim + 2, 16)
    return k + (k % 2)


def split_rhat(chain: np.ndarray) -> np.ndarray:
    """Split-R-hat per parameter of ``chain`` (steps, walkers, n).

    Each walker's chain is split into halves, giving m = 2·walkers sequences of length L; with
    W the mean within-sequence variance and B = L·var(sequence means),
    var⁺ = (L − 1)/L · W + B/L and R̂ = sqrt(var⁺ / W). Gelman, Carlin, Stern, Dunson, Vehtari,
    Rubin, *Bayesian Data Analysis*, 3rd ed. (2013), §11.4, eqs. (11.2)–(11.4).
    """
    c = np.asarray(chain, dtype=float)
    steps, _, n = c.shape
    half = steps // 2
    if half < 2:
        return np.full(n, np.nan)
    seqs = np.concatenate([c[:half], c[steps - half :]], axis=1)  # (L, 2·walkers, n)
    L = half
    means = seqs.mean(axis=0)
    w = seqs.var(axis=0, ddof=1).mean(axis=0)
    b = L * means.var(axis=0, ddof=1)
    var_plus = (L - 1) / L * w + b / L
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(var_plus / w)
    return np.where(w > 0, r, np.nan)


def autocorr_time(chain: np.ndarray) -> np.ndarray:
    """Integrated autocorrelation time per parameter (steps), NaN where it cannot be estimated
    (emcee's estimator: walker-averaged autocorrelation, Sokal's automatic window)."""
    from emcee.autocorr import integrated_time

    c = np.asarray(chain, dtype=float)
    if c.shape[0] < 4:
        return np.full(c.shape[2], np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.asarray(integrated_time(c, c=5, tol=0, quiet=True), dtype=float)
    return np.where(np.isfinite(tau) & (tau > 0), tau, np.nan)


def burn_and_thin(tau: np.ndarray, n_steps: int) -> tuple[int, int]:
    """Burn-in max(2·max τ, n/4) (at most n/2) and thin ≈ min τ / 2 (at least 1)."""
    finite = tau[np.isfinite(tau)]
    burn = n_steps // 4
    thin = 1
    if finite.size:
        burn = max(burn, math.ceil(2 * float(finite.max())))
        thin = max(1, int(0.5 * float(finite.min())))
    return min(burn, n_steps // 2), thin


def _guarded(fn: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """``fn`` on the points inside the unit cube only; −inf elsewhere and for NaN results."""

    def lp(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.full(x.shape[0], -np.inf)
        inside = np.all((x >= 0.0) & (x <= 1.0), axis=1)
        if inside.any():
            v = np.asarray(fn(x[inside]), dtype=float).reshape(-1)
            if v.shape[0] != int(inside.sum()):
                raise ValueError(
                    f"log_prob_batch returned {v.shape[0]} values for {int(inside.sum())} points"
                )
            out[inside] = np.where(np.isnan(v), -np.inf, v)
        return out

    return lp


def _initial(x0: np.ndarray, scale: np.ndarray, k: int, rng: np.random.RandomState) -> np.ndarray:
    """k points drawn around x0 (scale: std per dimension (n,), or a covariance (n, n)), folded
    back into the cube at a bound (reflected, then clipped) so that walkers started at a bound
    stay distinct."""
    z = rng.standard_normal((k, x0.size))
    if scale.ndim == 2:  # N(x0, Σ): Σ = V diag(w) Vᵀ, x = x0 + V sqrt(w) z (Σ may be singular)
        w, v = np.linalg.eigh(0.5 * (scale + scale.T))
        p = x0[None, :] + (z * np.sqrt(np.clip(w, 0.0, None))) @ v.T
    else:
        p = x0[None, :] + scale[None, :] * z
    p = np.abs(p)
    p = 1.0 - np.abs(1.0 - p)
    return np.clip(p, 0.0, 1.0)


def _settings(n_walkers: int, x0: np.ndarray, seed: int | None, scale: np.ndarray) -> dict:
    return {
        "version": np.int64(CHECKPOINT_VERSION),
        "n_walkers": np.int64(n_walkers),
        "n_dim": np.int64(x0.size),
        "seed": np.int64(-1 if seed is None else seed),
        "x0": x0,
        "init_scale": scale,
    }


def _same_settings(stored: Any, settings: dict) -> bool:
    for key, value in settings.items():
        if key not in stored.files:
            return False
        s = np.asarray(stored[key])
        if s.shape != np.shape(value) or not np.array_equal(s, value):
            return False
    return True


def _save(path: Path, settings: dict, chain, log_prob, accepted, step: int, rstate) -> None:
    name, keys, pos, has_gauss, gauss = rstate
    if name != "MT19937":  # pragma: no cover - numpy's RandomState is always MT19937
        raise ValueError(f"unexpected random state {name}")
    buf = io.BytesIO()
    np.savez(
        buf,
        chain=chain,
        log_prob=log_prob,
        accepted=accepted,
        step=np.int64(step),
        rng_keys=np.asarray(keys, dtype=np.uint32),
        rng_pos=np.int64(pos),
        rng_has_gauss=np.int64(has_gauss),
        rng_gauss=np.float64(gauss),
        **settings,
    )
    atomic_write_bytes(path, buf.getvalue())


def sample(
    log_prob_batch: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    *,
    n_walkers: int | None = None,
    n_steps: int = 2000,
    seed: int | None = None,
    checkpoint: str | Path | None = None,
    init_scale: float | np.ndarray = 1e-3,
    progress: Callable[[int, int], None] | None = None,
) -> Posterior:
    """Sample the posterior whose log density ``log_prob_batch`` gives for (k, n) unit-cube
    points (returns (k,); −inf: impossible), the walkers starting around ``x0``: a ball of
    ``init_scale`` (std, scalar or per dimension) or drawn from N(x0, init_scale) when it is a
    covariance (n, n), e.g. the Laplace approximation's, so that they start near stationarity.

    ``n_walkers`` defaults to :func:`default_walkers`; ``seed`` makes the run deterministic;
    ``checkpoint`` (npz) makes it resumable (see the module docstring); ``progress(step,
    n_steps)`` is called after every block of steps.
    """
    import emcee

    x0 = np.clip(np.asarray(x0, dtype=float).reshape(-1), 0.0, 1.0)
    n = x0.size
    if n < 1:
        raise ValueError("x0 must have at least one dimension")
    k = default_walkers(n) if n_walkers is None else int(n_walkers)
    if k < 2 * n or k % 2:
        raise ValueError(f"n_walkers must be even and at least 2·n = {2 * n}, got {k}")
    if n_steps < 1:
        raise ValueError(f"n_steps must be positive, got {n_steps}")
    scale = np.asarray(init_scale, dtype=float)
    if scale.ndim == 2:
        if scale.shape != (n, n) or not np.all(np.isfinite(scale)) or np.trace(scale) <= 0:
            raise ValueError(f"an init_scale covariance must be a finite ({n}, {n}) matrix")
    else:
        scale = np.broadcast_to(scale, (n,)).copy()
        if np.any(~np.isfinite(scale)) or np.any(scale <= 0):
            raise ValueError("init_scale must be positive and finite")
    settings = _settings(k, x0, seed, scale)
    path = None if checkpoint is None else Path(checkpoint)
    lp = _guarded(log_prob_batch)

    rng = np.random.RandomState(seed)
    chain = np.empty((0, k, n))
    logp = np.empty((0, k))
    accepted = np.zeros(k, dtype=np.int64)
    step = 0
    coords: np.ndarray | None = None
    cur_lp: np.ndarray | None = None
    rstate: Any = None
    if path is not None and path.exists():
        with np.load(path) as st:
            if not _same_settings(st, settings):
                raise ValueError(
                    f"checkpoint {path} was written with other settings (walkers, x0, seed, "
                    "init_scale); remove it or pass another path"
                )
            chain, logp = st["chain"].astype(float), st["log_prob"].astype(float)
            accepted = st["accepted"].astype(np.int64)
            step = int(st["step"])
            rstate = (
                "MT19937",
                st["rng_keys"].astype(np.uint32),
                int(st["rng_pos"]),
                int(st["rng_has_gauss"]),
                float(st["rng_gauss"]),
            )
        if step > 0:
            coords, cur_lp = chain[step - 1].copy(), logp[step - 1].copy()
    if coords is None:
        coords = _initial(x0, scale, k, rng)
        cur_lp = lp(coords)
        rstate = rng.get_state()
        step = 0

    sampler = emcee.EnsembleSampler(k, n, lp, vectorize=True)
    target = n_steps
    while step < target:
        block = min(CHECKPOINT_EVERY - step % CHECKPOINT_EVERY, target - step)
        state = emcee.State(coords, log_prob=cur_lp, random_state=rstate)
        new_c = np.empty((block, k, n))
        new_lp = np.empty((block, k))
        prev = coords
        for i, s in enumerate(
            sampler.sample(state, iterations=block, store=False, skip_initial_state_check=True)
        ):
            new_c[i], new_lp[i] = s.coords, s.log_prob
            accepted += np.any(s.coords != prev, axis=1)
            prev = s.coords.copy()
        rstate = sampler.random_state
        coords, cur_lp = new_c[-1].copy(), new_lp[-1].copy()
        chain = np.concatenate([chain[:step], new_c])
        logp = np.concatenate([logp[:step], new_lp])
        step += block
        if path is not None and (step % CHECKPOINT_EVERY == 0 or step == target):
            _save(path, settings, chain, logp, accepted, step, rstate)
        if progress is not None:
            progress(step, target)

    return summarize(chain[:n_steps], accepted if step == n_steps else None)


def summarize(chain: np.ndarray, accepted: np.ndarray | None = None) -> Posterior:
    """The Posterior of a stored ``chain`` (steps, walkers, n); acceptance from ``accepted``
    (per-walker counts) or, when None, from the steps where a walker moved."""
    chain = np.asarray(chain, dtype=float)
    steps, k, _ = chain.shape
    if accepted is None:
        moved = np.any(chain[1:] != chain[:-1], axis=2).sum(axis=0) if steps > 1 else 0
        acceptance = float(np.mean(moved) / max(steps - 1, 1))
    else:
        acceptance = float(np.mean(accepted) / steps)
    tau = autocorr_time(chain)
    burn, thin = burn_and_thin(tau, steps)
    kept = chain[burn:]
    finite = tau[np.isfinite(tau)]
    n_eff = int(kept.shape[0] * k / float(finite.max())) if finite.size == tau.size else 0
    return Posterior(
        samples=kept[::thin].reshape(-1, chain.shape[2]),
        acceptance=acceptance,
        autocorr_time=tau,
        rhat=split_rhat(kept),
        n_effective=n_eff,
        n_steps=int(steps),
        n_walkers=int(k),
        burn_in=int(burn),
        thin=int(thin),
    )
