"""Benchmark of a whole fit: ``tbmcal.fit`` against the fit a user writes without tbmcal.

``python benchmarks/bench_fit.py --json`` prints one JSON object on stdout (progress goes to
stderr). For each config (configs/scaled_testbed.yaml, configs/synthetic_recovery.yaml):

- tbmcal: ``fit(config, out=tmpdir, progress=False)`` with the config's optimizer and budget,
  once with numba's default thread count and once with ``workers=1`` (one thread). The
  kernels are warmed up (one evaluation) before the timed fits; the warm-up time is reported.
- baseline: ``scipy.optimize.minimize(method="Nelder-Mead")`` from the same start point over a
  plain numpy loop: textbook implicit Newmark average acceleration (Chopra table 5.4.2) on the
  full M, C, K with the effective stiffness Cholesky-factorised once per evaluation, modal
  damping from ``scipy.linalg.eigh(K, M)``, and the objective in numpy/scipy (same metric,
  error, weights, measured signals, resampling and filter, segment; optimised in the same
  log-scaled unit box, clipped to the bounds). M, the stiffness pattern of each calibrated
  spring, the load series and the sensor rows are taken once from tbmcal's assembled problem
  (``build_problem``), which is what a user would assemble by hand. Its budget is tbmcal's
  number of evaluations or ``--cap-s`` seconds, whichever comes first (``stopped_by`` says).

Both models here are linear (no backlash or mesh springs); the baseline refuses nonlinear
models rather than benchmark something else. ``speedup_per_eval`` is baseline time per
evaluation / tbmcal time per evaluation (optimizer loop time from history.csv);
``time_to_equal_error`` compares the time each needed to reach the worse of the two final
objectives (the level both reached).

Clock drift (key ``clock_drift``; ``--clock-only`` runs just this): the objective's cost per
evaluation when the log's clock drifts against the model's step, vs. the same log on an exact
clock. configs/berkeley_three_story.yaml's log runs at 120.0048 Hz (8333 us); with the model
step dt = 1/1200 s its rate is no small rational multiple of the model's, so each evaluation
resamples through the windowed sinc (``drifting``; tbmcal.data.signal.sinc_operator: the
polyphase FIR's Kaiser-windowed sinc at each sample's fractional position; before issue 22 an
anti-alias IIR filter at the model rate and a cubic spline, 1.37x the exact clock's cost). The
same log re-stamped at exactly 120 Hz (``measurement.sample_rate_hz: 120``) takes the polyphase
FIR, 1/10 (``exact``). Both are timed with the objective as built (``after``:
tbmcal.calibration.comparison, operators built once per condition) and with the path it
replaced (``before``: resample + filter designed and run on every evaluation, kept below as
a reference). Batches of parameter sets as a fit evaluates them, interleaved, median over
repeats; ``clock_drift_per_step_ratio`` = drifting / exact ms per evaluation (goal <= 1.2).
The Berkeley logs are in measurements/real/berkeley_shake_table/.

Uncertainty (key ``uncertainty``; ``--uncertainty-only`` runs just this): the cost of the
``laplace`` and ``mcmc`` intervals on synthetic_recovery, from benchmarks/bench_uncertainty.py.

Usage: python benchmarks/bench_fit.py [--json] [--quick] [--only NAME] [--cap-s S]
       [--clock-only] [--no-clock] [--identification-only] [--uncertainty-only]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.linalg as sla
import scipy.signal as sps
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {
    "scaled_testbed": ROOT / "configs" / "scaled_testbed.yaml",
    "synthetic_recovery": ROOT / "configs" / "synthetic_recovery.yaml",
}
REFERENCE = "scaled_testbed"  # the reference model (template tbm_reduced)
GOAL_WALL_S, GOAL_SPEEDUP = 10.0, 20.0
CLOCK_CONFIG = ROOT / "configs" / "berkeley_three_story.yaml"
GOAL_CLOCK_RATIO = 1.2
PENALTY = 1.0e6  # what a failed simulation scores (tbmcal's PENALTY)


def log(*a: Any) -> None:
    print(*a, file=sys.stderr, flush=True)


# -- the baseline: what a user writes with numpy and scipy ---------------------------------------
def newmark_average_acceleration(
    M: np.ndarray, C: np.ndarray, K: np.ndarray, F: np.ndarray, dt: float
) -> np.ndarray:
    """Accelerations (nt, n) of M a + C v + K u = F(t) from rest; F (nt, n) on a dt grid.

    Implicit Newmark, beta = 1/4, gamma = 1/2, incremental-free textbook form: the effective
    stiffness is factorised once, each step is one back substitution.
    """
    beta, gamma = 0.25, 0.5
    a1 = M / (beta * dt**2) + gamma / (beta * dt) * C
    a2 = M / (beta * dt) + (gamma / beta - 1.0) * C
    a3 = (1.0 / (2 * beta) - 1.0) * M + dt * (gamma / (2 * beta) - 1.0) * C
    factor = sla.cho_factor(K + a1)
    n, nt = M.shape[0], F.shape[0]
    u, v = np.zeros(n), np.zeros(n)
    a = np.linalg.solve(M, F[0])
    A = np.empty((nt, n))
    A[0] = a
    for i in range(1, nt):
        rhs = F[i] + a1 @ u + a2 @ v + a3 @ a
        u_new = sla.cho_solve(factor, rhs, check_finite=False)
        du = u_new - u
        v_new = (
            gamma / (beta * dt) * du + (1 - gamma / beta) * v + dt * (1 - gamma / (2 * beta)) * a
        )
        a = du / (beta * dt**2) - v / (beta * dt) - (1 / (2 * beta) - 1) * a
        u, v = u_new, v_new
        A[i] = a
    return A


@dataclass
class Baseline:
    """The calibration problem as plain arrays, and its objective on the unit box."""

    M: np.ndarray
    K0: np.ndarray  # stiffness of every spring not calibrated
    dK: np.ndarray  # (n_k, n, n): stiffness pattern per unit of each calibrated spring
    k_index: list[int]  # position in theta of each calibrated spring
    C_springs: np.ndarray
    rayleigh: tuple[float, float]
    zeta: float
    B: np.ndarray  # (n, n_loads): the load columns at load_scale 1 and the levels as generated
    load_factors: list[tuple[int, int, float]]  # (column, theta index, divisor): B[:, l] × θ/d
    p: np.ndarray  # (nt, n_loads)
    S: np.ndarray  # (n_sensors, n) acceleration rows of the compared sensors
    D: np.ndarray  # (n_sensors, n_loads) feed-through (base excitation)
    dt: float
    lo: np.ndarray
    hi: np.ndarray
    log_scale: np.ndarray
    postprocess: Callable[[np.ndarray], np.ndarray]
    metric: str
    error: str
    weights: np.ndarray
    measured: np.ndarray | None  # (n_sensors, n) compared measured signals
    reference: np.ndarray  # (n_sensors,) measured (or published) RMS
    names: list[str]  # the calibrated parameters, the order of x
    trace: list[tuple[float, float]] = field(default_factory=list)

    def values(self, x: np.ndarray) -> np.ndarray:
        """Unit box -> physical values (log or linear), clipped to the bounds."""
        u = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        lin = self.lo + u * (self.hi - self.lo)
        log_ = np.exp(np.log(self.lo) + u * (np.log(self.hi) - np.log(self.lo)))
        return np.where(self.log_scale, log_, lin)

    def simulate(self, theta: np.ndarray) -> np.ndarray:
        """Sensor accelerations (n_sensors, nt) for physical parameter values theta."""
        K = self.K0 + np.tensordot(theta[self.k_index], self.dK, axes=1)
        C = self.C_springs + self.rayleigh[0] * self.M + self.rayleigh[1] * K
        if self.zeta:
            w2, phi = sla.eigh(K, self.M)
            MPhi = self.M @ phi
            C = C + (MPhi * (2 * self.zeta * np.sqrt(np.clip(w2, 0, None)))) @ MPhi.T
        f = np.ones(self.B.shape[1])
        for col, i, divisor in self.load_factors:  # load_scale, and the actuators' levels
            f[col] *= theta[i] / divisor
        B = self.B * f
        A = newmark_average_acceleration(self.M, C, K, self.p @ B.T, self.dt)
        return (A @ self.S.T + self.p @ self.D.T).T

    def objective(self, x: np.ndarray) -> float:
        """The fit objective at unit point x (same definition as tbmcal's)."""
        y = self.simulate(self.values(x))
        if not np.all(np.isfinite(y)):
            return PENALTY
        sig = self.postprocess(y)
        if self.metric == "waveform":
            e = np.sqrt(np.mean((sig - self.measured) ** 2, axis=1)) / self.reference
        else:
            e = (np.sqrt(np.mean(sig**2, axis=1)) - self.reference) / self.reference
        w = self.weights
        if self.error == "relative_abs_sum":
            return float(np.sum(w * np.abs(e)))
        if self.error == "relative_rms":
            return float(np.sqrt(np.sum(w * e**2) / np.sum(w)))
        return float(np.max(w * np.abs(e)))


def build_baseline(config: Path) -> tuple[Baseline, Any]:
    """The baseline's arrays, taken once from tbmcal's assembled problem (and the problem)."""
    from tbmcal.app.fit_problem import build_problem
    from tbmcal.config import load_config
    from tbmcal.simulation.excitation import load_matrix
    from tbmcal.simulation.sensors import output_matrices

    problem = build_problem(load_config(config))
    if len(problem.scenarios) != 1:
        raise NotImplementedError("the baseline handles one measurement condition")
    sc, space, obj = problem.scenarios[0], problem.space, problem.objective
    cond = obj.conditions[0]
    targets = obj.targets
    if targets.metric not in ("rms", "waveform"):
        raise NotImplementedError(f"the baseline handles rms and waveform, not {targets.metric}")
    if sc.model.is_nonlinear:
        raise NotImplementedError("the numpy baseline is linear; this model has nonlinear springs")
    if (sc.model.beta, sc.model.gamma) != (0.25, 0.5):
        raise NotImplementedError("the baseline is Newmark average acceleration")
    params = space.parameters
    if any(p.fixed or len(p.targets_names) > 1 for p in params):
        raise NotImplementedError("the baseline handles free, untied parameters")
    names = [p.name for p in params]
    levels = {ld.level[0]: ld.level[1] for ld in sc.loads if ld.level is not None}
    k_names = [n for n in names if n != "load_scale" and n not in levels]
    load_factors = []  # as load_matrix: base excitation is never scaled
    for col, ld in enumerate(sc.loads):
        if ld.scaled and not ld.is_base and "load_scale" in names:
            load_factors.append((col, names.index("load_scale"), 1.0))
        if ld.level is not None and ld.level[0] in names:
            load_factors.append((col, names.index(ld.level[0]), ld.level[1]))
    theta0 = space.targets(space.x0())

    def stiffness(values: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m, _ = sc.model_for(values)
        K, Cs = m.stiffness_damping()
        return np.diag(m.mass_diagonal()), K, Cs

    M, K_ref, C_springs = stiffness(theta0)
    dK = []
    for n in k_names:
        bumped = dict(theta0, **{n: 2.0 * theta0[n]})
        M2, K2, C2 = stiffness(bumped)
        if not (np.allclose(M2, M) and np.allclose(C2, C_springs)):
            raise NotImplementedError(f"{n} changes M or the springs' damping")
        dK.append((K2 - K_ref) / theta0[n])
    dK_arr = np.array(dK)
    K0 = K_ref - np.tensordot([theta0[n] for n in k_names], dK_arr, axes=1)
    rng = np.random.default_rng(0)  # K must be affine in the stiffnesses: check it
    probe = space.targets(rng.uniform(0, 1, space.dim))
    _, K_probe, _ = stiffness(probe)
    K_lin = K0 + np.tensordot([probe[n] for n in k_names], dK_arr, axes=1)
    if np.max(np.abs(K_lin - K_probe)) > 1e-8 * np.max(np.abs(K_probe)):
        raise NotImplementedError("K is not affine in the calibrated stiffnesses")

    model = sc.model
    solver = cond.solver
    S_all, kind, D_all = output_matrices(model, sc.sensors, sc.loads)
    idx = [[s.name for s in sc.sensors].index(n) for n in cond.sensors]
    if np.any(kind[idx] != 0):
        raise NotImplementedError("the baseline compares acceleration sensors")
    d = model.damping
    dt = model.dt
    nt = solver.t.size
    meas = sc.measurement
    if meas is None:  # published RMS values over targets.segment of the simulation
        start, dur = targets.segment.start_s, targets.segment.duration_s
        i0 = int(round(start / dt))
        i1 = nt if dur is None else min(nt, i0 + int(round(dur / dt)) + 1)

        def postprocess(y: np.ndarray) -> np.ndarray:
            return y[:, i0:i1]

        measured = None
    else:  # resample to the log's rate, the log's filter, then the segment
        fs, fs_model = meas.fs, 1.0 / dt
        frac = Fraction(fs / fs_model).limit_denominator(1000)
        n_sim = meas.simulation.stop - meas.simulation.start
        seg = slice(
            meas.segment.start - meas.simulation.start, meas.segment.stop - meas.simulation.start
        )
        f = meas.spec.filter
        if f.highpass_hz is not None and f.lowpass_hz is not None:
            sos = sps.butter(
                f.order, [f.highpass_hz, f.lowpass_hz], "bandpass", fs=fs, output="sos"
            )
        elif f.highpass_hz is not None or f.lowpass_hz is not None:
            btype = "highpass" if f.highpass_hz is not None else "lowpass"
            sos = sps.butter(f.order, f.highpass_hz or f.lowpass_hz, btype, fs=fs, output="sos")
        else:
            sos = None

        def postprocess(y: np.ndarray) -> np.ndarray:
            if abs(fs - fs_model) > 1e-9 * fs:
                y = sps.resample_poly(y, frac.numerator, frac.denominator, axis=-1)
            y = y[:, :n_sim]
            if sos is not None:
                y = sps.sosfiltfilt(sos, y, axis=-1)
            return y[:, seg]

        measured = cond.measured
    base = Baseline(
        M=M,
        K0=K0,
        dK=dK_arr,
        k_index=[names.index(n) for n in k_names],
        C_springs=C_springs,
        rayleigh=(d.rayleigh_alpha, d.rayleigh_beta),
        zeta=float(d.modal_zeta or 0.0),
        B=load_matrix(model, sc.loads, 1.0),
        load_factors=load_factors,
        p=solver.p,
        S=S_all[idx],
        D=D_all[idx],
        dt=dt,
        lo=np.array([p.lo for p in params]),
        hi=np.array([p.hi for p in params]),
        log_scale=np.array([p.scale == "log" for p in params]),
        postprocess=postprocess,
        metric=targets.metric,
        error=targets.error,
        weights=np.array([targets.weights.get(s, 1.0) for s in cond.sensors]),
        measured=measured,
        reference=cond.measured_features[:, 0],
        names=names,
    )
    return base, problem


class _Stop(Exception):
    """The baseline's wall-time cap."""


def run_baseline(base: Baseline, x0: np.ndarray, max_evals: int, cap_s: float) -> dict[str, Any]:
    """Nelder-Mead over the baseline objective; stops at max_evals or cap_s, whichever first."""
    best = [math.inf, x0]
    t0 = time.perf_counter()

    def f(x: np.ndarray) -> float:
        if time.perf_counter() - t0 > cap_s:
            raise _Stop
        val = base.objective(x)
        if val < best[0]:
            best[0], best[1] = val, np.clip(x, 0, 1)
        base.trace.append((time.perf_counter() - t0, best[0]))
        return val

    stopped_by, message = "max_evals", ""
    try:
        res = minimize(f, x0, method="Nelder-Mead", options={"maxfev": max_evals})
        message = str(res.message)
        if len(base.trace) < max_evals:
            stopped_by = "converged"
    except _Stop:
        stopped_by, message = "wall_time_cap", f"stopped after {cap_s:g} s"
    wall = base.trace[-1][0] if base.trace else time.perf_counter() - t0
    n = len(base.trace)
    return {
        "method": "scipy Nelder-Mead + numpy Newmark (Cholesky-prefactored effective stiffness)",
        "evaluations": n,
        "wall_time_s": round(wall, 3),
        "time_per_eval_s": wall / max(n, 1),
        "evals_per_s": round(n / max(wall, 1e-12), 2),
        "objective_after": best[0],
        "parameters": dict(zip(base.names, base.values(best[1]).tolist(), strict=True)),
        "max_evals": max_evals,
        "cap_s": cap_s,
        "stopped_by": stopped_by,
        "message": message,
    }


# -- tbmcal ----------------------------------------------------------------------------------------
def run_tbmcal(config: Path, max_evals: int | None, workers: int | None) -> dict[str, Any]:
    """One tbmcal fit into a temporary run directory; its summary and history."""
    from tbmcal.app.fitting import fit

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = fit(config, out=tmp, progress=False, max_evals=max_evals, workers=workers)
        wall = time.perf_counter() - t0
        hist = pd.read_csv(Path(tmp) / "history.csv", usecols=["objective", "elapsed_s"])
    s = res.summary
    n = int(s["evaluations_this_run"])
    loop_s = float(hist["elapsed_s"].iloc[-1]) if len(hist) else float("nan")
    return {
        "wall_time_s": round(wall, 3),
        "summary_wall_time_s": s["wall_time_s"],
        "optimizer_loop_s": round(loop_s, 3),
        "evaluations": n,
        "nfev": s["nfev"],
        # every stage's evaluations: the staged strategy's stand-ins and the target's
        "nfev_total": s["nfev_total"],
        "nfev_stand_ins": s["nfev_stand_ins"],
        "stages": [
            {"phase": p["phase"], "objective": p["objective"], "evaluations": p["evaluations"]}
            for p in s["phases"]
        ],  # fmt: skip
        "time_per_eval_s": loop_s / max(n, 1),
        "evals_per_s": round(n / max(loop_s, 1e-12), 2),
        "objective_before": s["objective_before"],
        "objective_after": s["objective_after"],
        "errors_after_pct": {r["sensor"]: round(r["error_after_pct"], 3) for r in s["errors"]},
        "parameters": {k: v["value"] for k, v in s["parameters"].items()},
        "optimizer": s["optimizer"]["name"],
        "status": s["status"],
        "message": s["message"],
        "_history": hist,
    }


def time_to_reach(times: np.ndarray, best: np.ndarray, level: float) -> float | None:
    """First time the running best objective is <= level (None: never)."""
    hit = np.flatnonzero(best <= level * (1 + 1e-9) + 1e-15)
    return float(times[hit[0]]) if hit.size else None


def bench_config(name: str, quick: bool, cap_s: float) -> dict[str, Any]:
    """tbmcal fit vs baseline fit for one config."""
    import numba

    config = CONFIGS[name]
    log(f"[{name}] building the problem")
    base, problem = build_baseline(config)
    space = problem.space
    x0 = space.x0()
    t = time.perf_counter()
    tb_x0 = problem.objective.evaluate([space.targets(x0)])[0].objective
    warmup_s = time.perf_counter() - t
    t = time.perf_counter()
    base_x0 = base.objective(x0)
    one_base = time.perf_counter() - t
    max_evals = 300 if quick else None
    log(f"[{name}] tbmcal fit (default threads)")
    tb = run_tbmcal(config, max_evals, None)
    log(f"[{name}] tbmcal fit (workers=1)")
    tb1 = run_tbmcal(config, max_evals, 1)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    x_best = space.to_unit({k: v for k, v in tb["parameters"].items()})
    tb_best = tb["objective_after"]
    base_at_best = base.objective(x_best)
    log(f"[{name}] baseline: Nelder-Mead, <= {tb['evaluations']} evaluations or {cap_s:g} s")
    bl = run_baseline(base, x0, tb["evaluations"], cap_s)

    hist = tb.pop("_history")
    tb1.pop("_history")
    tb_times = hist["elapsed_s"].to_numpy()
    tb_run_best = np.minimum.accumulate(hist["objective"].to_numpy())
    bl_times = np.array([t for t, _ in base.trace])
    bl_run_best = np.array([b for _, b in base.trace])
    level = max(tb_best, bl["objective_after"])
    t_tb = time_to_reach(tb_times, tb_run_best, level)
    t_bl = time_to_reach(bl_times, bl_run_best, level)
    speedup = bl["time_per_eval_s"] / tb["time_per_eval_s"]
    speedup1 = bl["time_per_eval_s"] / tb1["time_per_eval_s"]
    equal_or_better = tb_best <= bl["objective_after"] * (1 + 1e-9)
    out: dict[str, Any] = {
        "config": str(config.relative_to(ROOT)),
        "model": {
            "template": problem.scenarios[0].model.template,
            "dofs": problem.scenarios[0].model.n_dofs,
            "steps": int(problem.scenarios[0].t.size),
            "dt": problem.scenarios[0].model.dt,
            "linear": not problem.scenarios[0].model.is_nonlinear,
        },
        "parameters": space.free_names,
        "n_parameters": space.dim,
        "metric": problem.objective.targets.metric,
        "error": problem.objective.targets.error,
        "numba_threads": int(numba.config.NUMBA_NUM_THREADS),
        "kernel_warmup_s": round(warmup_s, 3),
        "objective_check": {
            "tbmcal_at_x0": tb_x0,
            "baseline_at_x0": base_x0,
            "tbmcal_at_tbmcal_best": tb_best,
            "baseline_at_tbmcal_best": base_at_best,
            "max_rel_diff": max(
                abs(base_x0 - tb_x0) / abs(tb_x0), abs(base_at_best - tb_best) / abs(tb_best)
            ),
        },
        "tbmcal": tb,
        "tbmcal_1thread": {
            k: tb1[k]
            for k in ("wall_time_s", "optimizer_loop_s", "evaluations", "time_per_eval_s")
            + ("evals_per_s", "objective_after")
        },
        "baseline": {**bl, "first_eval_s": round(one_base, 4)},
        "ratios": {
            "speedup_per_eval": round(speedup, 2),
            "speedup_per_eval_1thread": round(speedup1, 2),
            "equal_error_level": level,
            "tbmcal_time_to_level_s": t_tb,
            "baseline_time_to_level_s": t_bl,
            "time_to_equal_error_ratio": round(t_bl / t_tb, 2) if t_tb and t_bl else None,
            "baseline_reached_tbmcal_final": bool(bl["objective_after"] <= tb_best * (1 + 1e-9)),
            "tbmcal_final_equal_or_better": bool(equal_or_better),
        },
    }
    if name == REFERENCE:
        out["goals"] = {
            "wall_time_le_10s": bool(tb["wall_time_s"] <= GOAL_WALL_S),
            "speedup_per_eval_ge_20x": bool(speedup >= GOAL_SPEEDUP),
            "time_to_equal_error_ge_20x": bool(
                t_tb is not None and t_bl is not None and t_bl / t_tb >= GOAL_SPEEDUP
            ),
            "equal_or_better_final_error": bool(equal_or_better),
            "judged_on": "quick budgets (indicative only)" if quick else "full budgets",
            "note": f"the reference fit calibrates {space.dim} parameters "
            f"({', '.join(space.free_names)}): 4 stiffnesses + load_scale",
        }
    return out


# -- clock drift: the comparison precomputed vs. resampled on every evaluation -------------------
def old_resample(x: np.ndarray, fs_from: float, fs_to: float) -> np.ndarray:
    """tbmcal.data.signal.resample as it was before the comparison was precomputed (a drifting
    clock's downsampling: the windowed sinc it has since issue 22, per evaluation)."""
    from scipy.interpolate import CubicSpline

    from tbmcal.data.signal import resample, resample_length, resample_plan

    if resample_plan(fs_from, fs_to)[0] == "sinc":
        return resample(x, fs_from, fs_to)

    n = x.shape[-1]
    n_out = resample_length(n, fs_from, fs_to)
    ratio = fs_to / fs_from
    if abs(ratio - 1.0) < 1e-12:
        return x.copy()
    frac = Fraction(ratio).limit_denominator(1000)
    if frac.numerator > 0 and abs(frac.numerator / frac.denominator / ratio - 1.0) < 1e-9:
        return sps.resample_poly(x, frac.numerator, frac.denominator, axis=-1)[..., :n_out]
    t_in = np.arange(n) / fs_from  # (upsampling: no anti-alias filter)
    t_out = np.arange(n_out) / fs_to
    return CubicSpline(t_in, x, axis=-1)(np.minimum(t_out, t_in[-1]))


def old_objective(problem: Any) -> Any:
    """problem's objective with each condition's to_signals as it was: resample, then the
    measurement's filter designed and run, then the segment, on every evaluation."""
    import dataclasses

    from tbmcal.calibration.objective import Objective

    conds = []
    for sc, c in zip(problem.scenarios, problem.objective.conditions, strict=True):
        m = sc.measurement
        n_sim = m.simulation.stop - m.simulation.start
        seg = slice(m.segment.start - m.simulation.start, m.segment.stop - m.simulation.start)
        fs, fs_model = m.fs, 1.0 / sc.model.dt
        same = abs(fs_model - fs) <= 1e-9 * fs

        def to_signals(y, m=m, n_sim=n_sim, seg=seg, fs=fs, fs_model=fs_model, same=same):
            if not same:
                y = old_resample(y, fs_model, fs)
            if y.shape[1] < n_sim:
                raise RuntimeError(f"simulated {y.shape[1]} samples for a window of {n_sim}")
            return m.spec.filter.apply(y[:, :n_sim], fs)[:, seg]

        old = type("OldComparison", (), {"apply": staticmethod(to_signals)})()
        conds.append(dataclasses.replace(c, comparison=old))
    return Objective(conds, problem.objective.targets)


def _clock_variant(dt: float, rate_hz: float | None) -> Any:
    import copy

    from tbmcal.config import load_config
    from tbmcal.config.schema import Config

    cfg = load_config(CLOCK_CONFIG)
    data = copy.deepcopy(dict(cfg.data))
    data["model"]["dt"] = dt
    if rate_hz is not None:
        data["measurement"]["sample_rate_hz"] = rate_hz
    return Config(data, cfg.path, cfg.sha256)


def bench_clock_drift(quick: bool, batch: int = 8) -> dict[str, Any]:
    """ms per objective evaluation: a log on a drifting clock vs. the same log on an exact one,
    with the precomputed comparison (after) and the per-evaluation resampling (before)."""
    from tbmcal.app.fit_problem import build_problem
    from tbmcal.exceptions import TbmcalError

    variants: dict[str, dict[str, Any]] = {}
    for name, rate in (("drifting", None), ("exact", 120.0)):
        log(f"[clock_drift] building the {name} problem")
        t = time.perf_counter()
        try:
            problem = build_problem(_clock_variant(1.0 / 1200.0, rate))
        except TbmcalError as exc:  # the logs live outside the repository
            return {"skipped": f"{CLOCK_CONFIG.name}: {exc}"}
        build_s = time.perf_counter() - t
        cmp = problem.objective.conditions[0].comparison
        rng = np.random.default_rng(0)
        space = problem.space
        values = [space.targets(space.x0())] + [
            space.targets(rng.uniform(0.2, 0.8, space.dim)) for _ in range(batch - 1)
        ]
        after, before = problem.objective, old_objective(problem)
        a = [e.objective for e in after.evaluate(values)]  # also the kernels' warm-up
        b = [e.objective for e in before.evaluate(values)]
        variants[name] = {
            "log_hz": problem.scenarios[0].measurement.fs,
            "model_dt": problem.scenarios[0].model.dt,
            "model_steps": int(problem.scenarios[0].t.size),
            "resampling": cmp.method,
            "problem_build_s": round(build_s, 3),
            "max_rel_objective_diff": max(abs(x - y) / abs(y) for x, y in zip(a, b, strict=True)),
            "_after": lambda after=after, values=values: after.evaluate(values),
            "_before": lambda before=before, values=values: before.evaluate(values),
        }
    repeats = 9 if quick else 25
    calls = 2 if quick else 4
    times: dict[str, list[float]] = {f"{v}_{k}": [] for v in variants for k in ("after", "before")}
    log(f"[clock_drift] timing: {repeats} repeats x {calls} batches of {batch}, interleaved")
    for _ in range(repeats):
        for v, info in variants.items():
            for k in ("after", "before"):
                f = info[f"_{k}"]
                t = time.perf_counter()
                for _ in range(calls):
                    f()
                times[f"{v}_{k}"].append((time.perf_counter() - t) / (calls * batch) * 1e3)
    t_arr = {k: np.array(v) for k, v in times.items()}
    med = {k: float(np.median(v)) for k, v in t_arr.items()}

    def ratio(a: str, b: str) -> float:
        return round(float(np.median(t_arr[a] / t_arr[b])), 3)

    for info in variants.values():
        info.pop("_after")
        info.pop("_before")
    r = ratio("drifting_after", "exact_after")
    return {
        "config": str(CLOCK_CONFIG.relative_to(ROOT)),
        "variants": variants,
        "batch": batch,
        "repeats": repeats,
        "ms_per_eval": {k: round(v, 3) for k, v in med.items()},
        "clock_drift_per_step_ratio": r,
        "clock_drift_per_step_ratio_before": ratio("drifting_before", "exact_before"),
        "speedup_drifting": ratio("drifting_before", "drifting_after"),
        "speedup_exact": ratio("exact_before", "exact_after"),
        "goal_ratio_le_1_2": bool(r <= GOAL_CLOCK_RATIO),
        "note": "ratios are medians of per-repeat ratios (interleaved runs); ms are medians",
    }


def bench_identification() -> dict[str, Any]:
    """Issue 10's cases from the defaults: a 4-mass chain (log from tests/chain_logs.py, exact
    first-order-hold discretisation, 5 % noise; 3 truths, seed 1) and the shake-table config
    with stiffness bounds widened to 100-30000 N/m (seed 1). Goal: each <= 10 s."""
    import copy

    sys.path.insert(0, str(ROOT / "tests"))
    from chain_logs import TRUTHS, chain_config, write_chain_log

    from tbmcal.app.fitting import fit
    from tbmcal.config import load_config
    from tbmcal.config.schema import config_from_dict

    out: dict[str, Any] = {"chain": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i, truth in enumerate(TRUTHS):
            clog = write_chain_log(Path(tmp) / f"chain{i}.csv", truth, seed=1)
            cfg = config_from_dict(chain_config(clog, seed=1), base_dir=tmp)
            t = time.perf_counter()
            r = fit(cfg, out=Path(tmp) / f"run{i}", progress=False)
            wall = time.perf_counter() - t
            err = max(abs(r.parameters[f"k{j + 1}"].value / truth[j] - 1) for j in range(4))
            out["chain"].append({"wall_s": round(wall, 2), "evaluations": r.summary["nfev"],
                                 "worst_error_pct": round(100 * err, 3),
                                 "verdict": r.summary["verdict"]["status"]})  # fmt: skip
            log(f"chain truth {i}: {wall:.1f} s, worst error {100 * err:.2f} %")
        path = ROOT / "configs" / "berkeley_three_story.yaml"
        base = load_config(path)
        d = copy.deepcopy(dict(base.data))
        for k in ("k1", "k2", "k3"):
            d["calibrate"]["parameters"][k]["bounds"] = [100.0, 30000.0]
        try:
            cfg = config_from_dict(d, base_dir=base.base_dir)
            t = time.perf_counter()
            r = fit(cfg, out=Path(tmp) / "berkeley", seed=1, progress=False)
            wall = time.perf_counter() - t
            f = r.summary["natural_frequencies_hz"][:3]
            out["shake_table"] = {"wall_s": round(wall, 2), "evaluations": r.summary["nfev"],
                                  "modes_hz": [round(x, 3) for x in f],
                                  "verdict": r.summary["verdict"]["status"]}  # fmt: skip
        except Exception as exc:  # noqa: BLE001 - the logs may be absent
            out["shake_table"] = {"skipped": str(exc)}
    out["goal_s"] = 10.0
    return out


def _bench_uncertainty(quick: bool) -> dict:
    """The cost of laplace and mcmc on synthetic_recovery (benchmarks/bench_uncertainty.py:
    wall time, effective samples per second; goals laplace <= 10 % of the fit, mcmc <= 60 s)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_uncertainty

    return bench_uncertainty.run(None, 200 if quick else 1000, 60.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--quick", action="store_true", help="small budgets (under a minute)")
    ap.add_argument("--only", choices=sorted(CONFIGS), help="one config only")
    ap.add_argument("--cap-s", type=float, help="baseline wall-time cap (s); 120, quick 10")
    ap.add_argument("--clock-only", action="store_true", help="only the clock-drift section")
    ap.add_argument("--no-clock", action="store_true", help="without the clock-drift section")
    ap.add_argument("--identification-only", action="store_true",
                    help="only issue 10's chain and shake-table cases")  # fmt: skip
    ap.add_argument("--uncertainty-only", action="store_true",
                    help="only the laplace / mcmc cost (bench_uncertainty.py)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.uncertainty_only:
        print(json.dumps({"uncertainty": _bench_uncertainty(args.quick)}, indent=2))
        return 0
    cap_s = args.cap_s if args.cap_s is not None else (10.0 if args.quick else 120.0)
    names = [] if args.clock_only else [args.only] if args.only else list(CONFIGS)
    if args.identification_only:
        print(json.dumps({"identification": bench_identification()}, indent=2))
        return 0
    t0 = time.perf_counter()
    results = {n: bench_config(n, args.quick, cap_s) for n in names}
    clock = None if args.no_clock else bench_clock_drift(args.quick)
    report = {
        "benchmark": "bench_fit",
        "quick": args.quick,
        "cpu_count": os.cpu_count(),
        "baseline_budget": f"tbmcal's evaluation count or {cap_s:g} s, whichever first",
        "linear_only": "both models are linear; the numpy baseline does not do nonlinear springs",
        "results": results,
        "total_s": round(time.perf_counter() - t0, 1),
    }
    if clock is not None:
        report["clock_drift"] = clock
    if not args.clock_only and not args.only:
        report["identification"] = bench_identification()
        report["uncertainty"] = _bench_uncertainty(args.quick)
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return 0
    for n, r in results.items():
        tb, bl, ra = r["tbmcal"], r["baseline"], r["ratios"]
        print(f"{n}: {r['n_parameters']} parameters, {r['model']['dofs']} DOFs")
        print(
            f"  tbmcal   {tb['wall_time_s']:7.2f} s  {tb['evaluations']:5d} evals "
            f"{tb['evals_per_s']:8.1f}/s  objective {tb['objective_after']:.5g}"
        )
        print(
            f"  baseline {bl['wall_time_s']:7.2f} s  {bl['evaluations']:5d} evals "
            f"{bl['evals_per_s']:8.1f}/s  objective {bl['objective_after']:.5g} "
            f"({bl['stopped_by']})"
        )
        print(
            f"  speedup per eval {ra['speedup_per_eval']}x (1 thread "
            f"{ra['speedup_per_eval_1thread']}x), time to equal error "
            f"{ra['time_to_equal_error_ratio']}x"
        )
        if "goals" in r:
            print(f"  goals: {r['goals']}")
    if clock is not None:
        if "skipped" in clock:
            print(f"clock_drift: skipped ({clock['skipped']})")
            return 0
        ms, v = clock["ms_per_eval"], clock["variants"]
        print(
            f"clock_drift: {clock['config']}, batches of {clock['batch']}, "
            f"{clock['repeats']} repeats (median)"
        )
        for name in ("drifting", "exact"):
            print(
                f"  {name:8s} log {v[name]['log_hz']:.7g} Hz, dt {v[name]['model_dt']:.6g} s "
                f"({v[name]['resampling']}): before {ms[name + '_before']:.3f} ms/eval, "
                f"after {ms[name + '_after']:.3f} ms/eval "
                f"(objective diff {v[name]['max_rel_objective_diff']:.1e})"
            )
        print(
            f"  clock_drift_per_step_ratio {clock['clock_drift_per_step_ratio']} "
            f"(before {clock['clock_drift_per_step_ratio_before']}; goal <= "
            f"{GOAL_CLOCK_RATIO}), speedup drifting {clock['speedup_drifting']}x, "
            f"exact {clock['speedup_exact']}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
