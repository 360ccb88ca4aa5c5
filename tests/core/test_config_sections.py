"""The sensors, model.solver, output and measurement sections as typed specs: the allowed keys
are the spec's fields, errors name the key path, and build_scenario(check=True) runs the rules
that need the log."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import yaml
from _helpers import CONFIGS, ROOT

from tbmcal._spec import keys_of
from tbmcal.app.scenario import build_scenario
from tbmcal.config import config_from_dict
from tbmcal.config.schema import OutputSpec
from tbmcal.config.sections import SensorSpec, SolverSpec
from tbmcal.data import MeasurementSpec, parse_measurement_spec
from tbmcal.exceptions import ConfigError

TWO_MASS = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())
SYNTH = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
SYNTH["measurement"]["file"] = str(ROOT / SYNTH["measurement"]["file"])


def _error(edit, base=TWO_MASS, check=True) -> ConfigError:
    data = copy.deepcopy(base)
    edit(data)
    with pytest.raises(ConfigError) as info:
        build_scenario(config_from_dict(data), check=check)
    return info.value


def test_the_allowed_keys_are_the_fields():
    assert set(keys_of(SensorSpec)) == {
        "name", "channel", "dof", "gauge", "quantity", "relative", "units", "sign"
    }  # fmt: skip
    assert set(keys_of(SolverSpec)) == {"path", "max_mode_hz"}
    assert set(keys_of(OutputSpec)) == {"dir"}
    assert "segment" in keys_of(MeasurementSpec) and "files" not in keys_of(MeasurementSpec)


def test_sensor_entries():
    sc = build_scenario(config_from_dict(TWO_MASS))
    assert [s.name for s in sc.sensor_specs] == ["head_x", "frame_x"]
    assert sc.channels == {"head_x": None, "frame_x": None}
    err = _error(lambda d: d["sensors"][0].update(chanel="A1"))
    assert str(err) == "sensors[0].chanel: unknown key 'chanel'; did you mean 'channel'?"
    err = _error(lambda d: d["sensors"][1].update(name="head_x"))
    assert err.key == "sensors[1].name" and "duplicate sensor name 'head_x'" in str(err)
    err = _error(lambda d: d["sensors"][0].update(gauge={"head.x": 1.0}))
    assert str(err) == "sensors[0]: give exactly one of dof or gauge"
    err = _error(lambda d: d["sensors"][0].update(quantity="velocty"))
    assert err.key == "sensors[0].quantity" and "did you mean 'velocity'?" in str(err)
    err = _error(lambda d: d["sensors"][0].update(units="N"))
    assert err.key == "sensors[0].units" and "'N' is a force unit" in str(err)
    err = _error(lambda d: d["sensors"][0].update(dof="ground"))
    assert str(err) == "sensors[0]: a sensor cannot read 'ground'"
    err = _error(lambda d: d["sensors"][0].update(dof="haed.x"))
    assert err.key == "sensors[0].dof" and "did you mean 'head'?" in str(err)
    err = _error(lambda d: d.update(sensors=[]))
    assert str(err) == "sensors: expected a non-empty list of sensors"


def test_model_solver():
    data = copy.deepcopy(TWO_MASS)
    data["model"]["solver"] = {"path": "dense", "max_mode_hz": 200.0}
    sc = build_scenario(config_from_dict(data))
    assert sc.solver_spec == SolverSpec(path="dense", max_mode_hz=200.0)
    assert sc.solver().run().outputs.shape[0] == 2
    err = _error(lambda d: d["model"].update(solver={"path": "modall"}))
    assert err.key == "model.solver.path" and "did you mean 'modal'?" in str(err)
    err = _error(lambda d: d["model"].update(solver={"max_mode_hz": 0}))
    assert str(err) == "model.solver.max_mode_hz: must be > 0, found 0"
    err = _error(lambda d: d["model"].update(solver={"paths": "auto"}))
    assert err.key == "model.solver.paths"


def test_output_section(tmp_path):
    with pytest.raises(ConfigError, match=r"output.dirs: unknown key 'dirs'; did you mean 'dir'"):
        config_from_dict({**TWO_MASS, "output": {"dirs": "x"}})
    with pytest.raises(ConfigError, match=r"output.dir: '../x' leaves the config's folder"):
        config_from_dict({**TWO_MASS, "output": {"dir": "../x"}})
    cfg = config_from_dict({**TWO_MASS, "output": {"dir": "runs/a"}}, base_dir=tmp_path)
    assert cfg.output == OutputSpec(dir="runs/a")
    assert cfg.run_dir() == tmp_path / "runs" / "a"


def test_measurement_spec_is_typed():
    spec = parse_measurement_spec(
        {"file": {"a": "a.csv", "b": "b.csv"}, "gaps": {"mode": "interpolate", "max_s": 0.1},
         "detrend": True, "filter": {"lowpass_hz": 20}, "channels": {"a.x": {"units": "KN"}}}
    )  # fmt: skip
    assert spec.file == {"a": "a.csv", "b": "b.csv"}
    assert (spec.gaps.mode, spec.gaps.max_s, spec.detrend) == ("interpolate", 0.1, "linear")
    assert (spec.filter.lowpass_hz, spec.filter.order, spec.filter.key) == (
        20.0, 4, "measurement.filter"
    )  # fmt: skip
    assert spec.channels["a.x"].units == "kN" and spec.channels["a.x"].sign == 1.0
    assert dataclasses.replace(spec, file={"": "c.csv"}).read_options().time_column is None
    with pytest.raises(ConfigError, match=r"measurement.file: a file prefix must be a name"):
        parse_measurement_spec({"file": {"a.b": "x.csv"}})
    with pytest.raises(ConfigError, match=r"measurement.channels.x.units: unknown unit 'furlong'"):
        parse_measurement_spec({"file": "a.csv", "channels": {"x": {"units": "furlong"}}})


def test_a_band_above_the_log_nyquist_fails_the_checked_build_only():
    def edit(d):
        d["measurement"]["filter"] = {"lowpass_hz": 400.0}

    err = _error(edit, SYNTH)
    assert err.key == "measurement.filter.lowpass_hz" and "Nyquist" in str(err)
    data = copy.deepcopy(SYNTH)
    edit(data)
    assert build_scenario(config_from_dict(data), check=False).measurement is not None
