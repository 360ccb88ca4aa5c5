"""One rule vocabulary (tbmcal/value_rules.py): the specs, the templates, the calibrated names,
the parameter space and the write-back agree on what a rule, and a fraction, is."""

from __future__ import annotations

import copy

import pytest

from tbmcal._spec import Kind, from_mapping, keys_of, parse
from tbmcal.calibration.space import ParameterSpace, value_kind
from tbmcal.exceptions import ConfigError
from tbmcal.model import build_model
from tbmcal.model import values as mv
from tbmcal.model.model_spec import DampingSpec, MeshSpec
from tbmcal.model.templates import TEMPLATES, expand, register_template
from tbmcal.model.templates._common import Param
from tbmcal.value_rules import Rule

BODIES = [{"name": "frame", "mass": 100.0, "dofs": ["x", "rz"], "inertia": {"rz": 4.0}},
          {"name": "head", "mass": 50.0, "dofs": ["x"]}]  # fmt: skip
SPRINGS = [{"name": n, "between": [a, b], "k": k} for n, a, b, k in (
    ("k_ground", "frame.x", "ground", 4e6), ("k_twist", "frame.rz", "ground", 2e5),
    ("k_link", "frame.x", "head.x", 1e6))]  # fmt: skip
EXPLICIT = {"bodies": BODIES, "springs": SPRINGS}


def test_a_fraction_is_zero_up_to_but_not_one():
    assert Rule.FRACTION.admits(0.0) and Rule.FRACTION.admits(0.999)
    assert not Rule.FRACTION.admits(1.0) and not Rule.FRACTION.admits(-1e-12)
    assert str(Rule.FRACTION) == "in [0, 1)"
    assert (Rule.OPEN_FRACTION.admits(0.0), Rule.UNIT.admits(1.0)) == (False, True)
    assert not Rule.POSITIVE.admits(float("nan")) and not Rule.FINITE.admits(float("inf"))
    assert Rule.COUNT.admits(3.0) and not Rule.COUNT.admits(2.5) and not Rule.COUNT.admits(0)


@pytest.mark.parametrize("params", [TEMPLATES["tbm_main_drive"].parameters])
def test_every_user_of_a_fraction_takes_the_same_rule(params):
    assert params["modal_zeta"].kind is Rule.FRACTION and params["mesh_eps"].kind is Rule.FRACTION
    assert keys_of(DampingSpec)["modal_zeta"].metadata["kind"] is Rule.FRACTION
    assert keys_of(MeshSpec)["eps"].metadata["kind"] is Rule.FRACTION
    assert mv.model_names(build_model(EXPLICIT))["modal_zeta"].rule is Rule.FRACTION
    assert value_kind("modal_zeta", None) == (Rule.FRACTION, "a damping value")
    # 0 passes everywhere, 1 fails everywhere, each error naming its key
    assert from_mapping(DampingSpec, {"modal_zeta": 0.0}, "model.damping").modal_zeta == 0.0
    for check in (
        lambda: from_mapping(DampingSpec, {"modal_zeta": 1.0}, "model.damping"),
        lambda: from_mapping(MeshSpec, {"eps": 1.0, "frequency_hz": 5.0}, "m.mesh"),
        lambda: expand("tbm_main_drive", {"modal_zeta": 1.0}),
    ):
        with pytest.raises(ConfigError, match=r"must be in \[0, 1\), found 1.0"):
            check()


def test_apply_refuses_a_modal_zeta_of_one():
    """Fixed: modal_zeta was only >= 0 here, though model.damping refuses 1 on loading."""
    with pytest.raises(ConfigError, match=r"modal_zeta: must be in \[0, 1\) and finite, found 1"):
        mv.apply(build_model(EXPLICIT), {"modal_zeta": 1.0})


def test_the_space_checks_a_fraction_at_both_ends():
    known = mv.names(build_model(EXPLICIT))
    with pytest.raises(ConfigError) as err:
        ParameterSpace.from_config({"modal_zeta": {"bounds": [0.0, 1.5]}}, known_names=known)
    assert err.value.key == "calibrate.parameters.modal_zeta.bounds"
    assert "a damping value must be in [0, 1), but the bounds reach [0, 1.5]" in str(err.value)
    assert "give a range in [0, 1)" in str(err.value)
    ParameterSpace.from_config({"modal_zeta": {"bounds": [0.0, 0.5]}}, known_names=known)


def test_the_space_takes_the_rule_the_model_declares():
    """load_scale is declared >= 0 (the excitation's scale is): a negative bound is an error
    with the model's names; by name alone (no declaration) it has no rule, as before."""
    known = mv.names(build_model(EXPLICIT))
    assert value_kind("load_scale", known) == (Rule.NONNEGATIVE, "a load scale")
    assert value_kind("k_link", known) == (Rule.POSITIVE, "a stiffness")
    assert value_kind("frame.inertia.rz", known) == (Rule.POSITIVE, "an inertia")
    with pytest.raises(ConfigError, match="a load scale must be >= 0, but the bounds reach"):
        ParameterSpace.from_config({"load_scale": {"bounds": [-1.0, 2.0]}}, known_names=known)
    assert value_kind("load_scale", list(known)) is None
    ParameterSpace.from_config({"load_scale": {"bounds": [-1.0, 2.0]}}, known_names=list(known))


def test_write_back_refuses_a_value_the_config_would_not_load():
    model = build_model(EXPLICIT)
    data = {"model": copy.deepcopy(EXPLICIT), "excitation": [{"dof": "head.x", "scale": 2.0}]}
    mv.write_config(data, {"k_link": 3e6, "load_scale": 0.5}, model)
    assert data["model"]["springs"][2]["k"] == 3e6 and data["excitation"][0]["scale"] == 1.0
    for bad in ({"k_link": 0.0}, {"modal_zeta": 1.2}, {"load_scale": -1.0}):
        with pytest.raises(ConfigError, match="must be"):
            mv.write_config(copy.deepcopy(data), bad, model)


def test_option_kinds_are_typed_and_an_open_fraction_is_not_a_fraction():
    with pytest.raises(ConfigError, match=r"k: must be in \(0, 1\), found 1.0"):
        parse(1.0, Rule.OPEN_FRACTION, "k")
    assert parse(0.0, Rule.FRACTION, "k") == 0.0
    assert parse(7, Kind.SEED, "s") == 7 and parse(3, Rule.COUNT, "n") == 3


def test_a_registered_template_builds_and_a_name_is_taken_once():
    def toy(v, key):
        return {
            "bodies": [{"name": "m", "mass": v["m.mass"], "dofs": ["x"]}],
            "springs": [{"name": "k", "between": ["m.x", "ground"], "k": v["k"]}],
        }

    params = {p.name: p for p in (Param("m.mass", 2.0, "kg", "mass"), Param("k", 8.0, "N/m", ""))}
    try:
        register_template("toy_oscillator", toy, params, "one mass on one spring")
        model = build_model({"template": "toy_oscillator", "parameters": {"k": 18.0}})
        assert model.spring("k").k == 18.0 and model.body("m").mass == 2.0
        assert mv.model_names(model)["k"].in_template
        with pytest.raises(ValueError, match="already registered"):
            register_template("toy_oscillator", toy)
    finally:
        TEMPLATES.pop("toy_oscillator", None)
