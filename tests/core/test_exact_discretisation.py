"""The exact (first-order-hold) integrator: kernel against its numpy twin, closed-form SDOF
responses, the linear template against an exact discretisation written here (scipy's
cont2discrete 'foh', not tbmcal's kernel), and the template configs converged at their step."""

from __future__ import annotations

import copy
import os
import warnings

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim

from tbmcal.app.scenario import build_scenario
from tbmcal.config import load_config
from tbmcal.kernels import exact as ek
from tbmcal.kernels import exact_ref as er
from tbmcal.kernels import foh
from tbmcal.model import build_model
from tbmcal.model.values import apply as apply_values
from tbmcal.simulation import Load, Sensor, Solver, load_matrix, load_series, sine_load, time_grid
from tbmcal.simulation.sensors import output_matrices

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARGS = ("coef", "Ba", "Bb", "p_in", "n_sub", "coefN", "nl_idx", "Gx", "Ga", "Gb", "nl_k", "nl_eps",
        "nl_omega", "nl_phase", "nl_b", "nl_err", "t0", "dt", "Cx", "Dp", "Dn")  # fmt: skip
MESH = {"eps": 0.3, "frequency_hz": 9.0, "phase_deg": 20.0,
        "errors": [{"amplitude": 2e-4, "frequency_hz": 3.0}]}  # fmt: skip


def _small_problem(h, damping, nonlinear, n_sub=3, seed=3):
    """A 6-body chain (18 DOFs) with loads sampled n_sub times finer than the model step."""
    extra = ()
    if nonlinear:
        extra = (
            {"name": "gap", "between": ["b2.x", "b3.x"], "k": 4e3, "backlash": 2e-3, "mesh": MESH},
            {"name": "mesh", "between": ["b4.rz", "b5.rz"], "k": 3e3, "mesh": MESH},
        )  # fmt: skip
    spec = h.chain_spec(n=6, damping=damping, dt=4e-3, extra_springs=extra)
    if damping is None:  # per-spring dampers: non-classical, the complex-mode path
        for i, s in enumerate(spec["springs"]):
            s["c"] = 2.0 + 3.0 * (i % 4)
    model = build_model(spec)
    t = time_grid(model.dt, 2.0)
    tf = time_grid(model.dt / n_sub, 2.0)
    rng = np.random.default_rng(seed)
    loads = [
        sine_load("fx", {"b0.x": 1.0}, 40.0, 3.0, tf),
        Load("noise", tf, 20 * rng.normal(size=tf.size), gauge={"b4.y": 1.0, "b1.rz": 0.3}),
        Load("ag", tf, 0.5 * np.sin(2 * np.pi * 2.2 * tf), base="x"),
    ]
    sensors = [
        Sensor("acc", {"b1.x": 1.0}),
        Sensor("acc_rel", {"b3.y": 1.0}, relative=True),
        Sensor("vel", {"b2.y": 1.0}, "velocity"),
        Sensor("disp", {"b5.rz": 1.0, "b4.x": -0.5}, "displacement"),
    ]
    return model, loads, sensors, t


def _kernel_args(solver, model):
    a = solver._prepare(model, 1.0)
    assert a.integrator == "exact"
    g = dict(a.args)
    g.update(p_in=solver.p_in, n_sub=solver.input_substeps, nl_err=solver.nl_err,
             t0=float(solver.t[0]), dt=model.dt)  # fmt: skip
    return a.path, {k: g[k] for k in ARGS}


def _close(a, b, rtol=1e-9):
    scale = np.max(np.abs(b), axis=0, keepdims=True)
    assert np.all(scale > 0)
    assert np.max(np.abs(a - b) / scale) < rtol


@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize(
    "damping, path",
    [({"rayleigh": {"alpha": 0.4, "beta": 3e-4}}, "modal"), (None, "dense")],
)
def test_exact_kernel_matches_numpy_twin(h, damping, path, nonlinear):
    model, loads, sensors, t = _small_problem(h, damping, nonlinear)
    solver = Solver(model, loads, sensors, t)
    assert solver.input_substeps == 3
    got, args = _kernel_args(solver, model)
    assert got == path
    y1, y2 = np.zeros((t.size, len(sensors))), np.zeros((t.size, len(sensors)))
    st1 = ek.exact_run(*args.values(), y1)
    st2 = er.exact_run_numpy(*args.values(), y2)
    assert tuple(st1) == tuple(st2) == (ek.OK, t.size)
    _close(y1, y2)


def test_exact_kernel_reports_divergence_where_its_twin_does(h):
    """A block made unstable (Φ × 1.2) blows up past the kernel's first chunks of steps."""
    model, loads, sensors, t = _small_problem(h, None, False)
    t = time_grid(model.dt, 4.0)
    solver = Solver(model, loads, sensors, t)
    _, args = _kernel_args(solver, model)
    args["coef"] = args["coef"].copy()
    args["coef"][:4, 0] *= 1.2
    y1, y2 = np.zeros((t.size, len(sensors))), np.zeros((t.size, len(sensors)))
    st1 = ek.exact_run(*args.values(), y1)
    st2 = er.exact_run_numpy(*args.values(), y2)
    assert tuple(st1) == tuple(st2) and st1[0] == ek.DIVERGED
    assert 2 * ek.CHUNK < st1[1] < t.size


def test_exact_batch_matches_twin_and_single_runs(h):
    model, loads, sensors, t = _small_problem(h, None, True)
    solver = Solver(model, loads, sensors, t)
    sets = [model, apply_values(model, {"k1x": 6e3, "gap": 5e3}), apply_values(model, {"g2": 9e2})]
    singles = [solver.run(m) for m in sets]
    batch = solver.run_batch(sets)
    for s, b in zip(singles, batch, strict=True):
        assert s.ok and b.ok and b.integrator == "exact" and b.path == "dense"
        np.testing.assert_allclose(
            b.outputs, s.outputs, rtol=0, atol=1e-12 * np.abs(s.outputs).max()
        )
    stacked = [_kernel_args(solver, m)[1] for m in sets]
    shared = ("p_in", "n_sub", "nl_err", "t0", "dt")
    args = {k: stacked[0][k] if k in shared else np.stack([s[k] for s in stacked]) for k in ARGS}
    y1, y2 = np.zeros((3, t.size, len(sensors))), np.zeros((3, t.size, len(sensors)))
    st1, st2 = np.zeros((3, 2), np.int64), np.zeros((3, 2), np.int64)
    ek.exact_run_batch(*args.values(), y1, st1)
    er.exact_run_batch_numpy(*args.values(), y2, st2)
    np.testing.assert_array_equal(st1, st2)
    for i in range(3):
        _close(y1[i], y2[i])
    assert not np.allclose(y1[0], y1[1])


def test_modal_and_complex_paths_agree_on_a_classical_model(h):
    model, loads, sensors, t = _small_problem(h, {"modal_zeta": 0.03}, True)
    modal = Solver(model, loads, sensors, t).run()
    dense = Solver(model, loads, sensors, t, path="dense").run()
    assert modal.path == "modal" and dense.path == "dense" and modal.ok and dense.ok
    _close(modal.outputs.T, dense.outputs.T, rtol=1e-8)


def test_coefficients_match_scipy_foh():
    """The closed-form (complex) and block-exponential (modal) coefficients are scipy's FOH."""
    h = 3e-3
    for k, c in ((400.0, 0.0), (2.5e5, 30.0), (0.0, 0.0), (100.0, 20.0), (1e8, 1e3)):
        A = np.array([[0.0, 1.0], [-k, -c]])
        b = np.array([[0.0], [1.0]])
        Ad, Bd, _, _, _ = cont2discrete((A, b, np.eye(2), np.zeros((2, 1))), h, method="foh")
        coef = foh.modal_coefficients(np.array([k]), np.array([c]), h)[:, 0]
        Phi, g0, g1 = coef[0:4].reshape(2, 2), coef[[4, 6]], coef[[8, 10]]
        # scipy's foh state is ξ = x − Γ1 u: Ad = Φ, Bd = Γ0 + Φ Γ1 (its output adds Γ1 u)
        np.testing.assert_allclose(Phi, Ad, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(g0 + Phi @ g1, Bd[:, 0], rtol=1e-9, atol=1e-16)
    for lam in (-2.0 + 300.0j, -0.01 + 1e-4j, -50.0 + 0.0j, -1e-6 + 2.0j):
        coef = foh.complex_coefficients(np.array([lam]), h)[:, 0]
        A = np.array([[lam.real, -lam.imag], [lam.imag, lam.real]])
        Ad, Bd, _, _, _ = cont2discrete((A, np.eye(2), np.eye(2), np.zeros((2, 2))), h, "foh")
        Phi, g0, g1 = (coef[4 * i : 4 * i + 4].reshape(2, 2) for i in range(3))
        np.testing.assert_allclose(Phi, Ad, rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(g0 + Phi @ g1, Bd, rtol=1e-8, atol=1e-15)


def test_damping_coupled_groups_are_scipys_connected_components():
    from scipy.sparse.csgraph import connected_components

    from tbmcal.simulation.exact_args import _coupled_groups

    rng = np.random.default_rng(5)
    for n, density in ((1, 0.0), (7, 0.0), (12, 0.08), (30, 0.05), (56, 0.02), (9, 1.0)):
        a = rng.random((n, n)) < density
        a = a | a.T | np.eye(n, dtype=bool)
        count, labels = connected_components(a, directed=False)
        expected = [np.flatnonzero(labels == k) for k in range(count)]
        got = _coupled_groups(a)
        assert len(got) == count
        for g, e in zip(got, expected, strict=True):
            np.testing.assert_array_equal(g, e)


# -- closed-form SDOF responses at a coarse step (ω·dt = 2) -----------------------------------
M1, K1, ZETA = 2.0, 800.0, 0.04
W1 = np.sqrt(K1 / M1)
DT_COARSE = 2.0 / W1


def _sdof_run(h, load, t, quantity="displacement"):
    model = h.sdof(m=M1, k=K1, c=2 * ZETA * np.sqrt(K1 * M1), dt=DT_COARSE)
    r = Solver(model, [load], [Sensor("s", {"a.x": 1.0}, quantity)], t).run()
    assert r.ok and r.integrator == "exact"
    return r.output("s")


def test_step_load_is_exact_at_a_coarse_step(h):
    t = time_grid(DT_COARSE, 3.0)
    load = Load("p", t, np.full(t.size, 50.0), gauge={"a.x": 1.0})
    u = _sdof_run(h, load, t)
    ref = h.step_response(t, W1, ZETA, 50.0 / K1)
    assert np.max(np.abs(u - ref)) < 1e-10 * np.max(np.abs(ref))
    a = _sdof_run(h, load, t, "acceleration")  # a = (p − c v − k u)/m exactly, a(0) = p/m
    assert a[0] == pytest.approx(50.0 / M1, rel=1e-12)


def test_ramp_load_is_exact_at_a_coarse_step(h):
    t = time_grid(DT_COARSE, 3.0)
    rate = 40.0
    u = _sdof_run(h, Load("p", t, rate * t, gauge={"a.x": 1.0}), t)
    wd = W1 * np.sqrt(1 - ZETA**2)
    ref = rate / K1 * (t - 2 * ZETA / W1 + np.exp(-ZETA * W1 * t) * (
        2 * ZETA / W1 * np.cos(wd * t) - (1 - 2 * ZETA**2) / wd * np.sin(wd * t)))  # fmt: skip
    assert np.max(np.abs(u - ref)) < 1e-10 * np.max(np.abs(ref))


def test_harmonic_load_sampled_finely_is_integrated_on_its_own_grid(h):
    """A coarse model step (ω·dt = 2, Newmark's period error 33 %) with the load given at
    dt/32: the exact integrator takes the load's own grid and matches the closed form."""
    t = time_grid(DT_COARSE, 4.0)
    tf = time_grid(DT_COARSE / 32, 4.0)
    load = sine_load("p", {"a.x": 1.0}, 30.0, 0.8 * W1 / (2 * np.pi), tf)
    u = _sdof_run(h, load, t)
    ref = h.harmonic_response(t, W1, ZETA, K1, 30.0, 0.8 * W1)
    assert np.max(np.abs(u - ref)) < 2e-3 * np.max(np.abs(ref))
    model = h.sdof(m=M1, k=K1, c=2 * ZETA * np.sqrt(K1 * M1), dt=DT_COARSE, integrator="newmark")
    nm = Solver(model, [load], [Sensor("s", {"a.x": 1.0}, "displacement")], t).run()
    assert np.max(np.abs(nm.output("s") - ref)) > 0.1 * np.max(np.abs(ref))


def test_integrator_key_and_its_errors(h):
    from tbmcal.exceptions import ConfigError

    assert h.sdof().integrator == "exact"
    assert h.sdof(integrator="newmark").integrator == "newmark"
    with pytest.raises(ConfigError, match="integrator") as exc:
        h.sdof(integrator="exakt")
    assert "model.integrator" in str(exc.value) and "exact" in str(exc.value)


# -- the templates -----------------------------------------------------------------------------
LINEAR_MESH = {"backlash_m": 0.0, "mesh_eps": 0.0, "mesh_error_pinion_m": 0.0,
               "mesh_error_ring_m": 0.0, "mesh_error_profile_m": 0.0}  # fmt: skip


def _scenario(name, dt=None, params=None):
    cfg = load_config(os.path.join(ROOT, "configs", name))
    data = copy.deepcopy(dict(cfg.data))
    if dt is not None:
        data["model"]["dt"] = dt
    if params:
        data["model"]["parameters"] = {**(data["model"].get("parameters") or {}), **params}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_scenario(cfg.with_data(data))


def _foh_reference(sc, n_sub=1):
    """An exact discretisation written for the test: scipy's cont2discrete 'foh' of the
    first-order system x = [u; u̇] and dlsim at dt / n_sub, on the scenario's loads (piecewise
    linear on that input grid: the loads' own resolution, as the exact integrator takes them),
    outputs as the sensors read them, every n_sub-th sample (the model grid)."""
    m = sc.model
    M, C, K = m.matrices()
    B = load_matrix(m, sc.loads)
    S, kind, D = output_matrices(m, sc.sensors, sc.loads)
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    Bs = np.vstack([np.zeros((n, B.shape[1])), Mi @ B])
    Cs = np.zeros((len(kind), 2 * n))
    Ds = D.copy()
    for o, q in enumerate(kind):
        if q == 2:
            Cs[o, :n] = S[o]
        elif q == 1:
            Cs[o, n:] = S[o]
        else:
            Cs[o] = S[o] @ np.hstack([-Mi @ K, -Mi @ C])
            Ds[o] += S[o] @ Mi @ B
    sysd = cont2discrete((A, Bs, Cs, Ds), m.dt / n_sub, method="foh")
    t_in = sc.t[0] + np.arange((sc.t.size - 1) * n_sub + 1) * (m.dt / n_sub)
    _, y, _ = dlsim(sysd, load_series(sc.loads, t_in))
    return y.T[:, ::n_sub]


def _rms(y, t):
    steady = t >= t[0] + 2.0  # after the loads' 1 s ramp
    return np.sqrt(np.mean(y[:, steady] ** 2, axis=1))


def test_linear_template_matches_an_independent_exact_discretisation():
    sc = _scenario("tbm_main_drive.yaml", params=LINEAR_MESH)
    assert not sc.model.is_nonlinear and sc.model.dt == 0.005
    r = sc.solver().run()
    assert r.ok and r.integrator == "exact" and r.path == "dense"
    assert r.input_substeps == 11  # the generator's 2048 Hz loads on a 5 ms grid: 0.45 ms
    ref = _foh_reference(sc, r.input_substeps)
    err = _rms(r.outputs, sc.t) / _rms(ref, sc.t) - 1
    assert np.max(np.abs(err)) < 0.01, dict(zip(r.names, np.round(100 * err, 3), strict=True))
    scale = np.max(np.abs(ref), axis=1)
    assert np.max(np.max(np.abs(r.outputs - ref), axis=1) / scale) < 1e-6


@pytest.mark.parametrize("params", [LINEAR_MESH, None])
def test_exact_kernel_matches_numpy_twin_on_the_template(params):
    """The kernel and its twin on the template's own arrays (56 complex blocks, 14 loads on
    11 input steps per model step, 8 meshes), over its first 2 s."""
    sc = _scenario("tbm_main_drive.yaml", params=params)
    solver = sc.solver()
    _, args = _kernel_args(solver, sc.model)
    nt = 400  # the first 2 s
    args["p_in"] = args["p_in"][: (nt - 1) * args["n_sub"] + 1]
    args["nl_err"] = args["nl_err"][:nt]
    y1, y2 = np.zeros((nt, len(sc.sensors))), np.zeros((nt, len(sc.sensors)))
    st1 = ek.exact_run(*args.values(), y1)
    st2 = er.exact_run_numpy(*args.values(), y2)
    assert tuple(st1) == tuple(st2) == (ek.OK, nt)
    _close(y1[1:], y2[1:])


def _converged(name):
    sc = _scenario(name)
    fine = _scenario(name, dt=sc.model.dt / 8)
    r, rf = sc.solver().run(), fine.solver().run()
    assert r.ok and rf.ok and r.integrator == "exact"
    err = _rms(r.outputs, sc.t) / _rms(rf.outputs, fine.t) - 1
    return dict(zip(r.names, np.round(100 * err, 3), strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tbm_main_drive.yaml", "tbm_reduced.yaml"])
def test_template_config_as_shipped_is_converged_at_its_step(name):
    """The config as shipped: every sensor RMS within 3 % of the same config at dt/8 (measured
    at most 0.23 %). The generator's loads reach the solver on their own 2048 Hz grid, the same
    history at both steps; resampled onto the 5 ms grid first, their 60-80 Hz content would be
    lost to any integrator (cutterhead axial about -45 %)."""
    err = _converged(name)
    assert max(abs(v) for v in err.values()) < 3.0, err


def test_check_time_step_agrees_with_the_integrator():
    from tbmcal.exceptions import TimeStepWarning
    from tbmcal.simulation import check_time_step

    freqs = np.array([5.0, 59.0, 82.0, 400.0])
    with pytest.warns(TimeStepWarning, match="period error"):
        check_time_step(freqs, 0.005, 100.0, integrator="newmark")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_time_step(freqs, 0.005, 100.0, integrator="exact")  # no period error
    with pytest.warns(TimeStepWarning, match="Nyquist"):
        check_time_step(freqs, 0.005, 500.0, integrator="exact")  # 400 Hz above 1/(2 dt) = 100 Hz
    with pytest.raises(ValueError, match="integrator"):
        check_time_step(freqs, 0.005, 100.0, integrator="rk4")


def test_result_and_solver_say_which_integrator_ran(h):
    model = h.sdof(dt=0.01)
    t = time_grid(model.dt, 1.0)
    tf = time_grid(model.dt / 4, 1.0)
    load = sine_load("p", {"a.x": 1.0}, 1.0, 2.0, tf)
    s = Solver(model, [load], [Sensor("a", {"a.x": 1.0})], t)
    r = s.run()
    assert (r.integrator, r.input_substeps) == ("exact", 4)
    info = s.integrator_info()
    assert info["integrator"] == "exact" and info["input_substeps"] == 4
    assert info["input_step_s"] == pytest.approx(0.0025)
    s = Solver(model, [load], [Sensor("a", {"a.x": 1.0})], t, integrator="newmark")
    r = s.run()
    assert (r.integrator, r.input_substeps) == ("newmark", 1)
    assert s.integrator_info() | {"note": ""} == {
        "integrator": "newmark", "dt_s": 0.01, "beta": 0.25, "gamma": 0.5, "note": ""
    }  # fmt: skip
