"""The names of calibrated values (tbmcal/model/values.py): one grammar for the model, the
template, the loads, calibrated.yaml and the sweep."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from tbmcal.app.scenario import build_scenario
from tbmcal.config import load_config
from tbmcal.exceptions import ConfigError
from tbmcal.model import build_model
from tbmcal.model import values as mv
from tbmcal.model.templates import TEMPLATES
from tbmcal.value_rules import Rule

EXPLICIT = {
    "bodies": [
        {"name": "frame", "mass": 100.0, "dofs": ["x", "rz"], "inertia": {"rz": 4.0}},
        {"name": "head", "mass": 50.0, "dofs": ["x"]},
    ],
    "springs": [
        {"name": "k_ground", "between": ["frame.x", "ground"], "k": 4.0e6},
        {"name": "k_twist", "between": ["frame.rz", "ground"], "k": 2.0e5, "c": 3.0},
        {"name": "k_link", "between": ["frame.x", "head.x"], "k": 1.0e6},
    ],
    "damping": {"rayleigh": {"alpha": 0.1}},
    "dt": 0.001,
    "duration_s": 0.2,
}


def _config(tmp_path, model):
    dof = "cutterhead.x" if "template" in model else "head.x"
    data = {
        "name": "values",
        "model": model,
        "excitation": [{"dof": dof, "sine": {"amplitude": 10.0, "frequency_hz": 5.0}}],
        "sensors": [{"name": "s", "dof": dof}],
    }
    path = tmp_path / "values.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_config(path)


def test_names_parse_into_kind_target_unit_and_rule():
    names = mv.model_names(build_model(EXPLICIT))
    assert list(names)[:3] == ["modal_zeta", "rayleigh.alpha", "rayleigh.beta"]
    k = names["k_twist"]
    assert (k.kind, k.target, k.field, k.unit, k.rule) == (
        "spring",
        "k_twist",
        "k",
        "N·m/rad",
        Rule.POSITIVE,
    )
    assert names["k_twist.c"].unit == "N·m·s/rad" and names["k_twist.c"].rule is Rule.NONNEGATIVE
    assert names["k_ground.backlash"].unit == "m"
    assert names["frame.inertia.rz"].field == "inertia.rz" and "frame.inertia.rx" not in names
    assert names["head.mass"].unit == "kg" and names["rayleigh.alpha"].unit == "1/s"
    assert not any(v.in_template for v in names.values())
    every = mv.names(build_model(EXPLICIT), ["impact_axial_kn"])
    assert every["load_scale"].kind == "load_scale"
    assert (every["impact_axial_kn"].kind, every["impact_axial_kn"].unit) == ("level", "kN")


def test_template_parameters_that_are_model_values_are_set_directly():
    model = build_model({"template": "tbm_reduced"}, check=False)
    names = mv.model_names(model)
    direct = names["k_adl1_1"]  # a spring of the template and one of its parameters
    assert direct.kind == "spring" and direct.in_template
    assert direct.key == "model.parameters.k_adl1_1"
    assert names["k_adl1"].kind == "template" and names["k_adl1"].unit == "N/m"
    assert names["n_cutters"].integer and names["n_cutters"].kind == "template"
    assert "k_adl1_1.c" in names and not names["k_adl1_1.c"].in_template
    numeric = [n for n, p in TEMPLATES["tbm_reduced"].parameters.items() if p.numeric]
    assert mv.template_names(model) == numeric  # the template's order
    storable = set(mv.storable(model, ["impact_axial_kn"]))
    assert {"k_adl1", "k_adl1_1", "modal_zeta", "load_scale", "impact_axial_kn"} <= storable
    assert "k_adl1_1.c" not in storable and "shield.inertia.rx" in storable


def test_apply_and_read_round_trip_and_share_the_structure():
    model = build_model(EXPLICIT)
    model.gauge_matrix()  # builds the structure cache
    new = mv.apply(
        model,
        {
            "k_link": 2e6,
            "k_twist.c": 5.0,
            "frame.inertia.rz": 6.0,
            "head.mass": 40.0,
            "modal_zeta": 0.03,
            "rayleigh.beta": 1e-4,
        },
    )
    assert mv.read(new, "k_link.k") == 2e6 and mv.read(new, "k_twist.c") == 5.0
    assert mv.read(new, "frame.inertia.rz") == 6.0 and new.body("head").mass == 40.0
    assert new.damping.modal_zeta == 0.03 and new.damping.rayleigh_alpha == 0.1
    assert mv.read(new, "k_ground.backlash") == 0.0 and mv.read(model, "modal_zeta") == 0.0
    assert new.gauge_matrix() is model.gauge_matrix()
    assert mv.read(model, "k_link") == 1e6  # the original is unchanged
    assert mv.apply(model, {"modal_zeta": 0.0}).damping.modal_zeta == 0.0  # a ratio: >= 0


@pytest.mark.parametrize(
    "name, value, message",
    [
        ("k_link", 0.0, "k_link: must be > 0 and finite, found 0"),
        ("head.mass", -1.0, "head.mass: must be > 0 and finite, found -1"),
        ("k_link.c", -1.0, "k_link.c: must be >= 0 and finite, found -1"),
        ("rayleigh.alpha", float("inf"), "rayleigh.alpha: must be >= 0 and finite, found inf"),
    ],
)
def test_apply_rejects_a_value_against_its_rule(name, value, message):
    with pytest.raises(ConfigError) as err:
        mv.apply(build_model(EXPLICIT), {name: value})
    assert str(err.value) == message


def test_apply_and_read_refuse_other_names():
    model = build_model({"template": "tbm_reduced"}, check=False)
    for name in ("nope", "k_adl1", "load_scale"):
        with pytest.raises(KeyError):
            mv.apply(model, {name: 1.0})
        with pytest.raises(KeyError):
            mv.read(model, name)


def test_check_names_suggests_the_nearest():
    with pytest.raises(ConfigError) as err:
        mv.check_names(["k_link", "k_lnk"], ["k_link", "k_ground"], key="--params", file="c.yaml")
    assert str(err.value) == "c.yaml: --params: unknown parameter 'k_lnk'; did you mean 'k_link'?"
    mv.check_names(["k_link"], ["k_link"], key="--params")


def test_suffix_units():
    assert mv.suffix_unit("excitation[0].rock.ucs_mpa") == "MPa"
    assert mv.suffix_unit("torque_law.a_knm") == "kN·m" and mv.suffix_unit("rpm") == "rev/min"
    assert mv.suffix_unit("seed") == "-"


def test_write_config_explicit_reloads_to_the_same_model():
    data = {"model": copy.deepcopy(EXPLICIT)}
    data["excitation"] = [
        {"dof": "head.x", "sine": {"amplitude": 10.0, "frequency_hz": 5.0}},
        {"base": "x", "sine": {"amplitude": 1.0, "frequency_hz": 2.0}},
    ]
    values = {
        "k_link": 2e6,
        "k_twist.c": 5.0,
        "frame.inertia.rz": 6.0,
        "modal_zeta": 0.03,
        "rayleigh.beta": 1e-4,
        "load_scale": 2.0,
    }
    model = build_model(EXPLICIT)
    mv.write_config(data, values, model)
    assert data["model"]["springs"][2]["k"] == 2e6 and data["model"]["springs"][1]["c"] == 5.0
    assert data["model"]["bodies"][0]["inertia"] == {"rz": 6.0}
    assert data["model"]["damping"] == {
        "rayleigh": {"alpha": 0.1, "beta": 1e-4},
        "modal_zeta": 0.03,
    }
    assert data["excitation"][0]["scale"] == 2.0 and "scale" not in data["excitation"][1]
    written = build_model(data["model"])
    direct = {k: v for k, v in values.items() if k != "load_scale"}
    np.testing.assert_array_equal(written.matrices()[1], mv.apply(model, direct).matrices()[1])
    with pytest.raises(KeyError):
        mv.write_config(data, {"k_nope": 1.0}, model)


def test_write_config_template_goes_to_parameters_and_damping():
    data = {
        "model": {"template": "tbm_reduced", "parameters": {"k_adl1": 3e9}},
        "excitation": [{"generator": "cutterhead_loads"}],
    }
    model = build_model(data["model"], check=False)
    mv.write_config(
        data, {"k_adl1": 2e9, "k_adl1_1": 1e9, "modal_zeta": 0.01, "load_scale": 1.5}, model
    )
    assert data["model"]["parameters"] == {"k_adl1": 2e9, "k_adl1_1": 1e9}
    assert data["model"]["damping"] == {"modal_zeta": 0.01}
    assert data["excitation"][0]["load_scale"] == 1.5


def test_model_for_rebuilds_a_template_only_when_its_parameters_change(tmp_path, monkeypatch):
    sc = build_scenario(
        _config(tmp_path, {"template": "tbm_reduced", "dt": 0.005, "duration_s": 0.2})
    )
    built = []
    real = mv.build_model
    monkeypatch.setattr(mv, "build_model", lambda *a, **k: built.append(1) or real(*a, **k))
    m1, scale = sc.model_for({"k_adl1": 2e9, "k_adl1_1.c": 10.0, "load_scale": 2.0})
    m2, _ = sc.model_for({"k_adl1": 2e9, "k_adl1_1.c": 20.0})
    assert len(built) == 1 and scale == 2.0
    assert mv.read(m1, "k_adl1_1.c") == 10.0 and mv.read(m2, "k_adl1_1.c") == 20.0
    assert mv.read(m1, "k_adl1_1") == mv.read(m2, "k_adl1_1") == pytest.approx(2e9 / 4)
    m3, _ = sc.model_for({"k_adl1": 4e9})
    assert len(built) == 2 and mv.read(m3, "k_adl1_1") == pytest.approx(1e9)
    m4, _ = sc.model_for({"k_adl1_1": 7e8, "cutterhead.mass": 1e5})  # direct: no rebuild
    assert len(built) == 2 and mv.read(m4, "k_adl1_1") == 7e8
    assert sc.model_for({"k_adl1": 4e9})[0] is m3 and len(built) == 2
    with pytest.raises(ConfigError, match="unknown template parameter 'k_nope'"):
        sc.model_for({"k_nope": 1.0})


def test_scenario_value_names(tmp_path):
    sc = build_scenario(_config(tmp_path, copy.deepcopy(EXPLICIT)))
    names = sc.value_names()
    assert names[:3] == ["modal_zeta", "rayleigh.alpha", "rayleigh.beta"]
    assert names[-1] == "load_scale" and "frame.inertia.rz" in names
