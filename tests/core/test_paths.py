"""Modal fast path against the dense path; base excitation; path choice; modal truncation."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.model import build_model
from tbmcal.simulation import Load, Sensor, Solver, sine_load, time_grid


def _loads_and_sensors(model, t):
    rng = np.random.default_rng(11)
    loads = [
        sine_load("fx", {"b0.x": 1.0}, 50.0, 3.0, t),
        sine_load("fg", {"b2.x": 0.7, "b3.rz": 0.2}, 20.0, 7.5, t, phase_deg=30.0),
        Load("noise", t, rng.normal(size=t.size), gauge={"b4.y": 1.0}),
        Load("ag", t, 0.5 * np.sin(2 * np.pi * 2.2 * t), base="x"),
    ]
    sensors = [
        Sensor("acc_abs", {"b1.x": 1.0}),
        Sensor("acc_rel", {"b1.x": 1.0}, relative=True),
        Sensor("acc_gauge", {"b5.x": 1.0, "b5.rz": 0.8}),
        Sensor("vel", {"b2.y": 1.0}, "velocity"),
        Sensor("disp", {"b3.rz": 1.0}, "displacement"),
        Sensor("disp_gauge", {"b4.x": 1.0, "b3.x": -1.0}, "displacement"),
    ]
    return loads, sensors


def _rel_diff(a, b):
    scale = np.max(np.abs(b), axis=1, keepdims=True)
    return float(np.max(np.abs(a - b) / scale))


@pytest.mark.parametrize(
    "damping", [{"rayleigh": {"alpha": 0.4, "beta": 3e-4}}, {"modal_zeta": 0.03}]
)
def test_modal_equals_dense(h, damping):
    model = build_model(h.chain_spec(n=6, damping=damping))
    t = time_grid(model.dt, 3.0)
    loads, sensors = _loads_and_sensors(model, t)
    auto = Solver(model, loads, sensors, t).run()
    dense = Solver(model, loads, sensors, t, path="dense").run()
    assert auto.path == "modal" and dense.path == "dense"
    assert auto.status == dense.status == "ok"
    assert _rel_diff(auto.outputs, dense.outputs) < 1e-9


def test_base_excitation_absolute_vs_relative_and_equivalent_forces(h):
    model = build_model(h.chain_spec(n=4, damping={"rayleigh": {"alpha": 0.2, "beta": 1e-4}}))
    t = time_grid(model.dt, 2.0)
    ag = 0.8 * np.sin(2 * np.pi * 3.0 * t) + 0.3 * np.sin(2 * np.pi * 11.0 * t)
    sensors = [
        Sensor("abs", {"b2.x": 1.0}),
        Sensor("rel", {"b2.x": 1.0}, relative=True),
        Sensor("abs_y", {"b2.y": 1.0}),
        Sensor("u", {"b2.x": 1.0}, "displacement"),
    ]
    r = Solver(model, [Load("ag", t, ag, base="x")], sensors, t).run()
    np.testing.assert_allclose(r.output("abs") - r.output("rel"), ag, atol=1e-12)
    # a y sensor sees no x base acceleration directly
    assert np.max(np.abs(r.output("abs_y"))) < np.max(np.abs(r.output("rel")))
    # the same relative motion from forces -m_i a_g on every x DOF
    m = model.mass_diagonal()
    forces = [Load(f"f{i}", t, -m[i] * ag, gauge={d: 1.0})
              for i, d in enumerate(model.dof_names) if d.endswith(".x")]  # fmt: skip
    rf = Solver(model, forces, sensors, t).run()
    np.testing.assert_allclose(
        rf.output("u"), r.output("u"), rtol=0, atol=1e-12 * np.max(np.abs(r.output("u")))
    )
    np.testing.assert_allclose(rf.output("abs"), r.output("rel"), atol=1e-10)


def test_non_classical_damping_takes_dense_path(h):
    spec = h.chain_spec(n=4, damping={"rayleigh": {"alpha": 0.2, "beta": 1e-4}})
    spec["springs"][0]["c"] = 40.0  # one dashpot: C no longer diagonal in the modes
    model = build_model(spec)
    t = time_grid(model.dt, 1.0)
    loads, sensors = [sine_load("f", {"b0.x": 1.0}, 10.0, 4.0, t)], [Sensor("a", {"b3.x": 1.0})]
    r = Solver(model, loads, sensors, t).run()
    assert r.path == "dense" and r.ok
    with pytest.raises(ValueError, match="classical damping"):
        Solver(model, loads, sensors, t, path="modal").run()
    # proportional spring dashpots (c = 1e-4 k on every spring) stay classical
    for s in spec["springs"]:
        s["c"] = 1e-4 * s["k"]
    assert Solver(build_model(spec), loads, sensors, t).run().path == "modal"


def test_modal_truncation_error_small_and_decreasing(h):
    model = build_model(h.chain_spec(n=8, damping={"modal_zeta": 0.02}, dt=1e-3))
    from tbmcal.model import modal_analysis

    f = modal_analysis(model).frequencies_hz
    t = time_grid(model.dt, 3.0)
    loads = [sine_load("fx", {"b0.x": 1.0}, 50.0, 1.5, t), sine_load("fy", {"b3.y": 1.0}, 30.0,
             2.5, t)]  # fmt: skip
    sensors = [Sensor("d1", {"b7.x": 1.0}, "displacement"), Sensor("d2", {"b3.y": 1.0},
               "displacement"), Sensor("a", {"b5.x": 1.0})]  # fmt: skip
    full = Solver(model, loads, sensors, t).run().outputs
    errs = []
    for cut in (f[6] + 0.01, f[12] + 0.01, f[18] + 0.01):
        r = Solver(model, loads, sensors, t, max_mode_hz=cut).run()
        d = r.outputs[:2]  # displacements: the quasi-static error of the dropped modes
        errs.append(np.max(np.abs(d - full[:2])) / np.max(np.abs(full[:2])))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.02
    assert Solver(model, loads, sensors, t, max_mode_hz=f[-1] + 1).run().outputs == \
        pytest.approx(full, rel=1e-12, abs=1e-12 * np.abs(full).max())  # fmt: skip
