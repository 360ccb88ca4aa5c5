"""Identification on synthetic data with known truth, and the identifiability report."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS

from tbmcal.app.fitting import fit
from tbmcal.config import load_config

TRUTH = {"k1": 4.0e6, "k2": 3.0e6, "k3": 2.5e6, "k4": 2.0e6}  # measurements/make_synthetic.py

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_fit_recovery")


@pytest.fixture(scope="module")
def recovery(tmp_path_factory):
    out = tmp_path_factory.mktemp("recovery")
    return fit(CONFIGS / "synthetic_recovery.yaml", out=out, progress=False)


@pytest.mark.slow
def test_waveform_fit_recovers_four_stiffnesses_within_2_percent(recovery):
    """Measured excitation, waveform metric, 3 % noise, starting from the config's defaults."""
    for name, truth in TRUTH.items():
        got = recovery.values[name]
        assert abs(got / truth - 1) < 0.02, (name, got, truth)
    s = recovery.summary
    assert s["status"] == "ok"
    # the residual is the noise: NRMSE close to the 3 % added, far below the start
    assert s["objective_after"] < 0.045 < s["objective_before"]
    assert set(s["identifiability"]["determined"]) == set(TRUTH)
    assert not s["identifiability"]["warning"]


@pytest.mark.slow
def test_outputs_follow_the_contract(recovery):
    run = recovery.run_dir
    errors = pd.read_csv(run / "errors.csv")
    assert list(errors.columns[:6]) == [
        "sensor",
        "measured",
        "simulated_before",
        "simulated_after",
        "error_before_pct",
        "error_after_pct",
    ]
    assert list(errors["sensor"]) == ["a1", "a2", "a3", "a4"]
    hist = pd.read_csv(run / "history.csv")
    assert len(hist) == recovery.summary["nfev_total"]  # one row per evaluation of every stage
    assert {"index", "stage", "objective", "best", *TRUTH} <= set(hist.columns)
    assert hist["index"].tolist() == list(range(len(hist)))
    target = hist[~hist["stage"].astype(str).str.contains(":")]  # not a stand-in's stage
    assert len(target) == recovery.summary["nfev"]
    assert target["objective"].min() == pytest.approx(recovery.summary["objective_after"], rel=1e-9)
    summary = json.loads((run / "fit.json").read_text())
    assert summary["parameters"]["k1"]["value"] == recovery.parameters["k1"].value
    for key in ("identifiability", "errors", "nfev", "wall_time_s", "config_sha256"):
        assert key in summary
    cal = yaml.safe_load((run / "calibrated.yaml").read_text())
    springs = {s["name"]: s["k"] for s in cal["model"]["springs"]}
    assert springs == pytest.approx(recovery.values)
    block = cal["calibration"]
    for key in (
        "objective_before",
        "objective_after",
        "errors_pct",
        "optimizer",
        "evaluations",
        "wall_time_s",
        "tbmcal_version",
        "config_sha256",
        "measurement_sha256",
        "started_utc",
        "finished_utc",
    ):
        assert key in block


@pytest.mark.slow
def test_calibrated_yaml_runs_as_it_is(recovery, tmp_path):
    """calibrated.yaml is a complete config: simulate it from another directory."""
    from tbmcal.app.commands import simulate

    moved = tmp_path / "elsewhere"
    shutil.copytree(recovery.run_dir, moved / "run")
    out = simulate(recovery.run_dir / "calibrated.yaml", out=tmp_path / "sim")
    errors = pd.read_csv(recovery.run_dir / "errors.csv")
    assert out.rms["a1"] == pytest.approx(errors["simulated_after"][0], rel=0.02)


def test_rms_only_targets_report_what_is_undetermined(tmp_path):
    """Four published RMS values cannot determine four stiffnesses and two actuator levels."""
    res = fit(CONFIGS / "scaled_testbed.yaml", out=tmp_path, max_evals=150, progress=False)
    ident = res.summary["identifiability"]
    assert ident["n_residuals"] == 4
    assert len(ident["parameters"]) == 6
    assert "4 target values cannot determine 6 parameters" in ident["warning"]
    assert ident["undetermined"], ident
    assert set(ident["undetermined"]) <= set(ident["parameters"])


def _load_scale_variant(tmp_path):
    """The test bed with one load_scale on both actuators instead of their two levels."""
    data = yaml.safe_load((CONFIGS / "scaled_testbed.yaml").read_text())
    params = data["calibrate"]["parameters"]
    for name in ("impact_axial_kn", "impact_horizontal_kn"):
        params.pop(name)
    params["load_scale"] = {"bounds": [0.5, 2.0]}
    path = tmp_path / "load_scale.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("variant", ["levels", "load_scale"])
def test_template_fit_writes_parameters_in_place(tmp_path, variant):
    cfg = CONFIGS / "scaled_testbed.yaml" if variant == "levels" else _load_scale_variant(tmp_path)
    res = fit(load_config(cfg), out=tmp_path / "run", max_evals=60, progress=False)
    cal = yaml.safe_load((tmp_path / "run" / "calibrated.yaml").read_text())
    params = cal["model"]["parameters"]
    for name in ("k_adl1", "k_hdl1", "k_al1l2", "k_hl1l2"):
        assert params[name] == pytest.approx(res.values[name])
    entry = cal["excitation"][0]
    if variant == "levels":  # each actuator's level lands on its key of the entry
        assert entry["axial_kn"] == pytest.approx(res.values["impact_axial_kn"])
        assert entry["horizontal_kn"] == pytest.approx(res.values["impact_horizontal_kn"])
    else:  # load_scale is a load parameter: it lands on the generator entry
        assert entry["load_scale"] == pytest.approx(res.values["load_scale"])
    # and the calibrated config reproduces the calibrated errors
    again = fit(
        load_config(tmp_path / "run" / "calibrated.yaml"),
        out=tmp_path / "again",
        max_evals=1,
        optimizer="hooke-jeeves",
        progress=False,
    )
    before = np.array([r["simulated_before"] for r in again.summary["errors"]])
    after = np.array([r["simulated_after"] for r in res.summary["errors"]])
    assert before == pytest.approx(after, rel=1e-6)
