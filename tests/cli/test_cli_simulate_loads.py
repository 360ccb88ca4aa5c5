"""``tbmcal simulate`` writes loads.csv: time_s and one column per loaded DOF (N, N·m)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, run_cli

from tbmcal.simulation.load_specs import cutterhead_spec
from tbmcal.simulation.loads import generate_loads


def _config(tmp_path, excitation, dt=0.002, duration=4.0):
    data = {
        "name": "loads-csv",
        "model": {
            "template": "tbm_reduced",
            "parameters": {"modal_zeta": 0.02},
            "dt": dt,
            "duration_s": duration,
        },
        "excitation": excitation,
        "sensors": [
            {"name": "ch_x", "dof": "cutterhead.x"},
            {"name": "ch_z", "dof": "cutterhead.z"},
        ],
    }
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_loads_csv_holds_every_loaded_dof_in_si(tmp_path):
    gen = {"mode": "statistical", "seed": 3, "motors": 0, "components": ["x", "z", "ry"]}
    t = 0.002 * np.arange(2001)
    side = pd.DataFrame({"t": t, "f_kn": 5.0 * np.sin(2 * np.pi * 3.0 * t)})
    side.to_csv(tmp_path / "side.csv", index=False)
    cfg = _config(
        tmp_path,
        [
            {"generator": "cutterhead_loads", "load_scale": 0.5, **gen},
            {"file": "side.csv", "column": "f_kn", "units": "kN", "gauge": {"cutterhead.x": 2.0}},
        ],
    )
    out = tmp_path / "run"
    proc = run_cli("simulate", cfg, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "loads.csv" in proc.stdout
    loads = pd.read_csv(out / "loads.csv")
    assert list(loads.columns) == ["time_s", "cutterhead.x", "cutterhead.z", "cutterhead.ry"]
    np.testing.assert_allclose(loads["time_s"], t, atol=1e-12)
    expected = generate_loads(cutterhead_spec(gen), t)
    # the generator's forces (N) and moment (N·m) at its load_scale, the file's force (kN -> N)
    # through its gauge coefficient added on the same DOF
    np.testing.assert_allclose(
        loads["cutterhead.x"],
        0.5 * expected["cutterhead.x"] + 2.0 * 5e3 * np.sin(2 * np.pi * 3.0 * t),
        rtol=1e-7,
        atol=1e-3,
    )
    np.testing.assert_allclose(loads["cutterhead.z"], 0.5 * expected["cutterhead.z"], rtol=1e-7)
    np.testing.assert_allclose(loads["cutterhead.ry"], 0.5 * expected["cutterhead.ry"], rtol=1e-7)
    assert loads["cutterhead.z"][t >= 1.0].mean() == pytest.approx(-0.5 * 5.31e6, rel=0.02)


def test_loads_csv_is_the_same_history_at_a_finer_step(tmp_path):
    gen = {"generator": "cutterhead_loads", "mode": "cutters", "seed": 2, "motors": 0,
           "components": ["x", "y", "z", "rx", "ry"]}  # fmt: skip
    frames = []
    for dt in (0.002, 0.0005):
        cfg = _config(tmp_path, [gen], dt=dt)
        out = tmp_path / f"run_{dt}"
        proc = run_cli("simulate", cfg, "--out", out)
        assert proc.returncode == 0, proc.stderr
        frames.append(pd.read_csv(out / "loads.csv"))
    coarse, fine = frames[0], frames[1].iloc[::4].reset_index(drop=True)
    np.testing.assert_allclose(coarse["time_s"], fine["time_s"], atol=1e-9)
    steady = coarse["time_s"] >= 1.0
    for dof in coarse.columns[1:]:
        assert np.corrcoef(coarse[dof][steady], fine[dof][steady])[0, 1] >= 0.99, dof


def test_impact_levels_set_by_params_scale_their_actuator_only(tmp_path):
    """The test bed's calibratable levels through --params: twice the axial actuator's peak
    doubles its loads.csv column and (a linear model) the axial response, and nothing else."""
    base = CONFIGS / "scaled_testbed.yaml"
    level = yaml.safe_load(base.read_text())["excitation"][0]["axial_kn"]
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({"impact_axial_kn": 2.0 * level}))
    runs = {}
    for name, extra in (("as_given", []), ("doubled", ["--params", params])):
        out = tmp_path / name
        proc = run_cli("simulate", base, "--out", out, *extra)
        assert proc.returncode == 0, proc.stderr
        runs[name] = (pd.read_csv(out / "loads.csv"), pd.read_csv(out / "rms.csv"))
    (l1, r1), (l2, r2) = runs["as_given"], runs["doubled"]
    assert list(l1.columns) == ["time_s", "cutterhead.x", "cutterhead.z"]
    assert l1["cutterhead.z"].min() < 0.0 and np.abs(l1["cutterhead.z"]).max() > 1e6  # N
    np.testing.assert_allclose(l2["cutterhead.z"], 2.0 * l1["cutterhead.z"], rtol=1e-8)
    np.testing.assert_array_equal(l2["cutterhead.x"], l1["cutterhead.x"])
    rms1, rms2 = r1.set_index("sensor")["rms"], r2.set_index("sensor")["rms"]
    assert rms2["cutterhead_axial"] > 1.5 * rms1["cutterhead_axial"]
    assert rms2["cutterhead_horizontal"] < 1.1 * rms1["cutterhead_horizontal"]
    proc = run_cli("simulate", base, "--out", tmp_path / "bad", "--params", _bad(tmp_path))
    assert proc.returncode != 0
    assert "impact_axial_kn" in proc.stderr  # the nearest valid name


def _bad(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"impact_axial": 1.0}))
    return path
