"""Coverage of the 95 % intervals, measured on logs from an independent exact generator.

Chain logs (tests/chain_logs.py: the exact first-order-hold discretisation of the continuous
model, 5 % sensor noise) of the three truths with varying seeds; each fit starts ~5 % off the
truth (least squares, 60 evaluations) on a 5 s segment to keep the test short. The intervals
must contain the truth in ≥ 85 % of parameter draws with half-widths under 5 % where the
parameter is determined, at the default step and at a coarse step (dt = 1e-3 s) with the
default exact integrator (no step error) and with Newmark (a bias of ~0.5–1.4 %: the intervals
include the bias measured by a rerun at dt/2, and fit.json warns).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from chain_logs import TRUTHS, chain_config, write_chain_log

from tbmcal.app.fitting import fit
from tbmcal.config.schema import config_from_dict

pytestmark = pytest.mark.slow

LS = {"name": "least-squares", "max_evals": 60}


def _fit(tmp_path, truth, seed, *, dt=2.5e-4, start=None, integrator=None, **kw):
    log = write_chain_log(tmp_path / f"chain_{seed}.csv", truth, seed=seed, duration_s=7.5)
    if start is None:
        rng = np.random.default_rng(seed)
        start = tuple(float(k * (1 + 0.05 * rng.choice([-1, 1]))) for k in truth)
    cfg = chain_config(log, seed=seed, start=start, dt=dt, optimizer=LS, **kw)
    cfg["measurement"]["segment"] = {"start_s": 2.0, "duration_s": 5.0}
    if integrator:
        cfg["model"]["integrator"] = integrator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit(config_from_dict(cfg, base_dir=tmp_path), out=tmp_path / f"run_{seed}",
                   progress=False)  # fmt: skip


def _coverage(tmp_path, n_logs, dt, integrator=None):
    hits, draws, half = 0, 0, []
    for s in range(n_logs):
        truth = TRUTHS[s % 3]
        r = _fit(tmp_path, truth, 100 + s, dt=dt, integrator=integrator)
        for i, k in enumerate(truth):
            p = r.summary["parameters"][f"k{i + 1}"]
            lo, hi = p["interval_95"]
            draws += 1
            hits += int(lo <= k <= hi)
            if p["determined"]:
                half.append((hi - lo) / 2 / p["value"])
                assert half[-1] < 0.05, (s, i, p)
        assert r.summary["uncertainty"]["method"] == "laplace"
    return hits, draws, float(np.median(half)), r


def test_coverage_default_step(tmp_path):
    hits, draws, median, r = _coverage(tmp_path, 20, 2.5e-4)
    print(f"dt 2.5e-4: {hits}/{draws} covered, median half-width {100 * median:.3f} %")
    assert hits >= 0.85 * draws, (hits, draws)
    u = json.loads((r.run_dir / "fit.json").read_text())["uncertainty"]
    assert u["n_effective"] <= u["n_residuals"] and u["noise_std"] > 0
    assert not any("model.dt" in w for w in u["warnings"])
    assert "interval_95" in (r.run_dir / "calibrated.yaml").read_text()
    assert "95 % interval" in (r.run_dir / "errors.md").read_text()


def test_coverage_coarse_step_exact(tmp_path):
    """dt = 1e-3 s with the default exact integrator: no step error, so no bias to add; the
    intervals still cover."""
    hits, draws, median, r = _coverage(tmp_path, 8, 1e-3)
    print(f"dt 1e-3 exact: {hits}/{draws} covered, median half-width {100 * median:.3f} %")
    assert hits >= 0.85 * draws, (hits, draws)
    u = r.summary["uncertainty"]
    assert u["discretisation"] == {"dt": 1e-3, "integrator": "exact", "bias_pct": None}
    assert not any("model.dt" in w for w in u["warnings"])


def test_coverage_coarse_step_newmark(tmp_path):
    """dt = 1e-3 s with Newmark biases the stiffnesses ~1 %: the intervals still cover, and
    say why."""
    hits, draws, median, r = _coverage(tmp_path, 8, 1e-3, integrator="newmark")
    print(f"dt 1e-3 newmark: {hits}/{draws} covered, median half-width {100 * median:.3f} %")
    assert hits >= 0.85 * draws, (hits, draws)
    u = r.summary["uncertainty"]
    assert any("model.dt = 0.001" in w for w in u["warnings"]), u["warnings"]
    assert max(abs(b) for b in u["discretisation"]["bias_pct"].values()) > 0.3


def test_parameter_at_bound_is_one_sided(tmp_path):
    """k1 = 3e9 bounded to 5e8..1.5e9: the fit ends at the upper bound; its interval reaches
    that bound and fit.json says one-sided."""
    truth = TRUTHS[0]
    start = (1.5e9, truth[1] * 1.05, truth[2] * 0.95, truth[3] * 1.05)
    r = _fit(tmp_path, truth, 1, start=start, bounds={"k1": (5e8, 1.5e9)})
    k1 = r.summary["parameters"]["k1"]
    assert k1["one_sided"] == "upper", k1
    assert k1["interval_95"][1] == 1.5e9 and k1["interval_95"][0] < k1["value"]
    assert k1["value"] > 1.4e9
    assert "one_sided" not in r.summary["parameters"]["k4"]
    assert "k1" in r.summary["uncertainty"]["reason"]


def test_mcmc_method(tmp_path):
    """method mcmc: intervals from the posterior samples, the chain's diagnostics in fit.json,
    the checkpoint in the run directory (a short chain on a 1 s segment: plumbing only)."""
    truth = TRUTHS[1]
    log = write_chain_log(tmp_path / "chain.csv", truth, seed=3, duration_s=3.5)
    cfg = chain_config(log, seed=3, start=tuple(1.03 * k for k in truth), optimizer=LS)
    cfg["measurement"]["segment"] = {"start_s": 2.0, "duration_s": 1.0}
    cfg["calibrate"]["uncertainty"] = {"method": "mcmc", "n_steps": 100}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = fit(config_from_dict(cfg, base_dir=tmp_path), out=tmp_path / "run", progress=False)
    u = r.summary["uncertainty"]
    assert u["method"] == "mcmc" and u["reason"] == "configured"
    assert u["mcmc"]["n_steps"] == 100 and len(u["mcmc"]["rhat"]) == 4
    assert (r.run_dir / "mcmc_state.npz").is_file()
    for name, p in r.summary["parameters"].items():
        lo, hi = p["interval_95"]
        assert lo < hi and p["bounds"][0] <= lo and hi <= p["bounds"][1], name
