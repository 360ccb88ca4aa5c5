"""Benchmark of the uncertainty methods' cost against the fit they follow (issue 13).

``python benchmarks/bench_uncertainty.py --json`` prints one JSON object on stdout (progress
goes to stderr). On configs/synthetic_recovery.yaml (four stiffnesses, waveform metric):

- fit: wall time of ``tbmcal.app.fitting.fit(config, out=tmpdir, progress=False)`` (after a
  warm-up evaluation that compiles the kernels; its time is reported separately). The fit
  itself runs the config's ``calibrate.uncertainty`` (fit.json's method is reported).
- laplace: at the fit's optimum, ``tbmcal.calibration.identifiability.jacobian`` (2n residual
  vectors in one batch) plus the Laplace covariance with its effective-sample-size pass
  (``tbmcal.calibration.uncertainty.laplace``, one block per sensor); goal ≤ 10 % of the fit.
- mcmc: ``tbmcal.calibration.mcmc.sample`` over the objective's residuals at the optimum,
  log p(u) = −0.5·Σr²/s² in the unit cube (bounds as the prior), s² the residual variance
  ‖r‖²/(m − n) inflated by m / m_eff (the same noise model as laplace), the fit's default
  walkers (max(2n + 2, 16)) × 1000 steps or until ``--budget-s`` (60 s), whichever comes
  first: wall time, effective samples per second, acceptance, max split-R-hat; goal ≤ 60 s for
  four parameters. The walkers start from the Laplace Gaussian (its covariance, with the
  Gauss-Newton correlation) around the optimum, as a fit's mcmc does.

Auto's cost model (``--auto-cost``; key ``auto_cost``): on every shipped config
(configs/*.yaml), the cost of mcmc that ``calibrate.uncertainty: auto`` predicts
(tbmcal.calibration.uncertainty.mcmc_cost_s, the fit's default walkers × 1000 steps) against
the measured: ``tbmcal.calibration.mcmc.sample`` over the objective's residuals for
``--probe-steps`` steps from the middle of the bounds (the fastest of ``--repeats`` runs),
scaled to 1000 steps; measured as the process's CPU time (``measured_s``: what one core
spends; the wall time, ``wall_s``, also reported, grows with whatever else the shared machine
runs). A config that calibrates nothing (a simulation example) gets RMS targets
(their values do not change the cost) and its first four stiffnesses calibrated within
×0.5..×2. Goal: predicted/measured within 0.5..2 on every config.

Usage: python benchmarks/bench_uncertainty.py [--json] [--walkers K] [--steps N] [--budget-s S]
       [--auto-cost [--probe-steps N] [--repeats R]]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "synthetic_recovery.yaml"


class _OverBudget(Exception):
    pass


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _num(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else round(float(v), 6)


def run(walkers: int | None, steps: int, budget_s: float) -> dict:
    from tbmcal.app.fit_problem import build_problem
    from tbmcal.app.fitting import fit
    from tbmcal.calibration import mcmc
    from tbmcal.calibration import uncertainty as uq
    from tbmcal.calibration.identifiability import analyse, jacobian
    from tbmcal.config.schema import load_config

    cfg = load_config(CONFIG)
    problem = build_problem(cfg)
    space, obj = problem.space, problem.objective

    def residuals_batch(X: np.ndarray) -> np.ndarray:
        return obj.batch_fn([space.targets(x) for x in np.atleast_2d(X)])[1]

    t = time.perf_counter()
    residuals_batch(space.x0()[None, :])
    warmup = time.perf_counter() - t
    _log(f"warm-up (compile) {warmup:.1f} s; fitting {CONFIG.name} ...")

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        out = fit(CONFIG, out=Path(tmp) / "run", progress=False)
        fit_s = time.perf_counter() - t
        x = space.to_unit({k: out.parameters[k].value for k in space.free_names})
        fit_method = (out.summary.get("uncertainty") or {}).get("method")
    _log(f"fit {fit_s:.1f} s (its uncertainty: {fit_method}); laplace ...")

    blocks = [c.measured.shape[1] for c in obj.conditions for _ in c.sensors]
    t = time.perf_counter()
    r = residuals_batch(x[None, :])[0]
    J = jacobian(residuals_batch, x)
    lap = uq.laplace(space.free_names, x, J, r, space.from_unit, blocks=blocks)
    laplace_s = time.perf_counter() - t
    m, n = J.shape
    s2 = float(r @ r) / max(m - n, 1) * m / lap.n_effective
    _log(f"laplace {laplace_s:.2f} s; mcmc ...")

    def log_prob_batch(U: np.ndarray) -> np.ndarray:
        R = residuals_batch(U)
        return -0.5 * np.sum(R**2, axis=1) / s2

    def stop(step: int, total: int) -> None:
        # stop before a block of steps that would end past the budget (blocks of equal cost)
        elapsed = time.perf_counter() - t
        if step < total and elapsed * (step + mcmc.CHECKPOINT_EVERY) / step > budget_s:
            raise _OverBudget

    # the walkers start from the Laplace Gaussian around the optimum, as a fit's mcmc does
    scale = uq.unit_covariance(lap, analyse(space.free_names, x, J, r).correlation)
    walkers = walkers or mcmc.default_walkers(n)

    with tempfile.TemporaryDirectory() as tmp:
        ck = Path(tmp) / "mcmc_state.npz"
        t = time.perf_counter()
        stopped_by = "steps"
        try:
            post = mcmc.sample(log_prob_batch, x, n_walkers=walkers, n_steps=steps, seed=1,
                               checkpoint=ck, init_scale=scale, progress=stop)  # fmt: skip
        except _OverBudget:
            stopped_by = "budget"
            with np.load(ck) as st:
                post = mcmc.summarize(st["chain"], st["accepted"])
        mcmc_s = time.perf_counter() - t
    rhat = post.rhat[np.isfinite(post.rhat)]
    res = {
        "config": str(CONFIG.relative_to(ROOT)),
        "parameters": space.free_names,
        "n_residuals": int(m),
        "n_effective_residuals": _num(lap.n_effective),
        "warmup_s": _num(warmup),
        "fit_s": _num(fit_s),
        "fit_uncertainty_method": fit_method,
        "laplace_s": _num(laplace_s),
        "laplace_fraction_of_fit": _num(laplace_s / fit_s),
        "mcmc": {
            "s": _num(mcmc_s),
            "walkers": post.n_walkers,
            "steps": post.n_steps,
            "stopped_by": stopped_by,
            "evaluations": post.n_walkers * post.n_steps,
            "ms_per_evaluation": _num(1e3 * mcmc_s / (post.n_walkers * post.n_steps)),
            "n_effective": post.n_effective,
            "effective_samples_per_s": _num(post.n_effective / mcmc_s),
            "acceptance": _num(post.acceptance),
            "max_rhat": _num(float(rhat.max())) if rhat.size else None,
            "max_autocorr_time": _num(float(np.nanmax(post.autocorr_time)))
            if np.isfinite(post.autocorr_time).any()
            else None,
            "burn_in": post.burn_in,
            "thin": post.thin,
        },
        "goals": {
            "laplace_le_10pct_of_fit": bool(laplace_s <= 0.10 * fit_s),
            "mcmc_le_60s": bool(mcmc_s <= 60.0 and stopped_by == "steps"),
        },
    }
    return res


def calibratable(path: Path):
    """The config at ``path``; one that calibrates nothing: RMS targets, its first four
    stiffnesses (the template's k_adl1.. or the springs') calibrated within x0.5..x2."""
    import copy

    from tbmcal.config.schema import Config, load_config

    cfg = load_config(path)
    if "calibrate" in cfg.data:
        return cfg
    d = copy.deepcopy(dict(cfg.data))
    params = d["model"].get("parameters") or {}
    names = [n for n in ("k_adl1", "k_hdl1", "k_al1l2", "k_hl1l2") if n in params]
    if not names:
        params = {sp["name"]: sp["k"] for sp in d["model"]["springs"] if "k" in sp}
        names = list(params)[:4]
    d["calibrate"] = {"parameters": {n: {"bounds": [0.5 * params[n], 2.0 * params[n]],
                                         "scale": "log"} for n in names}}  # fmt: skip
    d["sensors"] = [
        sn for sn in d["sensors"] if sn.get("quantity", "acceleration") == "acceleration"
    ]
    d["targets"] = {
        "metric": "rms",
        "units": "m/s2",
        "rms": {sn["name"]: 1.0 for sn in d["sensors"]},
    }
    return Config(d, cfg.path, cfg.sha256)


def auto_cost(probe_steps: int, repeats: int, steps: int = 1000) -> dict:
    """Predicted vs measured mcmc cost on every shipped config (module doc)."""
    from tbmcal.app.fit_intervals import evaluation_shape
    from tbmcal.app.fit_problem import build_problem
    from tbmcal.calibration import mcmc
    from tbmcal.calibration import uncertainty as uq

    rows = {}
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        problem = build_problem(calibratable(path))
        space, obj = problem.space, problem.objective

        def residuals_batch(X: np.ndarray, space=space, obj=obj) -> np.ndarray:
            return np.stack([e.residuals for e in obj.evaluate([space.targets(x) for x in X])])

        x = np.full(space.dim, 0.5)
        r = residuals_batch(x[None])[0]  # also the kernels' warm-up
        s2 = max(float(r @ r) / r.size, 1e-300)
        walkers = mcmc.default_walkers(space.dim)
        shape = evaluation_shape(problem)
        best = math.inf

        def log_prob(U: np.ndarray, rb=residuals_batch, s2=s2) -> np.ndarray:
            return -0.5 * np.sum(rb(U) ** 2, axis=1) / s2

        best_wall = math.inf
        for _ in range(repeats):
            t, c = time.perf_counter(), time.process_time()
            mcmc.sample(log_prob, x, n_walkers=walkers, n_steps=probe_steps, seed=1,
                        init_scale=0.01)  # fmt: skip
            best = min(best, time.process_time() - c)
            best_wall = min(best_wall, time.perf_counter() - t)
        measured = best * steps / probe_steps
        predicted = uq.mcmc_cost_s(shape, walkers, steps)
        c = shape[0]
        rows[path.stem] = {
            "steps": c.steps, "dofs": c.dofs, "sensors": c.sensors, "nonlinear": c.nonlinear,
            "resampled": c.resampled, "conditions": len(shape), "walkers": walkers,
            "predicted_s": _num(predicted), "measured_s": _num(measured),
            "ratio": _num(predicted / measured),
            "wall_s": _num(best_wall * steps / probe_steps),
        }  # fmt: skip
        _log(f"[auto_cost] {path.stem}: predicted {predicted:.1f} s, measured {measured:.1f} s")
    ratios = [v["ratio"] for v in rows.values()]
    return {"mcmc_steps": steps, "probe_steps": probe_steps, "configs": rows,
            "within_2x": bool(all(0.5 <= q <= 2.0 for q in ratios))}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--walkers", type=int, default=None, help="default: as a fit, max(2n + 2, 16)")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--budget-s", type=float, default=60.0)
    ap.add_argument("--auto-cost", action="store_true", help="only auto's cost model, per config")
    ap.add_argument("--probe-steps", type=int, default=10, help="--auto-cost: steps measured")
    ap.add_argument("--repeats", type=int, default=2, help="--auto-cost: runs, fastest kept")
    a = ap.parse_args(argv)
    if a.auto_cost:
        res = {"auto_cost": auto_cost(a.probe_steps, a.repeats)}
        print(json.dumps(res, indent=2) if a.json else json.dumps(res["auto_cost"]["configs"]))
        return 0
    res = run(a.walkers, a.steps, a.budget_s)
    if a.json:
        print(json.dumps(res, indent=2))
    else:
        m = res["mcmc"]
        print(f"fit {res['fit_s']} s; laplace {res['laplace_s']} s "
              f"({100 * res['laplace_fraction_of_fit']:.1f} % of the fit); mcmc {m['s']} s "
              f"({m['walkers']}x{m['steps']}, {m['effective_samples_per_s']} eff/s, acceptance "
              f"{m['acceptance']}, max R-hat {m['max_rhat']})")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
