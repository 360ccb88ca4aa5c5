"""Textbook example, order of accuracy, energy conservation and conditional stability."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.simulation import Load, Sensor, Solver, sine_load, stability_limit, time_grid

# Chopra, Dynamics of Structures, Example 5.4 (average acceleration), u in inches
CHOPRA_T = np.round(np.arange(1, 11) * 0.1, 10)
CHOPRA_U = [0.0437, 0.2326, 0.6121, 1.0825, 1.4309, 1.4231, 0.9622, 0.1908, -0.6044, -1.1442]
# The book rounds its intermediate values; full-precision arithmetic gives 1.42305, -0.60434 and
# -1.14412 at t = 0.6, 0.9 and 1.0 s, one unit off in the 4th decimal. Those three are checked
# against the independent recurrence below instead.
CHOPRA_UNCONFIRMED = {0.6, 0.9, 1.0}


def newmark_scalar(m, c, k, p, dt, beta, gamma):
    """Chopra Table 5.4.2, the incremental form, written independently of tbmcal."""
    u, v, a = 0.0, 0.0, p[0] / m
    kh = k + gamma / (beta * dt) * c + m / (beta * dt**2)
    ca = m / (beta * dt) + gamma / beta * c
    cb = m / (2 * beta) + dt * (gamma / (2 * beta) - 1) * c
    out = [u]
    for i in range(len(p) - 1):
        du = (p[i + 1] - p[i] + ca * v + cb * a) / kh
        dv = gamma / (beta * dt) * du - gamma / beta * v + dt * (1 - gamma / (2 * beta)) * a
        da = du / (beta * dt**2) - v / (beta * dt) - a / (2 * beta)
        u, v, a = u + du, v + dv, a + da
        out.append(u)
    return np.array(out)


def _chopra(h, beta):
    m, k, c, dt = 0.2533, 10.0, 0.1592, 0.1
    model = h.sdof(integrator="newmark", m=m, k=k, c=c, dt=dt, beta=beta)
    t = time_grid(dt, 1.0)
    p = np.where(t <= 0.6 + 1e-12, 10.0 * np.sin(np.pi * t / 0.6), 0.0)
    r = Solver(model, [Load("p", t, p, gauge={"a.x": 1.0})],
               [Sensor("u", {"a.x": 1.0}, "displacement")], t).run()  # fmt: skip
    assert r.status == "ok"
    return t, r.output("u"), newmark_scalar(m, c, k, p, dt, beta, 0.5)


def test_chopra_example_average_acceleration(h):
    t, u, ref = _chopra(h, 0.25)
    np.testing.assert_allclose(u, ref, rtol=1e-12, atol=1e-14)
    confirmed = 0
    for tt, pub in zip(CHOPRA_T, CHOPRA_U, strict=True):
        i = int(round(tt / 0.1))
        if tt in CHOPRA_UNCONFIRMED:
            assert abs(u[i] - pub) <= 1.5e-4  # last digit differs by the book's rounding
            assert round(u[i], 4) != pub
        else:
            assert round(u[i], 4) == pub
            confirmed += 1
    assert confirmed == 7


def test_linear_acceleration_variant(h):
    t, u, ref = _chopra(h, 1.0 / 6.0)
    np.testing.assert_allclose(u, ref, rtol=1e-12, atol=1e-14)
    # differs from average acceleration, so the beta actually reaches the kernel
    assert abs(u[5] - 1.4309) > 0.01


def _harmonic_error(h, dt, beta, gamma):
    m, k, zeta, p0 = 1.0, (2 * np.pi * 2.0) ** 2, 0.02, 1.0
    w = np.sqrt(k)
    model = h.sdof(integrator="newmark", m=m, k=k, c=2 * zeta * w, dt=dt, beta=beta, gamma=gamma)
    t = time_grid(dt, 2.0)
    r = Solver(model, [sine_load("p", {"a.x": 1.0}, p0, 3.1, t)],
               [Sensor("u", {"a.x": 1.0}, "displacement")], t).run()  # fmt: skip
    exact = h.harmonic_response(t, w, zeta, k, p0, 2 * np.pi * 3.1)
    return np.max(np.abs(r.output("u") - exact))


def test_second_order_convergence_average_acceleration(h):
    errs = [_harmonic_error(h, dt, 0.25, 0.5) for dt in (4e-3, 2e-3, 1e-3)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.7) & (ratios < 4.3)), ratios


def test_first_order_convergence_with_numerical_damping(h):
    gamma = 0.6
    beta = (gamma + 0.5) ** 2 / 4
    errs = [_harmonic_error(h, dt, beta, gamma) for dt in (2e-3, 1e-3, 5e-4)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), ratios


@pytest.mark.parametrize("path", ["modal", "dense"])
def test_energy_conserved_without_damping(h, path):
    spec = h.chain_spec(n=3, dt=2e-3)
    from tbmcal.model import build_model

    model = build_model({**spec, "integrator": "newmark"})
    n = model.n_dofs
    t = time_grid(model.dt, 4.0)
    rng = np.random.default_rng(3)
    f = rng.normal(size=n)
    loads = [Load(f"p{i}", t, np.full(t.size, f[i]), gauge={d: 1.0})
             for i, d in enumerate(model.dof_names)]  # fmt: skip
    sens = [Sensor(f"u{i}", {d: 1.0}, "displacement") for i, d in enumerate(model.dof_names)]
    sens += [Sensor(f"v{i}", {d: 1.0}, "velocity") for i, d in enumerate(model.dof_names)]
    r = Solver(model, loads, sens, t, path=path).run()
    assert r.status == "ok" and r.path == path
    M, _, K = model.matrices()
    us = np.linalg.solve(K, f)
    u = r.outputs[:n] - us[:, None]
    v = r.outputs[n:]
    energy = 0.5 * np.einsum("it,ij,jt->t", v, M, v) + 0.5 * np.einsum("it,ij,jt->t", u, K, u)
    assert energy[0] > 0
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-12


def test_central_difference_beyond_limit_diverges_with_status(h):
    assert stability_limit(0.0, 0.5) == pytest.approx(2.0)
    assert stability_limit(0.25, 0.5) == np.inf
    m, dt = 1.0, 2e-3
    w = 4.0 / dt  # omega*dt = 4 > 2
    model = h.sdof(integrator="newmark", m=m, k=w**2, dt=dt, beta=0.0)
    t = time_grid(dt, 1.0)
    r = Solver(model, [sine_load("p", {"a.x": 1.0}, 1.0, 5.0, t)],
               [Sensor("u", {"a.x": 1.0}, "displacement")], t).run()  # fmt: skip
    assert r.status == "diverged" and not r.ok
    assert "stability limit" in r.message and "2" in r.message
    assert r.failed_at_s is not None and 0 < r.failed_at_s < 1.0


def test_central_difference_below_limit_is_stable(h):
    dt = 2e-3
    w = 1.9 / dt
    model = h.sdof(integrator="newmark", m=1.0, k=w**2, dt=dt, beta=0.0)
    t = time_grid(dt, 1.0)
    r = Solver(model, [sine_load("p", {"a.x": 1.0}, 1.0, 5.0, t)],
               [Sensor("u", {"a.x": 1.0}, "displacement")], t).run()  # fmt: skip
    assert r.status == "ok"
    assert np.max(np.abs(r.output("u"))) < 10.0 / w**2
