"""Parameter sets for a sweep's 95 % bands: draws from a calibrated run's Gaussian (its
intervals) or from its mcmc posterior."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..rundir_schema import FIT_JSON

#: parameter sets drawn from a fit for the prediction bands
DRAWS = 50


def parameter_sets(
    params: str | Path | Mapping[str, float] | None, draws: int = DRAWS, seed: int = 0
) -> tuple[dict[str, float], list[dict[str, float]], str]:
    """(calibrated values, drawn parameter sets, where from) of ``--params``: no draws unless
    it is a run directory with a fit.json (then ``draws`` sets, see :func:`draw_parameters`)."""
    if params is None:
        return {}, [], ""
    if isinstance(params, Mapping):
        return {str(k): float(v) for k, v in params.items()}, [], "mapping"
    from .commands import read_params

    path = Path(params)
    values = read_params(path)
    fit_json = path / FIT_JSON
    if not path.is_dir() or not fit_json.is_file():
        return values, [], str(path)
    try:
        fit_summary = json.loads(fit_json.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read {fit_json}: {exc}", key="--params") from None
    n = int(draws)
    if n < 0:
        raise ConfigError(f"expected a number >= 0, found {draws!r}", key="--draws")
    sets = mcmc_parameters(path, fit_summary, n, seed, values)
    if sets is not None:
        return values, sets, f"{path} (mcmc samples)"
    return values, draw_parameters(fit_summary, n, seed, values), str(path)


def mcmc_parameters(
    run_dir: Path,
    fit_summary: Mapping[str, Any],
    n: int = DRAWS,
    seed: int = 0,
    values: Mapping[str, float] | None = None,
) -> list[dict[str, float]] | None:
    """``n`` parameter sets picked (without replacement) from the posterior samples of the
    fit's MCMC (``mcmc_state.npz``: its chain after fit.json's ``uncertainty.mcmc.burn_in``,
    thinned by ``thin``; unit-cube points of the free parameters in fit.json's order); None
    when the run has no MCMC samples that match its fit.json."""
    info = (fit_summary.get("uncertainty") or {}).get("mcmc")
    npz = Path(run_dir) / "mcmc_state.npz"
    if not isinstance(info, Mapping) or not npz.is_file() or n <= 0:
        return None
    params = fit_summary.get("parameters") or {}
    free = [(k, q) for k, q in params.items() if not q.get("fixed")]
    try:
        with np.load(npz) as st:
            chain = np.asarray(st["chain"], dtype=float)
        steps = int(info.get("n_steps") or chain.shape[0])
        burn, thin = int(info.get("burn_in") or 0), max(1, int(info.get("thin") or 1))
        samples = chain[:steps][burn::thin].reshape(-1, chain.shape[-1])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None
    if samples.shape[1] != len(free) or not len(samples):
        return None
    rng = np.random.default_rng(seed)
    pick = np.sort(rng.choice(len(samples), size=min(n, len(samples)), replace=False))
    base = dict(values) if values is not None else {k: float(q["value"]) for k, q in params.items()}
    out = []
    for u in samples[pick]:
        d = dict(base)
        for (name, q), ui in zip(free, np.clip(u, 0.0, 1.0), strict=True):
            lo, hi = (float(b) for b in q["bounds"])
            if q.get("scale") == "log" and lo > 0:
                d[name] = float(math.exp(math.log(lo) + ui * (math.log(hi) - math.log(lo))))
            else:
                d[name] = float(lo + ui * (hi - lo))
        out.append(d)
    return out


def draw_parameters(
    fit_summary: Mapping[str, Any],
    n: int = DRAWS,
    seed: int = 0,
    values: Mapping[str, float] | None = None,
) -> list[dict[str, float]]:
    """``n`` parameter sets from a fit summary's Gaussian: every free parameter with a std
    (:func:`tbmcal.app.batch_tables.parameter_sigma`) drawn around its value (in log space for a
    log-scale one) with ``identifiability.correlation`` when present, clipped into its
    bounds; every other name of ``values`` (default: the summary's values) as it is."""
    from .batch_tables import parameter_sigma

    params = fit_summary.get("parameters") or {}
    ident = fit_summary.get("identifiability") or {}
    unit_std = ident.get("unit_std") or {}
    base = dict(values) if values is not None else {k: float(q["value"]) for k, q in params.items()}
    names, mu, sig, logs, bounds = [], [], [], [], []
    for name, q in params.items():
        if q.get("fixed") or n <= 0:
            continue
        sigma = parameter_sigma(q, unit_std.get(name))[2]
        if not (math.isfinite(sigma) and sigma > 0):
            continue
        v = float(q["value"])
        log = q.get("scale") == "log" and v > 0
        names.append(name)
        mu.append(math.log(v) if log else v)
        sig.append(sigma)
        logs.append(log)
        bounds.append(tuple(float(b) for b in q.get("bounds") or (-np.inf, np.inf)))
    if not names:
        return []
    k = len(names)
    corr = np.eye(k)
    order = list(ident.get("parameters") or [])
    table = ident.get("correlation")
    if order and isinstance(table, list):
        idx = {nm: i for i, nm in enumerate(order)}
        for a, na in enumerate(names):
            for b, nb in enumerate(names):
                if a != b and na in idx and nb in idx:
                    try:
                        r = float(table[idx[na]][idx[nb]])
                    except (TypeError, ValueError, IndexError):
                        r = math.nan
                    corr[a, b] = r if math.isfinite(r) else 0.0
    sd = np.asarray(sig)
    w, vec = np.linalg.eigh(0.5 * (corr + corr.T) * np.outer(sd, sd))
    factor = vec * np.sqrt(np.clip(w, 0.0, None))
    z = np.random.default_rng(seed).standard_normal((n, k))
    x = np.asarray(mu) + z @ factor.T
    out = []
    for row in x:
        d = dict(base)
        for name, xi, log, (b_lo, b_hi) in zip(names, row, logs, bounds, strict=True):
            d[name] = float(min(max(math.exp(xi) if log else float(xi), b_lo), b_hi))
        out.append(d)
    return out
