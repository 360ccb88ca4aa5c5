"""Bad model configs raise ConfigError naming the key path, the rule and the nearest name."""

from __future__ import annotations

import copy

import pytest

from tbmcal.exceptions import ConfigError
from tbmcal.model import build_model

GOOD = {
    "bodies": [
        {"name": "cutterhead", "mass": 1.6e5, "inertia": {"rz": 1.4e6}, "dofs": ["x", "rz"]},
        {"name": "shield", "mass": 3e5, "dofs": ["x"]},
    ],
    "springs": [
        {"name": "k_hdl1", "between": ["cutterhead.x", "shield.x"], "k": 1.4e9},
        {"name": "k_rock", "between": ["shield.x", "ground"], "k": 1e9},
        {"name": "k_rot", "gauge": {"cutterhead.rz": 1.0}, "k": 1e9},
    ],
    "dt": 0.005,
}


def _bad(edit):
    spec = copy.deepcopy(GOOD)
    edit(spec)
    with pytest.raises(ConfigError) as info:
        build_model(spec)
    assert isinstance(info.value, ValueError)
    return info.value


def test_good_config_builds():
    assert build_model(GOOD).n_dofs == 3


def test_unknown_body_in_between_names_path_and_nearest_body():
    err = _bad(lambda s: s["springs"][0].update(between=["cutterhead.x", "sheild.x"]))
    assert err.key == "model.springs[0].between[1]"
    assert str(err).startswith("model.springs[0].between[1]: ")
    assert "unknown body 'sheild'" in str(err) and "did you mean 'shield'?" in str(err)


def test_unknown_direction():
    err = _bad(lambda s: s["bodies"][1].update(dofs=["x", "w"]))
    assert err.key == "model.bodies[1].dofs"
    assert "unknown direction 'w'" in str(err)
    err = _bad(lambda s: s["springs"][1].update(between=["shield.xx", "ground"]))
    assert err.key == "model.springs[1].between[0]"
    assert "unknown direction 'xx'" in str(err) and "'x'" in str(err)
    err = _bad(lambda s: s["springs"][1].update(between=["shield.y", "ground"]))
    assert "body 'shield' has no DOF 'y' (it has x)" in str(err)


@pytest.mark.parametrize("mass", [0.0, -5.0])
def test_non_positive_mass(mass):
    err = _bad(lambda s: s["bodies"][1].update(mass=mass))
    assert err.key == "model.bodies[1].mass"
    assert "mass must be > 0" in str(err) and repr(mass) in str(err)


def test_rotational_dof_without_inertia():
    err = _bad(lambda s: s["bodies"][0].pop("inertia"))
    assert err.key == "model.bodies[0].inertia.rz"
    assert "rotational DOF 'rz' needs an inertia > 0" in str(err) and "None" in str(err)


def test_all_zero_gauge():
    err = _bad(lambda s: s["springs"][2].update(gauge={"cutterhead.rz": 0.0}))
    assert err.key == "model.springs[2].gauge"
    assert "all zero" in str(err)
    err = _bad(lambda s: s["springs"][2].update(gauge={"ground": 1.0}))  # only ground
    assert err.key == "model.springs[2].gauge" and "all zero" in str(err)
    err = _bad(lambda s: s["springs"][0].update(between=["shield.x", "shield.x"]))
    assert err.key == "model.springs[0].between" and "itself" in str(err)


@pytest.mark.parametrize(
    "where, key, path, near",
    [
        ("body", "masss", "model.bodies[0].masss", "mass"),
        ("spring", "backlsh", "model.springs[0].backlsh", "backlash"),
        ("model", "dampng", "model.dampng", "damping"),
    ],
)
def test_unknown_key_with_nearest_suggestion(where, key, path, near):
    def edit(s):
        target = {"body": s["bodies"][0], "spring": s["springs"][0], "model": s}[where]
        target[key] = 1.0

    err = _bad(edit)
    assert err.key == path
    assert f"unknown key '{key}'" in str(err) and f"did you mean '{near}'?" in str(err)


@pytest.mark.parametrize(
    "newmark, found",
    [({"beta": 0.6}, "beta=0.6"), ({"gamma": 0.4}, "gamma=0.4"), ({"beta": -0.1}, "-0.1")],
)
def test_bad_newmark_parameters(newmark, found):
    err = _bad(lambda s: s.update(newmark=newmark))
    assert err.key.startswith("model.newmark")
    assert found in str(err)


def test_unknown_newmark_key():
    err = _bad(lambda s: s.update(newmark={"betta": 0.25}))
    assert err.key == "model.newmark.betta" and "did you mean 'beta'?" in str(err)


def test_newmark_constants_with_the_exact_integrator_are_an_error():
    err = _bad(lambda s: s.update(newmark={"beta": 0.25, "gamma": 0.5}))
    assert err.key == "model.newmark" and "integrator: newmark" in str(err)
    assert "(the default)" in str(err)
    assert build_model({**GOOD, "integrator": "newmark", "newmark": {"beta": 0.3}}).beta == 0.3


@pytest.mark.parametrize(
    "spec, key, message",
    [
        ({"template": "tbm_reduced", "parameters": [1]}, "model.parameters", "expected a mapping"),
        ({**GOOD, "parameters": "k=1"}, "model.parameters", "expected a mapping"),
        (
            {**GOOD, "springs": [{**GOOD["springs"][0], "mesh": {"errors": "abc"}}]},
            "model.springs[0].mesh.errors",
            "expected a list of mesh errors",
        ),
    ],
)
def test_malformed_sections_are_config_errors_not_crashes(spec, key, message):
    with pytest.raises(ConfigError) as info:
        build_model(spec)
    assert info.value.key == key and message in str(info.value)
