"""The scaled test bed of [A] excited as it was run: two actuators striking the cutterhead, one
axial and one horizontal, each actuator's level calibrated with the four stiffnesses against
[A] table 2 (configs/scaled_testbed.yaml), with the real CLI."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, run_cli

LEVELS = ("impact_axial_kn", "impact_horizontal_kn")
STIFFNESSES = ("k_adl1", "k_hdl1", "k_al1l2", "k_hl1l2")

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_scaled_testbed_fit")


@pytest.fixture(scope="module")
def testbed_fit(tmp_path_factory):
    out = tmp_path_factory.mktemp("testbed") / "run"
    proc = run_cli("fit", CONFIGS / "scaled_testbed.yaml", "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.slow
def test_every_table2_target_within_5_percent(testbed_fit):
    errors = pd.read_csv(testbed_fit / "errors.csv")
    assert set(errors["sensor"]) == {
        "cutterhead_horizontal",
        "cutterhead_axial",
        "beam_front_horizontal",
        "beam_front_axial",
    }
    assert (errors["error_after_pct"].abs() < 5.0).all(), errors
    summary = json.loads((testbed_fit / "fit.json").read_text())
    params = summary["parameters"]
    assert set(params) == set(STIFFNESSES) | set(LEVELS)
    for name in STIFFNESSES + LEVELS:  # within the bounds, on a log scale
        lo, hi = params[name]["bounds"]
        assert lo <= params[name]["value"] <= hi
        assert params[name]["scale"] == "log"


@pytest.mark.slow
def test_identifiability_says_what_four_rms_values_determine(testbed_fit):
    ident = json.loads((testbed_fit / "fit.json").read_text())["identifiability"]
    assert ident["n_residuals"] == 4
    assert len(ident["parameters"]) == 6
    assert "4 target values cannot determine 6 parameters" in ident["warning"]
    assert len(ident["determined"]) <= 4
    assert ident["undetermined"]
    assert set(ident["determined"]) | set(ident["undetermined"]) == set(ident["parameters"])


@pytest.mark.slow
def test_calibrated_levels_land_on_the_actuators(testbed_fit, tmp_path):
    cal = yaml.safe_load((testbed_fit / "calibrated.yaml").read_text())
    params = json.loads((testbed_fit / "fit.json").read_text())["parameters"]
    entry = cal["excitation"][0]
    assert entry["generator"] == "actuator_impacts"
    assert entry["axial_kn"] == pytest.approx(params["impact_axial_kn"]["value"])
    assert entry["horizontal_kn"] == pytest.approx(params["impact_horizontal_kn"]["value"])
    assert not set(LEVELS) & set(cal["model"]["parameters"])
    # the calibrated config, simulated, gives the fit's calibrated RMS values
    proc = run_cli("simulate", testbed_fit / "calibrated.yaml", "--out", tmp_path / "sim")
    assert proc.returncode == 0, proc.stderr
    errors = pd.read_csv(testbed_fit / "errors.csv").set_index("sensor")
    sim = pd.read_csv(tmp_path / "sim" / "simulated.csv")
    t = sim["time_s"]
    for sensor in errors.index:
        x = sim[sensor][t >= 5.0 - 1e-9] / 9.80665
        rms = float((x**2).mean() ** 0.5)
        assert rms == pytest.approx(errors.loc[sensor, "simulated_after"], rel=1e-3), sensor
