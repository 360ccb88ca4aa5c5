"""run_batch: many parameter sets in one kernel call equal separate runs; per-set status."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.model import build_model
from tbmcal.model.values import apply as apply_values
from tbmcal.simulation import Sensor, Solver, sine_load, time_grid

BACKLASH = {"name": "bl", "between": ["b1.x", "b2.x"], "k": 3e3, "backlash": 1e-3,
            "mesh": {"eps": 0.2, "frequency_hz": 11.0}}  # fmt: skip


def _setup(h, damping, nonlinear=False):
    extra = [BACKLASH] if nonlinear else []
    model = build_model(h.chain_spec(n=4, damping=damping, extra_springs=extra))
    t = time_grid(model.dt, 2.0)
    loads = [sine_load("f", {"b0.x": 1.0}, 40.0, 3.0, t), sine_load("g", {"b3.y": 1.0}, 20.0,
             6.0, t)]  # fmt: skip
    sensors = [Sensor("a", {"b2.x": 1.0}), Sensor("d", {"b1.x": 1.0, "b2.x": -1.0},
               "displacement")]  # fmt: skip
    return model, Solver(model, loads, sensors, t)


@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize(
    "damping", [{"rayleigh": {"alpha": 0.3, "beta": 2e-4}}, {"modal_zeta": 0.02}]
)
def test_batch_equals_separate_runs(h, damping, nonlinear):
    model, solver = _setup(h, damping, nonlinear)
    values = [{"k0x": 3e3, "g1": 900.0}, {"k1x": 7e3, "b2.mass": 2.5}, {"k2y": 4e3}]
    models = [apply_values(model, v) for v in values]
    scales = [1.0, 0.7, 1.3]
    batch = solver.run_batch(models, load_scales=scales)
    for m, s, rb in zip(models, scales, batch, strict=True):
        single = solver.run(m, load_scale=s)
        assert rb.ok and single.ok and rb.path == single.path == "modal"
        np.testing.assert_allclose(rb.outputs, single.outputs, rtol=1e-13, atol=1e-15)
    assert not np.allclose(batch[0].outputs, batch[1].outputs)


def test_batch_with_mixed_damping_classes_runs_dense_for_all(h):
    model, solver = _setup(h, {"rayleigh": {"alpha": 0.3, "beta": 2e-4}})
    models = [model, apply_values(model, {"k0x.c": 30.0})]  # the second is non-classical
    batch = solver.run_batch(models)
    assert [r.path for r in batch] == ["dense", "dense"]
    for m, rb in zip(models, batch, strict=True):
        np.testing.assert_allclose(
            rb.outputs,
            Solver(m, solver.loads, solver.sensors, solver.t, path="dense").run().outputs,
            rtol=1e-12,
            atol=1e-14,
        )


def test_batch_with_truncation_keeping_different_mode_counts(h):
    model, _ = _setup(h, {"modal_zeta": 0.02})
    from tbmcal.model import modal_analysis

    f = modal_analysis(model).frequencies_hz
    cut = 0.5 * (f[5] + f[6])
    _, solver0 = _setup(h, {"modal_zeta": 0.02})
    solver = Solver(model, solver0.loads, solver0.sensors, solver0.t, max_mode_hz=cut)
    stiffer = apply_values(model, {"k0x": 3e4, "k0y": 3e4, "k0rz": 3e4})
    counts = [int(np.sum(modal_analysis(m).frequencies_hz <= cut)) for m in (model, stiffer)]
    assert counts[0] != counts[1]
    batch = solver.run_batch([model, stiffer])
    for m, rb in zip((model, stiffer), batch, strict=True):
        np.testing.assert_allclose(rb.outputs, solver.run(m).outputs, rtol=1e-13, atol=1e-15)


def test_diverging_set_is_reported_and_others_are_fine(h):
    spec = h.chain_spec(n=3, dt=2e-3)
    spec["newmark"] = {"beta": 0.0, "gamma": 0.5}  # central difference: conditionally stable
    spec["integrator"] = "newmark"
    model = build_model(spec)
    t = time_grid(model.dt, 1.0)
    solver = Solver(model, [sine_load("f", {"b0.x": 1.0}, 10.0, 3.0, t)],
                    [Sensor("a", {"b2.x": 1.0})], t)  # fmt: skip
    stiff = apply_values(model, {"k1x": 1e8})  # omega*dt >> 2
    results = solver.run_batch([model, stiff, apply_values(model, {"k1x": 5e3})])
    assert [r.status for r in results] == ["ok", "diverged", "ok"]
    assert "stability limit" in results[1].message
    assert np.all(np.isfinite(results[0].outputs)) and np.all(np.isfinite(results[2].outputs))
    np.testing.assert_allclose(results[0].outputs, solver.run().outputs, rtol=1e-13, atol=1e-15)


def test_batch_rejects_sets_with_another_time_step(h):
    model, solver = _setup(h, {"modal_zeta": 0.02})
    other = build_model({**h.chain_spec(n=4, damping={"modal_zeta": 0.02}), "dt": 1e-3})
    with pytest.raises(ValueError, match="dt"):
        solver.run_batch([model, other])
    with pytest.raises(ValueError, match="uniform with step"):
        Solver(model, solver.loads, solver.sensors, time_grid(1e-3, 1.0))
