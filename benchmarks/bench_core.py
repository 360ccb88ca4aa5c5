"""Benchmark of the integrators against the usual alternatives, on a 54-DOF main-drive model.

``python benchmarks/bench_core.py --json`` prints one JSON object on stdout (progress and
diagnostics go to stderr). Every timing is the median of ``--repeat`` runs after a warm-up.
Single-run timings (tbmcal linear/nonlinear, numpy loop, lsim, OpenSeesPy) run in a worker
process started with NUMBA_NUM_THREADS=1 and OMP/OPENBLAS/MKL_NUM_THREADS=1; the batch timing
runs in a worker with numba's default thread count. Compile and cache-load times are measured
in fresh processes with an empty NUMBA_CACHE_DIR and then with the filled one.

The model: 9 bodies × 6 DOFs (x, y, z, rx, ry, rz) in a tree (cutterhead – main bearing –
ring gear – 4 pinions, shield, gripper), springs along every DOF of each tree edge and to ground,
Rayleigh damping; 6 harmonic-plus-noise loads on the cutterhead, 9 acceleration sensors,
6000 steps of 0.005 s. The nonlinear case adds 8 backlash springs with time-varying mesh
stiffness (ring–pinion rotations).

The template figures (``template_*``) time the model of ``configs/tbm_main_drive.yaml``
(template tbm_main_drive, 56 DOFs, its own loads and 9 sensors) over 30 s at dt = 0.005 s
(6001 steps): ``template_linear_ms`` with ``backlash_m: 0``, ``mesh_eps: 0`` and zero mesh
errors (a linear model; per-spring damping is not classical, so the dense path),
``template_linear_modal_ms`` the same with ``modal_zeta: 0.02`` (the modal fast path) and
``template_nonlinear_ms`` the config as it is (8 meshes with backlash and k(t)). The linear
case is compared with the same numpy loop and scipy lsim; OpenSeesPy is not run on it (its
general-gauge springs, four-point couplings and mesh lines of action, have no zeroLength
equivalent without rigid-link offset nodes; ``template_openseespy_note`` says so).

The converged figures (issue 11) time the same template with the default integrator
(``exact``: first-order-hold discretisation, loads on the generator's own 2048 Hz grid, so the
result is the one at any finer step): ``template_converged_ms`` the linear case,
``template_nonlinear_converged_ms`` the config as it is. Beside each, in the same run: tbmcal's
Newmark at the same 5 ms (``*_newmark_ms``, today's cost, not converged) and at dt/8, and each
one's largest sensor RMS error against the default at dt/8 (``*_rms_err_pct``); for the linear
case also what a user would pick instead for a converged answer: scipy.signal.lsim on the
loads' own grid (exact for them) and a plain numpy Newmark loop at dt/8 (``*_over_*`` ratios).
The other tbmcal figures (``tbmcal_*``, ``template_linear*_ms``, ``template_nonlinear_ms``,
the batch) time ``integrator="newmark"``, as before, so that they compare with the Newmark
baselines and with earlier runs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
DT, STEPS = 0.005, 6000
BODIES = ["cutterhead", "bearing", "ring", "p1", "p2", "p3", "p4", "shield", "gripper"]
EDGES = [
    ("cutterhead", "bearing"),
    ("bearing", "ring"),
    ("ring", "p1"),
    ("ring", "p2"),
    ("ring", "p3"),
    ("ring", "p4"),
    ("bearing", "shield"),
    ("shield", "gripper"),
]
GROUNDED = ["shield", "gripper", "p1", "p3"]
DIRS = ["x", "y", "z", "rx", "ry", "rz"]
LOADED = [f"cutterhead.{d}" for d in DIRS]
SENSED = [
    "cutterhead.x",
    "cutterhead.z",
    "bearing.y",
    "ring.rz",
    "p1.rz",
    "p2.x",
    "shield.x",
    "shield.z",
    "gripper.y",
]
RAYLEIGH = {"alpha": 0.8, "beta": 4e-4}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def model_spec(nonlinear: bool) -> dict:
    """The benchmark model as a tbmcal ``model:`` mapping (values are arbitrary but plausible)."""
    import numpy as np

    rng = np.random.default_rng(2024)
    bodies = []
    for b in BODIES:
        mass = float(rng.uniform(2e3, 2e4)) * (5 if b == "cutterhead" else 1)
        inertia = {d: float(mass * rng.uniform(0.5, 2.0)) for d in ("rx", "ry", "rz")}
        bodies.append({"name": b, "mass": mass, "inertia": inertia, "dofs": DIRS})
    springs = []
    for a, b in EDGES:
        for d in DIRS:
            springs.append(
                {
                    "name": f"k_{a}_{b}_{d}",
                    "between": [f"{a}.{d}", f"{b}.{d}"],
                    "k": float(rng.uniform(2e7, 2e8)),
                }
            )
    for g in GROUNDED:
        for d in DIRS:
            springs.append(
                {
                    "name": f"k_{g}_ground_{d}",
                    "between": [f"{g}.{d}", "ground"],
                    "k": float(rng.uniform(2e7, 2e8)),
                }
            )
    if nonlinear:
        for j, p in enumerate(["p1", "p2", "p3", "p4"] * 2):
            d = "rz" if j < 4 else "rx"
            springs.append(
                {
                    "name": f"mesh_{j}",
                    "between": [f"ring.{d}", f"{p}.{d}"],
                    "k": 5e7,
                    "backlash": 1e-5,
                    "mesh": {"eps": 0.2, "frequency_hz": 14.5 + j, "phase_deg": 45.0 * j},
                }
            )
    return {"bodies": bodies, "springs": springs, "damping": {"rayleigh": dict(RAYLEIGH)}, "dt": DT}


def problem(nonlinear: bool):
    """Model, loads, sensors and grid (loads start at 0 so every integrator starts at rest)."""
    import numpy as np

    from tbmcal.model import build_model
    from tbmcal.simulation import Load, Sensor, time_grid

    model = build_model(model_spec(nonlinear))
    t = time_grid(DT, DT * (STEPS - 1))
    rng = np.random.default_rng(5)
    loads = []
    for i, dof in enumerate(LOADED):
        amp = 2e5 if dof.endswith(("x", "y", "z")) else 1e5
        f = 0.8 + 0.7 * i
        noise = np.convolve(rng.normal(size=t.size), np.ones(20) / 20, mode="same")
        v = amp * (np.sin(2 * np.pi * f * t) + 0.3 * noise) * (1 - np.exp(-t / 0.5))
        v[0] = 0.0
        loads.append(Load(f"p_{dof}", t, v, gauge={dof: 1.0}))
    sensors = [Sensor(f"s_{d}", {d: 1.0}) for d in SENSED]
    return model, loads, sensors, t


TEMPLATE_CONFIG = os.path.join(os.path.dirname(HERE), "configs", "tbm_main_drive.yaml")
LINEAR_MESH = {
    "backlash_m": 0.0,
    "mesh_eps": 0.0,
    "mesh_error_pinion_m": 0.0,
    "mesh_error_ring_m": 0.0,
    "mesh_error_profile_m": 0.0,
}


def template_scenario(case: str):
    """configs/tbm_main_drive.yaml over 30 s at dt = 0.005 s; ``case`` is ``linear`` (no
    backlash, no mesh variation or errors), ``linear_modal`` (that with modal_zeta 0.02) or
    ``nonlinear`` (the config's own backlash and mesh variation)."""
    import copy
    import warnings

    from tbmcal.app.scenario import build_scenario
    from tbmcal.config import load_config

    cfg = load_config(TEMPLATE_CONFIG)
    data = copy.deepcopy(dict(cfg.data))
    model = data["model"]
    model["dt"], model["duration_s"] = DT, 30.0
    params = dict(model.get("parameters") or {})
    if case != "nonlinear":
        params.update(LINEAR_MESH)
    if case == "linear_modal":
        params["modal_zeta"] = 0.02
    model["parameters"] = params
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the config's dt warning: the timing is the point
        return build_scenario(cfg.with_data(data))


def median_ms(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def rel_diff(a, b):
    """max over sensors of max|a − b| / max|b| (arrays n_out × n_steps)."""
    import numpy as np

    return float(np.max(np.max(np.abs(a - b), axis=1) / np.max(np.abs(b), axis=1)))


# -- baselines -------------------------------------------------------------------------------
def numpy_newmark(M, C, K, B, p, S, dt, beta=0.25, gamma=0.5):
    """A straightforward full-system Newmark loop with a pre-factorised effective stiffness."""
    import numpy as np
    from scipy.linalg import lu_factor, lu_solve

    n = M.shape[0]
    a1 = M / (beta * dt**2) + gamma / (beta * dt) * C
    a2 = M / (beta * dt) + (gamma / beta - 1) * C
    a3 = (1 / (2 * beta) - 1) * M + dt * (gamma / (2 * beta) - 1) * C
    lu = lu_factor(K + a1)
    u, v = np.zeros(n), np.zeros(n)
    a = np.linalg.solve(M, B @ p[0])
    acc = np.empty((p.shape[0], n))
    acc[0] = a
    for i in range(1, p.shape[0]):
        rhs = B @ p[i] + a1 @ u + a2 @ v + a3 @ a
        un = lu_solve(lu, rhs)
        vn = (
            gamma / (beta * dt) * (un - u)
            + (1 - gamma / beta) * v
            + dt * (1 - gamma / (2 * beta)) * a
        )
        an = (un - u) / (beta * dt**2) - v / (beta * dt) - (1 / (2 * beta) - 1) * a
        u, v, a = un, vn, an
        acc[i] = a
    return S @ acc.T


def lsim_response(M, C, K, B, p, S, t):
    """scipy.signal.lsim on x' = A x + Bs p, y = S ü = S M⁻¹(B p − K u − C u̇)."""
    import numpy as np
    from scipy.signal import lsim

    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    Bs = np.vstack([np.zeros((n, B.shape[1])), Mi @ B])
    Cs = np.hstack([-S @ Mi @ K, -S @ Mi @ C])
    Ds = S @ Mi @ B
    _, y, _ = lsim((A, Bs, Cs, Ds), p, t)
    return y.T


def opensees_response(model, loads, sensors, t):
    """The same model in OpenSeesPy: zeroLength springs with uniaxial Elastic materials.

    One node per body (6 DOFs), a fixed node for ground, Rayleigh damping, one Path time
    series per load, Newmark (γ = ½, β = ¼), algorithm Linear factorised once. Returns the
    sensor accelerations (n_out, n_steps).
    """
    import numpy as np
    import openseespy.opensees as ops

    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    node = {b.name: i + 1 for i, b in enumerate(model.bodies)}
    ops.node(1000, 0.0, 0.0, 0.0)
    ops.fix(1000, 1, 1, 1, 1, 1, 1)
    for b in model.bodies:
        ops.node(node[b.name], 0.0, 0.0, 0.0)
        ops.mass(
            node[b.name], b.mass, b.mass, b.mass, b.inertia["rx"], b.inertia["ry"], b.inertia["rz"]
        )
    for e, s in enumerate(model.springs):
        (da, ca), *rest = s.gauge.items()
        body_a, dir_a = da.split(".")
        other = 1000
        if rest:
            body_b = rest[0][0].split(".")[0]
            other = node[body_b]
        ops.uniaxialMaterial("Elastic", e + 1, s.k)
        ops.element(
            "zeroLength",
            e + 1,
            other,
            node[body_a],
            "-mat",
            e + 1,
            "-dir",
            DIRS.index(dir_a) + 1,
            "-doRayleigh",
            1,
        )
    ops.rayleigh(RAYLEIGH["alpha"], RAYLEIGH["beta"], 0.0, 0.0)
    for l, ld in enumerate(loads):
        ((dof, coef),) = ld.gauge.items()
        b, d = dof.split(".")
        ops.timeSeries("Path", l + 1, "-dt", DT, "-values", *ld.values.tolist())
        ops.pattern("Plain", l + 1, l + 1)
        vec = [0.0] * 6
        vec[DIRS.index(d)] = coef
        ops.load(node[b], *vec)
    ops.constraints("Plain")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    where = []
    for s in sensors:
        ((dof, _),) = s.gauge.items()
        b, d = dof.split(".")
        where.append((node[b], DIRS.index(d) + 1))
    y = np.zeros((len(sensors), t.size))
    for i in range(1, t.size):
        ops.analyze(1, DT)
        for o, (nd, dd) in enumerate(where):
            y[o, i] = ops.nodeAccel(nd, dd)
    ops.wipe()
    return y


def _matrices(model, loads, sensors):
    import numpy as np

    from tbmcal.simulation import load_matrix

    M, C, K = model.matrices()
    B = load_matrix(model, loads)
    S = np.array([model.gauge_vector(s.gauge) for s in sensors])
    return M, C, K, B, S


# -- workers ---------------------------------------------------------------------------------
def worker_single(repeat):
    """Single-threaded timings (the parent sets NUMBA_NUM_THREADS=1 and BLAS threads = 1)."""
    import numpy as np

    from tbmcal.kernels import newmark as nk
    from tbmcal.simulation import Solver

    out = {}
    ref = {}
    for case in ("linear", "nonlinear"):
        model, loads, sensors, t = problem(case == "nonlinear")
        solver = Solver(model, loads, sensors, t, integrator="newmark")
        r = solver.run()
        if not r.ok:
            raise RuntimeError(f"{case}: {r.status}: {r.message}")
        ref[case] = r.outputs
        out[f"tbmcal_{case}_ms"] = median_ms(solver.run, repeat)
        out[f"tbmcal_{case}_prepare_ms"] = median_ms(
            lambda s=solver, m=model: s._prepare(m, 1.0), repeat
        )
        a = solver._prepare(model, 1.0).args
        y = np.zeros((t.size, len(sensors)))
        args = (
            a["kq"],
            a["cq"],
            a["Bq"],
            solver.p,
            a["Cy"],
            a["kind"],
            a["Dy"],
            a["Gq"],
            a["nl_k"],
            a["nl_eps"],
            a["nl_omega"],
            a["nl_phase"],
            a["nl_b"],
            solver.nl_err,
            float(t[0]),
            model.dt,
            model.beta,
            model.gamma,
            y,
        )
        out[f"tbmcal_{case}_kernel_ms"] = median_ms(
            lambda args=args: nk.newmark_modal(*args), repeat
        )
        out[f"tbmcal_{case}_path"] = r.path
    model, loads, sensors, t = problem(False)
    out["dofs"], out["steps"] = model.n_dofs, int(t.size)
    out["loads"], out["sensors"] = len(loads), len(sensors)
    out["nonlinear_springs"] = problem(True)[0].nonlinear_springs().count
    M, C, K, B, S = _matrices(model, loads, sensors)
    from tbmcal.simulation import load_series

    p = load_series(loads, t)
    y = numpy_newmark(M, C, K, B, p, S, DT)
    out["max_rel_diff_numpy"] = rel_diff(y, ref["linear"])
    out["numpy_loop_ms"] = median_ms(lambda: numpy_newmark(M, C, K, B, p, S, DT), repeat)
    y = lsim_response(M, C, K, B, p, S, t)
    out["max_rel_diff_lsim"] = rel_diff(ref["linear"], y)
    out["lsim_ms_note"] = (
        "lsim is exact for piecewise-linear input; its difference from "
        "tbmcal is Newmark's discretisation error (see max_rel_diff_lsim_fine)"
    )
    out["scipy_lsim_ms"] = median_ms(lambda: lsim_response(M, C, K, B, p, S, t), repeat)
    # the same comparison with tbmcal at dt/8 on the same loads: the difference must shrink
    from tbmcal.model import build_model
    from tbmcal.simulation import time_grid

    fine = build_model({**model_spec(False), "dt": DT / 8})
    tf = time_grid(DT / 8, t[-1])
    rf = Solver(fine, loads, sensors, tf, integrator="newmark").run()
    out["max_rel_diff_lsim_fine"] = rel_diff(rf.outputs[:, ::8], y)
    try:
        y = opensees_response(model, loads, sensors, t)
        out["max_rel_diff_openseespy"] = rel_diff(y, ref["linear"])
        out["openseespy_ms"] = median_ms(
            lambda: opensees_response(model, loads, sensors, t), max(5, repeat // 4)
        )
    except Exception as exc:  # noqa: BLE001 - any failure to run OpenSeesPy is reported
        log(f"OpenSeesPy cannot run: {type(exc).__name__}: {exc}")
        out["openseespy_ms"] = None
        out["max_rel_diff_openseespy"] = None
        out["openseespy_error"] = f"{type(exc).__name__}: {exc}"
    out.update(_template_timings(repeat))
    out.update(_converged_timings(repeat))
    return out


def own_grid_loads(sc):
    """The scenario's generator loads on the generator's own time grid (loads.own_grid)."""
    from tbmcal.simulation import Load
    from tbmcal.simulation.load_specs import cutterhead_spec
    from tbmcal.simulation.loads import generate_loads, own_grid

    (entry,) = [e for e in sc.config.data["excitation"] if "generator" in e]
    spec = {k: v for k, v in entry.items() if k != "generator"}
    tg = own_grid(float(sc.t[-1] - sc.t[0]), float(spec.get("band_hz", [0.2, 80.0])[1]))
    series = generate_loads(cutterhead_spec(spec), tg)
    return [
        Load(f"{d}:cutterhead_loads", sc.t[0] + tg, v, gauge={d: 1.0}) for d, v in series.items()
    ]


def _rms_err_pct(y, t, y_ref, t_ref):
    """Largest |RMS / RMS_ref − 1| over the sensors (%), after the loads' 1 s ramp."""
    import numpy as np

    def rms(a, tt):
        return np.sqrt(np.mean(a[:, tt >= tt[0] + 2.0] ** 2, axis=1))

    return float(100 * np.max(np.abs(rms(y, t) / rms(y_ref, t_ref) - 1)))


def _converged_timings(repeat):
    """The template with the default integrator (converged) beside Newmark and the
    alternatives, all in this worker: ms per 30 s simulation and RMS errors vs dt/8."""
    from dataclasses import replace

    import numpy as np

    from tbmcal.simulation import Solver, load_series, time_grid

    out = {}
    few = max(3, repeat // 3)
    for case, key in (
        ("linear", "template_converged"),
        ("nonlinear", "template_nonlinear_converged"),
    ):
        sc = template_scenario(case)
        loads = own_grid_loads(sc)
        dt = sc.model.dt
        solver = Solver(sc.model, loads, sc.sensors, sc.t)
        r = solver.run()
        if not r.ok:
            raise RuntimeError(f"{key}: {r.status}: {r.message}")
        out[f"{key}_ms"] = median_ms(solver.run, repeat)
        out[f"{key}_integrator"] = r.integrator
        out[f"{key}_path"] = r.path
        out[f"{key}_input_substeps"] = r.input_substeps
        fine = replace(sc.model, dt=dt / 8)
        tf = time_grid(dt / 8, float(sc.t[-1] - sc.t[0]), float(sc.t[0]))
        ref = Solver(fine, loads, sc.sensors, tf).run()
        out[f"{key}_rms_err_pct"] = _rms_err_pct(r.outputs, sc.t, ref.outputs, tf)
        nm = Solver(sc.model, loads, sc.sensors, sc.t, integrator="newmark")
        rn = nm.run()
        out[f"{key}_newmark_ms"] = median_ms(nm.run, repeat)
        out[f"{key}_newmark_rms_err_pct"] = _rms_err_pct(rn.outputs, sc.t, ref.outputs, tf)
        out[f"{key}_over_newmark"] = out[f"{key}_ms"] / out[f"{key}_newmark_ms"]
        nm8 = Solver(fine, loads, sc.sensors, tf, integrator="newmark")
        rn8 = nm8.run()
        out[f"{key}_newmark_dt_over_8_ms"] = median_ms(nm8.run, few)
        out[f"{key}_newmark_dt_over_8_rms_err_pct"] = _rms_err_pct(rn8.outputs, tf, ref.outputs, tf)
        if case != "linear":
            continue
        # what a user would pick instead for a converged linear answer (these baselines give
        # accelerations: their errors are over the acceleration sensors)
        acc = np.array([s.quantity == "acceleration" for s in sc.sensors])
        ref_acc = ref.outputs[acc]
        M, C, K, B, S = _matrices(sc.model, loads, sc.sensors)
        t_own = loads[0].times[loads[0].times <= sc.t[-1] + 1e-9]
        p_own = load_series(loads, t_own)
        y = lsim_response(M, C, K, B, p_own, S, t_own)
        out[f"{key}_scipy_lsim_rms_err_pct"] = _rms_err_pct(y[acc], t_own, ref_acc, tf)
        out[f"{key}_scipy_lsim_ms"] = median_ms(
            lambda M=M, C=C, K=K, B=B, p=p_own, S=S, t=t_own: lsim_response(M, C, K, B, p, S, t),
            few,
        )
        p8 = load_series(loads, tf)
        y8 = numpy_newmark(M, C, K, B, p8, S, dt / 8)
        out[f"{key}_numpy_newmark_dt_over_8_rms_err_pct"] = _rms_err_pct(y8[acc], tf, ref_acc, tf)
        out[f"{key}_numpy_newmark_dt_over_8_ms"] = median_ms(
            lambda M=M, C=C, K=K, B=B, p=p8, S=S, h=dt / 8: numpy_newmark(M, C, K, B, p, S, h), few
        )
        base = out[f"{key}_ms"]
        out[f"{key}_speedup_vs_lsim"] = out[f"{key}_scipy_lsim_ms"] / base
        out[f"{key}_speedup_vs_numpy_newmark_dt_over_8"] = (
            out[f"{key}_numpy_newmark_dt_over_8_ms"] / base
        )
    out["template_converged_note"] = (
        "default integrator exact (first-order hold) on the generator's own load grid; "
        "*_rms_err_pct: largest sensor RMS error against the default at dt/8 (scipy and numpy "
        "baselines: acceleration sensors); newmark at 5 ms "
        "is today's cost and error, scipy lsim (on the loads' own grid) and a numpy Newmark loop "
        "at dt/8 are what a user would run instead for a converged answer"
    )
    return out


def _template_timings(repeat):
    """The template model (configs/tbm_main_drive.yaml) linear, linear modal and nonlinear,
    with the numpy loop and lsim on the linear case."""
    import numpy as np

    from tbmcal.simulation import Solver, load_series

    out = {}
    ref = None
    for case in ("linear", "linear_modal", "nonlinear"):
        sc = template_scenario(case)
        solver = Solver(sc.model, sc.loads, sc.sensors, sc.t, integrator="newmark")
        r = solver.run()
        if not r.ok:
            raise RuntimeError(f"template {case}: {r.status}: {r.message}")
        out[f"template_{case}_ms"] = median_ms(solver.run, repeat)
        out[f"template_{case}_path"] = r.path
        out[f"template_{case}_nonlinear_springs"] = sc.model.nonlinear_springs().count
        if case == "linear":
            ref = (sc, r.outputs)
    sc, y_ref = ref
    out["template_dofs"], out["template_steps"] = sc.model.n_dofs, int(sc.t.size)
    out["template_loads"], out["template_sensors"] = len(sc.loads), len(sc.sensors)
    M, C, K, B, S = _matrices(sc.model, sc.loads, sc.sensors)
    p = load_series(sc.loads, sc.t)
    dt = sc.model.dt
    acc = np.array([s.quantity == "acceleration" for s in sc.sensors])  # baselines: accelerations
    y = numpy_newmark(M, C, K, B, p, S, dt)
    out["template_max_rel_diff_numpy"] = rel_diff(y[acc], y_ref[acc])
    out["template_numpy_loop_ms"] = median_ms(lambda: numpy_newmark(M, C, K, B, p, S, dt), repeat)
    y = lsim_response(M, C, K, B, p, S, sc.t)
    out["template_max_rel_diff_lsim"] = rel_diff(y_ref[acc], y[acc])
    out["template_scipy_lsim_ms"] = median_ms(lambda: lsim_response(M, C, K, B, p, S, sc.t), repeat)
    # the difference is Newmark's period error of the stiff modes: it shrinks as dt² on a finer
    # grid (same loads, same lsim reference)
    from dataclasses import replace

    from tbmcal.model import modal_analysis
    from tbmcal.simulation import time_grid

    for f in (8, 32):
        fine = replace(sc.model, dt=dt / f)
        tf = time_grid(dt / f, float(sc.t[-1] - sc.t[0]), float(sc.t[0]))
        rf = Solver(fine, sc.loads, sc.sensors, tf, integrator="newmark").run()
        out[f"template_max_rel_diff_lsim_dt_over_{f}"] = rel_diff(rf.outputs[acc, ::f], y[acc])
    f_max = float(modal_analysis(sc.model).frequencies_hz.max())
    out["template_openseespy_ms"] = None
    out["template_openseespy_note"] = (
        "not run: the template's general-gauge springs (four-point couplings, mesh lines of "
        "action, inclined cylinders) have no zeroLength equivalent without rigid-link offset "
        "nodes"
    )
    out["template_lsim_note"] = (
        f"the template's modes reach {f_max:.0f} Hz (omega*dt = {2 * 3.14159 * f_max * dt:.0f} "
        "at dt = 0.005 s): template_max_rel_diff_lsim is Newmark's period error of those "
        "modes; it falls as dt² (template_max_rel_diff_lsim_dt_over_8, _32)"
    )
    return out


def worker_batch(repeat):
    """Batch of 16 parameter sets in one run_batch call (numba threads: the default)."""
    import numba
    import numpy as np

    from tbmcal.model.values import apply as apply_values
    from tbmcal.model.values import read as read_value
    from tbmcal.simulation import Solver

    model, loads, sensors, t = problem(False)
    solver = Solver(model, loads, sensors, t, integrator="newmark")
    rng = np.random.default_rng(0)
    names = [s.name for s in model.springs[:12]]
    sets = [
        apply_values(model, {n: read_value(model, n) * rng.uniform(0.7, 1.4) for n in names})
        for _ in range(16)
    ]
    res = solver.run_batch(sets)
    singles = [solver.run(m).outputs for m in sets[:3]]
    diff = max(rel_diff(r.outputs, s) for r, s in zip(res, singles, strict=False))
    return {
        "tbmcal_batch16_ms": median_ms(lambda: solver.run_batch(sets), repeat),
        "batch_threads": numba.get_num_threads(),
        "max_rel_diff_batch_vs_single": diff,
        "batch_all_ok": all(r.ok for r in res),
    }


def worker_compile():
    """Import, build and run once (compiles or loads the kernels); prints the seconds taken."""
    t0 = time.perf_counter()
    from tbmcal.simulation import Solver

    for nl in (False, True):
        model, loads, sensors, t = problem(nl)
        for integrator in ("newmark", "exact"):
            Solver(model, loads, sensors, t, integrator=integrator).run()
            Solver(model, loads, sensors, t, path="dense", integrator=integrator).run()
    return {"seconds": time.perf_counter() - t0}


def _spawn(kind, env_extra, repeat):
    env = dict(os.environ, **env_extra)
    for var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
        env.pop(var, None)  # only in the benchmark's own workers
    env["PYTHONPATH"] = HERE + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--worker", kind, "--repeat", str(repeat)],
        env=env,
        capture_output=True,
        text=True,
    )
    sys.stderr.write(proc.stderr)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {kind} failed (exit {proc.returncode})")
    return json.loads(proc.stdout.strip().splitlines()[-1])


ONE_THREAD = {
    "NUMBA_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--repeat", type=int, default=9, help="timed runs per measurement (>= 5)")
    ap.add_argument("--worker", choices=["single", "batch", "compile"], help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    repeat = max(5, args.repeat)
    if args.worker:
        fn = {
            "single": lambda: worker_single(repeat),
            "batch": lambda: worker_batch(repeat),
            "compile": worker_compile,
        }[args.worker]
        print(json.dumps(fn()))
        return 0
    with tempfile.TemporaryDirectory() as cache:
        log("compile (fresh process, empty NUMBA_CACHE_DIR) ...")
        cold = _spawn("compile", {**ONE_THREAD, "NUMBA_CACHE_DIR": cache}, repeat)["seconds"]
        log("cache load (fresh process, filled cache) ...")
        warm = [
            _spawn("compile", {**ONE_THREAD, "NUMBA_CACHE_DIR": cache}, repeat)["seconds"]
            for _ in range(3)
        ]
    log("single-threaded timings ...")
    res = _spawn("single", ONE_THREAD, repeat)
    log("batch timing ...")
    res.update(_spawn("batch", {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}, repeat))
    res["compile_s"] = cold
    res["cache_load_s"] = statistics.median(warm)
    lin = res["tbmcal_linear_ms"]
    res["speedup_vs_numpy"] = res["numpy_loop_ms"] / lin
    res["speedup_vs_lsim"] = res["scipy_lsim_ms"] / lin
    res["speedup_vs_openseespy"] = res["openseespy_ms"] / lin if res["openseespy_ms"] else None
    res["batch16_over_linear"] = res["tbmcal_batch16_ms"] / lin
    tlin = res["template_linear_ms"]
    res["template_speedup_vs_numpy"] = res["template_numpy_loop_ms"] / tlin
    res["template_speedup_vs_lsim"] = res["template_scipy_lsim_ms"] / tlin
    res["template_nonlinear_over_linear"] = res["template_nonlinear_ms"] / tlin
    res["repeat"] = repeat
    res["threads_note"] = (
        "single runs: worker with NUMBA_NUM_THREADS=1 and "
        "OMP/OPENBLAS/MKL_NUM_THREADS=1; batch: numba default threads, BLAS 1"
    )
    keys = [
        "dofs",
        "steps",
        "tbmcal_linear_ms",
        "tbmcal_nonlinear_ms",
        "tbmcal_batch16_ms",
        "numpy_loop_ms",
        "scipy_lsim_ms",
        "openseespy_ms",
        "speedup_vs_numpy",
        "speedup_vs_lsim",
        "speedup_vs_openseespy",
        "batch16_over_linear",
        "template_dofs",
        "template_steps",
        "template_linear_ms",
        "template_linear_modal_ms",
        "template_nonlinear_ms",
        "template_numpy_loop_ms",
        "template_scipy_lsim_ms",
        "template_openseespy_ms",
        "template_speedup_vs_numpy",
        "template_speedup_vs_lsim",
        "template_nonlinear_over_linear",
        "template_converged_ms",
        "template_converged_newmark_ms",
        "template_converged_over_newmark",
        "template_converged_rms_err_pct",
        "template_converged_newmark_rms_err_pct",
        "template_converged_speedup_vs_lsim",
        "template_converged_speedup_vs_numpy_newmark_dt_over_8",
        "template_nonlinear_converged_ms",
        "template_nonlinear_converged_newmark_ms",
        "template_nonlinear_converged_over_newmark",
        "template_nonlinear_converged_rms_err_pct",
        "template_nonlinear_converged_newmark_rms_err_pct",
        "compile_s",
        "cache_load_s",
    ]
    ordered = {k: res[k] for k in keys} | {k: v for k, v in sorted(res.items()) if k not in keys}
    if args.json:
        print(json.dumps(ordered, indent=1))
    else:
        for k, v in ordered.items():
            print(f"{k:32s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
