"""Newmark (average acceleration) against closed-form SDOF and 2-DOF responses."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.simulation import Load, Sensor, Solver, sine_load, time_grid

DT = 2.5e-4
DURATION = 3.0


def _run(model, loads, sensors, t, **kw):
    r = Solver(model, loads, sensors, t, **kw).run()
    assert r.status == "ok", r.message
    return r


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_sdof_free_vibration(h, zeta):
    """A constant load from rest is free vibration about the static deflection."""
    m, k, p0 = 2.0, 800.0, 5.0
    w = np.sqrt(k / m)
    model = h.sdof(m=m, k=k, c=2 * zeta * m * w, dt=DT)
    t = time_grid(DT, DURATION)
    ld = Load("p", t, np.full(t.size, p0), gauge={"a.x": 1.0})
    sens = [Sensor("u", {"a.x": 1.0}, "displacement"), Sensor("a", {"a.x": 1.0})]
    r = _run(model, [ld], sens, t)
    exact = h.step_response(t, w, zeta, p0 / k)
    tol = h.period_error_bound(w, DT, DURATION, p0 / k) + 1e-12
    assert np.max(np.abs(r.output("u") - exact)) < tol
    # acceleration from the equation of motion with the exact displacement and velocity
    assert r.output("a")[0] == pytest.approx(p0 / m, rel=1e-12)
    if zeta == 0.0:
        assert np.max(r.output("u")) == pytest.approx(2 * p0 / k, rel=1e-5)


@pytest.mark.parametrize("zeta", [0.0, 0.03])
@pytest.mark.parametrize("ratio", [0.5, 1.7])
def test_sdof_forced_harmonic_with_transient(h, zeta, ratio):
    m, k, p0 = 2.0, 800.0, 3.0
    w = np.sqrt(k / m)
    omega = ratio * w
    model = h.sdof(m=m, k=k, c=2 * zeta * m * w, dt=DT)
    t = time_grid(DT, DURATION)
    ld = sine_load("p", {"a.x": 1.0}, p0, omega / (2 * np.pi), t)
    r = _run(model, [ld], [Sensor("u", {"a.x": 1.0}, "displacement")], t)
    exact = h.harmonic_response(t, w, zeta, k, p0, omega)
    amp = np.max(np.abs(exact))
    wmax = max(w, omega)
    tol = h.period_error_bound(wmax, DT, DURATION, amp)
    err = np.max(np.abs(r.output("u") - exact))
    assert err < tol
    assert err < 1e-4 * amp


@pytest.mark.parametrize("zeta", [0.0, 0.04])
def test_two_dof_free_vibration_modal_solution(h, zeta):
    m1, m2, k1, k2 = 3.0, 1.0, 3000.0, 1000.0
    w, phi = h.two_dof_modes(m1, m2, k1, k2)
    damping = {"modal_zeta": zeta} if zeta else None
    model = h.two_dof(m1, m2, k1, k2, dt=DT, damping=damping)
    t = time_grid(DT, DURATION)
    f = np.array([0.0, 4.0])  # constant force on b
    ld = Load("p", t, np.full(t.size, 4.0), gauge={"b.x": 1.0})
    sens = [Sensor("ua", {"a.x": 1.0}, "displacement"), Sensor("ub", {"b.x": 1.0}, "displacement")]
    r = _run(model, [ld], sens, t)
    q = np.array([h.step_response(t, w[j], zeta, phi[:, j] @ f / w[j] ** 2) for j in range(2)])
    exact = phi @ q
    amp = np.max(np.abs(exact))
    tol = h.period_error_bound(w.max(), DT, DURATION, amp)
    assert np.max(np.abs(r.output("ua") - exact[0])) < tol
    assert np.max(np.abs(r.output("ub") - exact[1])) < tol


def test_two_dof_forced_modal_solution(h):
    m1, m2, k1, k2, zeta = 3.0, 1.0, 3000.0, 1000.0, 0.02
    w, phi = h.two_dof_modes(m1, m2, k1, k2)
    model = h.two_dof(m1, m2, k1, k2, dt=DT, damping={"modal_zeta": zeta})
    t = time_grid(DT, DURATION)
    omega = 2 * np.pi * 4.0
    loads = [sine_load("pa", {"a.x": 1.0}, 2.0, 4.0, t), sine_load("pb", {"b.x": 1.0}, 5.0, 4.0, t)]
    sens = [Sensor("ua", {"a.x": 1.0}, "displacement"), Sensor("ub", {"b.x": 1.0}, "displacement")]
    r = _run(model, loads, sens, t)
    f = np.array([2.0, 5.0])
    q = np.array(
        [h.harmonic_response(t, w[j], zeta, w[j] ** 2, phi[:, j] @ f, omega) for j in range(2)]
    )
    exact = phi @ q
    amp = np.max(np.abs(exact))
    tol = h.period_error_bound(w.max(), DT, DURATION, amp)
    assert np.max(np.abs(r.output("ua") - exact[0])) < tol
    assert np.max(np.abs(r.output("ub") - exact[1])) < tol
    assert np.max(np.abs(r.output("ub") - exact[1])) < 1e-3 * amp
