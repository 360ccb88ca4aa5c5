"""Bad input at the command line: exit code 1, one message naming file and key, no traceback."""

from __future__ import annotations

import copy

import pytest
import yaml
from _helpers import CONFIGS, run_cli

from tbmcal.cli import main

BASE = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
BASE["measurement"]["file"] = str(CONFIGS.parent / BASE["measurement"]["file"])


def _write(tmp_path, data, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _edit(fn):
    data = copy.deepcopy(BASE)
    fn(data)
    return data


def _set(path, value):
    def fn(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return fn


CASES = [
    # model
    ("unknown body", _set(["model", "springs", 1, "between"], ["m1.x", "m9.x"]),
     ["model.springs[1].between[1]", "unknown body 'm9'"]),
    ("unknown direction", _set(["model", "bodies", 0, "dofs"], ["q"]),
     ["model.bodies[0].dofs", "unknown direction 'q'"]),
    ("non-positive mass", _set(["model", "bodies", 1, "mass"], -3.0),
     ["model.bodies[1].mass", "must be > 0"]),
    ("rotation without inertia", _set(["model", "bodies", 0, "dofs"], ["x", "rz"]),
     ["model.bodies[0].inertia.rz", "inertia"]),
    ("all-zero gauge", _set(["model", "springs", 0], {"name": "k1", "gauge": {"m1.x": 0}, "k": 1}),
     ["model.springs[0].gauge", "all zero"]),
    ("unknown model key", _set(["model", "dampin"], {"modal_zeta": 0.02}),
     ["model.dampin", "did you mean 'damping'"]),
    # calibration
    ("inverted bounds", _set(["calibrate", "parameters", "k1", "bounds"], [2e7, 5e5]),
     ["calibrate.parameters.k1.bounds"]),
    ("log scale with a non-positive bound",
     _set(["calibrate", "parameters", "k1", "bounds"], [0.0, 5e5]),
     ["calibrate.parameters.k1"]),
    ("unknown parameter", _set(["calibrate", "parameters", "k9"], {"bounds": [1.0, 2.0]}),
     ["calibrate.parameters", "k9"]),
    ("initial outside bounds", _set(["calibrate", "parameters", "k1", "initial"], 1e9),
     ["calibrate.parameters.k1"]),
    ("unknown optimizer", _set(["calibrate", "optimizer"], {"name": "hooke-jeaves"}),
     ["calibrate.optimizer", "hooke-jeeves"]),
    ("unknown metric", _set(["targets", "metric"], "waveforms"),
     ["targets.metric", "did you mean 'waveform'"]),
    ("weights for an unknown sensor", _set(["targets", "weights"], {"a9": 1.0}),
     ["targets.weights.a9"]),
    # data
    ("missing measurement file", _set(["measurement", "file"], "no/such/log.csv"),
     ["measurement.file", "not found"]),
    ("unknown channel", _set(["sensors", 0, "channel"], "A11"),
     ["sensors[0].channel", "A1"]),
    ("segment outside the log", _set(["measurement", "segment"], {"start_s": 50.0}),
     ["measurement.segment", "outside the log"]),
]  # fmt: skip


@pytest.mark.parametrize("name, edit, expected", CASES, ids=[c[0] for c in CASES])
def test_bad_config_exits_1_with_a_message_naming_the_key(tmp_path, capsys, name, edit, expected):
    path = _write(tmp_path, _edit(edit))
    code = main(["fit", str(path), "--out", str(tmp_path / "run"), "--max-evals", "2"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "Traceback" not in err
    assert str(path) in err
    for text in expected:
        assert text in err, (text, err)
    assert len(err.strip().splitlines()) == 1, err


def test_check_command_reports_the_same_error(tmp_path):
    path = _write(tmp_path, _edit(_set(["model", "bodies", 1, "mass"], 0)))
    proc = run_cli("check", path)
    assert proc.returncode == 1
    assert "model.bodies[1].mass" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_missing_config_and_bad_yaml(tmp_path):
    proc = run_cli("check", tmp_path / "nope.yaml")
    assert proc.returncode == 1 and "nope.yaml" in proc.stderr and "not found" in proc.stderr
    bad = tmp_path / "broken.yaml"
    bad.write_text("model: [1, 2\n")
    proc = run_cli("simulate", bad)
    assert proc.returncode == 1 and "invalid YAML" in proc.stderr and "line" in proc.stderr


def test_usage_error_exits_2():
    proc = run_cli("fit")
    assert proc.returncode == 2
    proc = run_cli("frobnicate", "x.yaml")
    assert proc.returncode == 2


def test_unstable_model_is_a_run_failure_not_a_crash(tmp_path):
    """Central difference beyond its stability limit at the config's values: the config is
    wrong (issue 21: check and simulate refuse it), exit 1 naming model.newmark and the
    largest stable dt, no traceback."""
    data = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())
    data["model"]["integrator"] = "newmark"
    data["model"]["newmark"] = {"beta": 0.0, "gamma": 0.5}
    data["model"]["dt"] = 0.05
    proc = run_cli("simulate", _write(tmp_path, data), "--out", tmp_path / "out")
    assert proc.returncode == 1, proc.stderr
    assert "model.newmark" in proc.stderr and "unstable" in proc.stderr
    assert "use dt <=" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out" / "simulated.csv").exists()


@pytest.mark.parametrize(
    ("values", "key", "rule"),
    [("k_link: -3.0\n", "k_link", "> 0"), ("head.mass: 0.0\n", "head.mass", "> 0"),
     ("rayleigh.alpha: -1.0\n", "rayleigh.alpha", ">= 0")],
)  # fmt: skip
def test_params_out_of_range_exit_1(tmp_path, capsys, values, key, rule):
    params = tmp_path / "params.yaml"
    params.write_text(values)
    code = main(["simulate", str(CONFIGS / "two_mass.yaml"), "--params", str(params),
                 "--out", str(tmp_path / "out")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1, err
    assert f"{key}: must be {rule}" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("parameters", "expected"),
    [({"k_adl1": -1.0}, "model.parameters.k_adl1"),
     ({"k_adl": 1e9}, "did you mean 'k_adl1'"),
     ({"n_pinions": 2.5}, "model.parameters.n_pinions")],
)  # fmt: skip
def test_bad_template_parameter_exits_1_naming_it(tmp_path, capsys, parameters, expected):
    data = yaml.safe_load((CONFIGS / "tbm_reduced.yaml").read_text())
    data["model"]["parameters"] = {**(data["model"].get("parameters") or {}), **parameters}
    if "n_pinions" in parameters:
        data["model"]["template"] = "tbm_main_drive"
    path = _write(tmp_path, data)
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 1, err
    assert expected in err and str(path) in err and len(err.strip().splitlines()) == 1
