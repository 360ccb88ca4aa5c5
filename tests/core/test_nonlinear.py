"""Nonlinear path (backlash, time-varying mesh stiffness, mesh error) against solve_ivp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tbmcal.model import build_model
from tbmcal.simulation import Sensor, Solver, sine_load, time_grid

M, W, ZETA = 1.0, 2 * np.pi * 5.0, 0.02
K, C = M * W**2, 2 * ZETA * M * W
P0, FP = 4e-3 * M * W**2, 3.0  # force amplitude (4 mm static) and frequency
DURATION = 1.5
REF_DT = 1e-3  # the common grid the errors are compared on


def _reference(stiffness_force, max_step):
    """solve_ivp (DOP853, rtol 1e-10) of m x'' + c x' + F(x, t) = P0 sin(2π fp t)."""

    def rhs(t, y):
        p = P0 * np.sin(2 * np.pi * FP * t)
        return [y[1], (p - C * y[1] - stiffness_force(y[0], t)) / M]

    t = time_grid(REF_DT, DURATION)
    sol = solve_ivp(rhs, (0.0, DURATION), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-10,
                    atol=1e-14, max_step=max_step)  # fmt: skip
    assert sol.success
    return sol.y[0]


def _tbmcal(spring_extra, dt, path="auto", nonlinear=True):
    model = build_model(
        {
            "bodies": [{"name": "a", "mass": M, "dofs": ["x"]}],
            "springs": [
                {"name": "k1", "between": ["a.x", "ground"], "k": K, "c": C, **spring_extra}
            ],  # fmt: skip
            "dt": dt,
        }
    )
    assert model.is_nonlinear == nonlinear
    t = time_grid(dt, DURATION)
    r = Solver(model, [sine_load("p", {"a.x": 1.0}, P0, FP, t)],
               [Sensor("u", {"a.x": 1.0}, "displacement")], t, path=path).run()  # fmt: skip
    assert r.status == "ok", r.message
    step = int(round(REF_DT / dt))
    return r.output("u")[::step]


def _errors(spring_extra, ref, dts):
    scale = np.max(np.abs(ref))
    return [np.max(np.abs(_tbmcal(spring_extra, dt) - ref)) / scale for dt in dts]


def test_backlash_oscillator_converges_to_solve_ivp():
    b = 1.5e-3

    def force(x, t):
        return K * (x - b if x > b else (x + b if x < -b else 0.0))

    ref = _reference(force, max_step=1e-4)  # fine steps across the contact kinks
    assert np.max(np.abs(ref)) > 2 * b  # the clearance is crossed many times
    errs = _errors({"backlash": b}, ref, (1e-3, 5e-4, 2.5e-4))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 5e-3


def test_mesh_stiffness_oscillator_converges_second_order():
    eps, fm, ph = 0.3, 7.0, 20.0

    def force(x, t):
        return K * (1 + eps * np.cos(2 * np.pi * fm * t + np.radians(ph))) * x

    ref = _reference(force, max_step=1e-3)
    mesh = {"mesh": {"eps": eps, "frequency_hz": fm, "phase_deg": ph}}
    errs = _errors(mesh, ref, (1e-3, 5e-4, 2.5e-4))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), ratios
    assert errs[2] < 1e-3
    # the varying stiffness matters: a linear run with nominal k differs clearly
    lin = _tbmcal({}, 2.5e-4, nonlinear=False)
    assert np.max(np.abs(lin - ref)) / np.max(np.abs(ref)) > 50 * errs[2]


@pytest.mark.parametrize("eps", [0.0, 0.25])
def test_mesh_error_excitation(eps):
    amp, fe = 1e-3, 9.0

    def e(t):
        return amp * np.sin(2 * np.pi * fe * t + np.radians(10.0))

    def force(x, t):
        return K * (1 + eps * np.cos(2 * np.pi * 14.5 * t)) * (x - e(t))

    ref = _reference(force, max_step=1e-3)
    mesh = {
        "mesh": {
            "eps": eps,
            "frequency_hz": 14.5,
            "errors": [{"amplitude": amp, "frequency_hz": fe, "phase_deg": 10.0}],
        }
    }
    errs = _errors(mesh, ref, (1e-3, 5e-4))  # fmt: skip
    assert errs[0] > errs[1]
    assert errs[1] < 2e-3


def test_modal_nonlinear_equals_dense_nonlinear(h):
    extra = [
        {"name": "bl1", "between": ["b1.rz", "b2.rz"], "k": 3e3, "backlash": 2e-3,
         "mesh": {"eps": 0.2, "frequency_hz": 9.0, "phase_deg": 40.0}},
        {"name": "bl2", "gauge": {"b3.x": 1.0, "b3.rz": 0.4, "b4.y": -0.5}, "k": 2e3,
         "backlash": 1e-3, "mesh": {"eps": 0.1, "frequency_hz": 13.0,
                                    "errors": [{"amplitude": 2e-4, "frequency_hz": 13.0}]}},
    ]  # fmt: skip
    spec = h.chain_spec(
        n=5, damping={"rayleigh": {"alpha": 0.3, "beta": 2e-4}}, extra_springs=extra
    )
    model = build_model(spec)
    t = time_grid(model.dt, 3.0)
    loads = [sine_load("f1", {"b0.rz": 1.0}, 30.0, 2.0, t), sine_load("f2", {"b4.x": 1.0}, 40.0,
             5.0, t)]  # fmt: skip
    sensors = [Sensor("a", {"b2.rz": 1.0}), Sensor("d", {"b3.x": 1.0}, "displacement"),
               Sensor("v", {"b4.y": 1.0}, "velocity")]  # fmt: skip
    modal = Solver(model, loads, sensors, t).run()
    dense = Solver(model, loads, sensors, t, path="dense").run()
    assert modal.path == "modal" and dense.path == "dense"
    assert modal.ok and dense.ok
    scale = np.max(np.abs(dense.outputs), axis=1, keepdims=True)
    assert np.max(np.abs(modal.outputs - dense.outputs) / scale) < 1e-8
    # the backlash is actually engaged and released
    dl = Solver(model, loads, [Sensor("dbl", {"b1.rz": 1.0, "b2.rz": -1.0}, "displacement")],
                t).run().output("dbl")  # fmt: skip
    assert np.any(np.abs(dl) < 2e-3) and np.any(np.abs(dl) > 2e-3)
