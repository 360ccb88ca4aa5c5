"""tbmcal sweep: one run per value equals separate simulate runs; load parameters; bad input."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, run_cli

from tbmcal.app.commands import simulate
from tbmcal.app.sweep import sweep
from tbmcal.app.sweep_names import parse_values, resolve_param
from tbmcal.cli import main
from tbmcal.config import load_config
from tbmcal.exceptions import ConfigError, TbmcalWarning

pytestmark = [
    pytest.mark.filterwarnings("ignore::tbmcal.exceptions.TimeStepWarning"),
    pytest.mark.filterwarnings("ignore:'load_scale' is a model parameter"),
]

TWO_MASS = CONFIGS / "two_mass.yaml"
REDUCED = CONFIGS / "tbm_reduced.yaml"
MAIN = CONFIGS / "tbm_main_drive.yaml"


def _short(path, tmp_path, duration_s=3.0):
    """A copy of a config with a shorter simulation (s), paths made absolute."""
    data = yaml.safe_load(path.read_text())
    data["model"]["duration_s"] = duration_s
    data.pop("output", None)
    out = tmp_path / path.name
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@pytest.mark.parametrize(
    "config, name, values",
    [
        (TWO_MASS, "k_link", [5e5, 1e6, 2e6, 4e6]),  # an explicit model's spring
        (TWO_MASS, "head.mass", [40.0, 50.0, 80.0]),  # a body value
        (TWO_MASS, "k_link.backlash", [1e-6, 1e-5]),  # turns the spring nonlinear
        (REDUCED, "k_adl1", [1.5e9, 3.02e9, 6e9]),  # a template parameter (rebuild)
        (REDUCED, "load_scale", [0.5, 2.0]),
        (MAIN, "k_adl1", [2e9, 4e9]),  # nonlinear dense batch
        (MAIN, "backlash_m", [0.0, 2.5e-4]),  # 0: the meshes turn linear (own scenario)
    ],
)
def test_sweep_equals_separate_simulate_runs(config, name, values, tmp_path):
    if config != TWO_MASS:
        config = _short(config, tmp_path)
    res = sweep(config, name, values, out=tmp_path / "sweep")
    assert res.status == ["ok"] * len(values)
    for i, v in enumerate(values):
        one = simulate(config, params={name: v}, out=tmp_path / f"single{i}")
        got = dict(zip(res.sensors, res.rms[i], strict=True))
        for sensor, rms in one.rms.items():
            assert got[sensor] == pytest.approx(rms, rel=1e-10, abs=1e-14), (v, sensor)
    table = pd.read_csv(tmp_path / "sweep" / "sweep.csv")
    cols = [f"{s}_rms_{u.replace('/', '_')}" for s, u in zip(res.sensors, res.units, strict=True)]
    assert list(table.columns) == [name] + cols + [
        "status",
        "message",
    ]
    np.testing.assert_allclose(table[name], values)
    np.testing.assert_allclose(table.iloc[:, 1:-2].to_numpy(), res.rms, rtol=1e-8)
    assert (tmp_path / "sweep" / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_penetration_sweep_raises_cutterhead_axial_rms(tmp_path):
    """A real subprocess: the CSM loads grow with penetration, so does the axial response."""
    cfg = _short(REDUCED, tmp_path, duration_s=10.0)
    out = tmp_path / "sw"
    p = run_cli("sweep", cfg, "--param", "penetration_mm", "--values", "3,5,7", "--out", out)
    assert p.returncode == 0, p.stderr
    assert "penetration_mm" in p.stdout and "cutterhead_axial" in p.stdout
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["penetration_mm"]) == [3, 5, 7]
    axial = table["cutterhead_axial_rms_m_s2"].to_numpy()
    assert np.all(np.diff(axial) > 0), axial
    assert (table["status"] == "ok").all()
    assert (out / "sweep.png").stat().st_size > 1000


def test_explicit_load_name_and_json(tmp_path, capsys):
    cfg = _short(REDUCED, tmp_path)
    rc = main(
        [
            "sweep",
            str(cfg),
            "--param",
            "excitation[0].penetration_mm",
            "--values",
            "4,6",
            "--out",
            str(tmp_path / "a"),
            "--json",
        ]
    )
    assert rc == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["kind"] == "load" and payload["key"] == "excitation[0].penetration_mm"
    assert payload["unit"] == "mm"
    assert [r["status"] for r in payload["rows"]] == ["ok", "ok"]
    plain = sweep(cfg, "penetration_mm", [4, 6], out=tmp_path / "b")
    explicit = [[r["rms"][s] for s in payload["sensors"]] for r in payload["rows"]]
    np.testing.assert_allclose(explicit, plain.rms, rtol=1e-12)


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_nested_generator_key_by_last_part(tmp_path):
    cfg = load_config(REDUCED)
    p = resolve_param(cfg, "soft_share")
    assert p.kind == "load" and p.key == "excitation[0].composite.soft_share"
    assert resolve_param(cfg, "ucs_mpa").key == "excitation[0].rock.ucs_mpa"
    assert resolve_param(cfg, "k_adl1").key == "model.parameters.k_adl1"
    assert resolve_param(cfg, "cutterhead.mass").kind == "model"
    main_drive = load_config(MAIN)
    with pytest.warns(TbmcalWarning, match=r"give excitation\[0\]\.rpm"):
        assert resolve_param(main_drive, "rpm").key == "model.parameters.rpm"
    assert resolve_param(main_drive, "excitation[0].rpm").kind == "load"


def test_diverging_value_is_a_failed_row(tmp_path, capsys):
    data = yaml.safe_load(TWO_MASS.read_text())
    data["model"]["integrator"] = "newmark"
    data["model"]["newmark"] = {"beta": 0.0, "gamma": 0.5}  # central difference: ω·dt < 2
    cfg = tmp_path / "explicit.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "sw"
    rc = main(["sweep", str(cfg), "--param", "k_link", "--values", "1e6,1e9", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "failed" in text and "diverged" in text
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["status"]) == ["ok", "failed"]
    assert np.isnan(table.iloc[1, 1]) and table.iloc[0, 1] > 0
    assert "stability limit" in table["message"][1]


def _bad(capsys, *argv):
    rc = main(["sweep", *map(str, argv)])
    return rc, capsys.readouterr().err


def test_unknown_parameter_names_param_and_suggests(capsys, tmp_path):
    rc, err = _bad(capsys, TWO_MASS, "--param", "k_lnk", "--values", "1", "--out", tmp_path)
    assert rc == 1
    assert "--param" in err and "unknown parameter 'k_lnk'" in err
    assert "did you mean 'k_link'?" in err and "Traceback" not in err
    rc, err = _bad(capsys, REDUCED, "--param", "penetraton_mm", "--values", "5", "--out", tmp_path)
    assert rc == 1 and "did you mean 'penetration_mm'?" in err
    rc, err = _bad(
        capsys, REDUCED, "--param", "excitation[3].rpm", "--values", "5", "--out", tmp_path
    )
    assert rc == 1 and "--param" in err and "1 excitation entry" in err


def test_unknown_parameter_subprocess(tmp_path):
    p = run_cli("sweep", TWO_MASS, "--param", "k_lnik", "--values", "1e6", "--out", tmp_path)
    assert p.returncode == 1
    assert p.stderr.count("\n") == 1, p.stderr  # one line, no traceback
    assert "--param" in p.stderr and "did you mean 'k_link'?" in p.stderr


@pytest.mark.parametrize(
    "values, expected",
    [
        ("1e6,abc", "expected a number, found 'abc'"),
        ("", "found ''"),
        (" ", "found ''"),
        ("1e6,,2e6", "item 2"),
        ("1e6,nan", "finite"),
        ("-1e6", "'k_link' must be >= 0"),
    ],
)
def test_bad_values_exit_1(values, expected, capsys, tmp_path):
    rc, err = _bad(capsys, TWO_MASS, "--param", "k_link", f"--values={values}", "--out", tmp_path)
    assert rc == 1
    assert "--values" in err and expected in err and "Traceback" not in err


def test_values_the_model_rejects(capsys, tmp_path):
    rc, err = _bad(capsys, REDUCED, "--param", "k_adl1", "--values=2e9,-1", "--out", tmp_path)
    assert rc == 1 and "--values" in err and "model.parameters.k_adl1" in err
    rc, err = _bad(capsys, REDUCED, "--param", "seed", "--values", "1.5", "--out", tmp_path)
    assert rc == 1 and "whole numbers" in err
    rc, err = _bad(capsys, REDUCED, "--param", "penetration_mm", "--values", "900")
    assert rc == 1 and "excitation[0].penetration_mm" in err and "cutter radius" in err


def test_parse_values():
    assert parse_values("1, 2.5,3e9") == [1.0, 2.5, 3e9]
    assert parse_values([1, 2]) == [1.0, 2.0]
    with pytest.raises(ConfigError, match="--values"):
        parse_values([])


def test_default_run_dir_is_sweep_under_the_config_run_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = sweep(TWO_MASS, "k_link", [1e6])
    assert res.run_dir == tmp_path.joinpath("reports", "two-mass", "sweep").relative_to(tmp_path)
    assert (tmp_path / "reports" / "two-mass" / "sweep" / "sweep.csv").exists()


def test_actuator_impact_keys_are_sweepable_when_left_at_their_default(tmp_path):
    data = yaml.safe_load((CONFIGS / "scaled_testbed.yaml").read_text())
    data["excitation"][0].pop("rate_hz")  # the generator's default, not written in the entry
    cfg = tmp_path / "testbed.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    p = resolve_param(load_config(cfg), "rate_hz")
    assert p.kind == "load" and p.key == "excitation[0].rate_hz"
    res = sweep(cfg, "rate_hz", [1.0, 4.0], out=tmp_path / "sw")
    assert res.status == ["ok", "ok"] and np.all(res.rms[1] > res.rms[0])


def test_sweepable_generator_keys_are_generator_keys():
    """The sweep's numeric generator keys are read from the generators' specs: every numeric
    key of each mode, nested ones dotted, integers where the spec declares them."""
    from tbmcal.simulation.load_specs import INTEGER_KEYS, numeric_keys, spec_class

    common = "penetration_mm rpm seed motors ring_teeth pinion_teeth reducer_ratio "
    common += "gear_efficiency motor_ripple load_scale ramp_s"
    expected = {
        ("cutterhead_loads", "cutters"): common + " fluctuation face_offset_m rock.ucs_mpa "
        "rock.tensile_mpa cutter.radius_m cutter.tip_width_m cutter.spacing_m cutter.c "
        "cutter.psi layout.count layout.face_radius_m layout.arms layout.twist_deg "
        "impacts.rate_hz impacts.factor impacts.duration_s composite.interface_m "
        "composite.soft_share composite.direction_deg composite.soft_ucs_mpa "
        "composite.soft_tensile_mpa composite.hard_coefficient",
        ("cutterhead_loads", "statistical"): common + " periodic_share fluctuation.torque "
        "fluctuation.axial torque_law.a_knm torque_law.b_knm rms.torque_knm rms.axial_kn "
        "rms.lateral_kn rms.vertical_kn rms.overturning_y_knm rms.overturning_x_knm",
        ("cutterhead_loads", "unknown"): common,
        ("actuator_impacts", None): "seed rate_hz duration_s spread axial_kn horizontal_kn "
        "load_scale",
    }
    for (generator, mode), names in expected.items():
        keys = numeric_keys(spec_class(generator, mode))
        assert [k for k, _ in keys] == names.split(), (generator, mode)
        ints = {k.rsplit(".", 1)[-1] for k, integer in keys if integer}
        assert ints <= INTEGER_KEYS
    assert INTEGER_KEYS == {"seed", "motors", "ring_teeth", "pinion_teeth", "count", "arms"}
    assert spec_class("harmonic") is None
