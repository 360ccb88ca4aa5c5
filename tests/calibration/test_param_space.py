"""ParameterSpace: config validation, unit-cube mapping, ties, round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tbmcal.calibration.space import ParameterSpace
from tbmcal.exceptions import ConfigError

CONFIG = {
    "k_hdl1": {"bounds": [3.0e8, 2.5e9], "scale": "log"},
    "k_adl1": {
        "bounds": [3.0e9, 2.0e10],
        "scale": "log",
        "drives": ["k_adl1_1", "k_adl1_2", "k_adl1_3", "k_adl1_4"],
        "split": "equal",
    },
    "load_scale": {"bounds": [0.5, 2.0], "initial": 1.0},
    "c_mesh": {"value": 2.0e5, "fixed": True},
    "k_ring": {"bounds": [1e8, 1e9], "drives": ["k_r1", "k_r2"], "split": "same"},
}
KNOWN = ["k_hdl1", "k_adl1_1", "k_adl1_2", "k_adl1_3", "k_adl1_4", "load_scale", "c_mesh"]
KNOWN += ["k_r1", "k_r2"]


@pytest.fixture
def space() -> ParameterSpace:
    return ParameterSpace.from_config(CONFIG, known_names=KNOWN)


def test_names_and_dimension(space):
    assert space.names == ["k_hdl1", "k_adl1", "load_scale", "c_mesh", "k_ring"]
    assert space.free_names == ["k_hdl1", "k_adl1", "load_scale", "k_ring"]
    assert space.dim == 4


def test_log_scale_mapping(space):
    p = space["k_hdl1"]
    assert float(p.from_unit(0.0)) == 3.0e8
    assert float(p.from_unit(1.0)) == 2.5e9
    assert float(p.from_unit(0.5)) == pytest.approx(math.sqrt(3.0e8 * 2.5e9), rel=1e-12)
    # equal steps in u are equal ratios in value
    r1 = p.from_unit(0.3) / p.from_unit(0.1)
    r2 = p.from_unit(0.9) / p.from_unit(0.7)
    assert r1 == pytest.approx(r2, rel=1e-12)
    assert float(p.to_unit(math.sqrt(3.0e8 * 2.5e9))) == pytest.approx(0.5, abs=1e-12)


def test_default_initial_is_middle_in_scale(space):
    x0 = space.x0()
    assert x0[0] == pytest.approx(0.5)  # log: geometric mean
    assert x0[1] == pytest.approx(0.5)
    assert x0[2] == pytest.approx((1.0 - 0.5) / 1.5)  # explicit initial 1.0
    assert x0[3] == pytest.approx(0.5)  # linear: arithmetic mean
    assert space.values(x0)["k_hdl1"] == pytest.approx(math.sqrt(3.0e8 * 2.5e9))
    assert space.values(x0)["k_ring"] == pytest.approx(5.5e8)


def test_unit_round_trip_batch(space):
    X = np.random.default_rng(0).random((7, 4))
    np.testing.assert_allclose(space.to_unit(space.from_unit(X)), X, atol=1e-12)
    vals = space.values(X[0])
    np.testing.assert_allclose(space.to_unit(vals), X[0], atol=1e-12)


def test_ties_equal_and_same(space):
    x = space.x0()
    t = space.targets(x)
    total = space.values(x)["k_adl1"]
    for i in range(1, 5):
        assert t[f"k_adl1_{i}"] == pytest.approx(total / 4)
    assert "k_adl1" not in t
    assert t["k_r1"] == t["k_r2"] == space.values(x)["k_ring"]
    assert t["c_mesh"] == 2.0e5  # fixed: held at its value
    assert set(t) == set(KNOWN)


def test_clip_and_at_bounds(space):
    x = space.clip([-0.5, 0.3, 1.7, 1.0])
    np.testing.assert_array_equal(x, [0.0, 0.3, 1.0, 1.0])
    assert space.at_bounds(x) == ["k_hdl1", "load_scale", "k_ring"]
    assert space.values(x)["k_hdl1"] == 3.0e8  # exactly the bound


def test_dict_round_trip(space):
    d = space.to_dict()
    again = ParameterSpace.from_config(d, known_names=KNOWN)
    assert again == space
    assert again.to_dict() == d


@pytest.mark.parametrize(
    ("params", "key", "words"),
    [
        ({"k": {"bounds": [2.0, 1.0]}}, "calibrate.parameters.k.bounds", "inverted"),
        ({"k": {"bounds": [1.0, 1.0]}}, "calibrate.parameters.k.bounds", "empty"),
        ({"k": {"bounds": [0.0, 1.0], "scale": "log"}}, "calibrate.parameters.k.bounds", "> 0"),
        ({"k": {"bounds": [-1, 1], "scale": "log"}}, "calibrate.parameters.k.bounds", "> 0"),
        ({"k": {"bounds": [1.0]}}, "calibrate.parameters.k.bounds", "[lo, hi]"),
        ({"k": {"bounds": [1, "x"]}}, "calibrate.parameters.k.bounds[1]", "number"),
        ({"k": {"bounds": [1, 2], "initial": 3}}, "calibrate.parameters.k.initial", "outside"),
        ({"k": {"bounds": [1, 2], "scale": "logg"}}, "calibrate.parameters.k.scale", "'log'"),
        ({"k": {"bound": [1, 2]}}, "calibrate.parameters.k.bound", "'bounds'"),
        ({"k": {"initial": 1}}, "calibrate.parameters.k", "bounds"),
        ({"k": {"bounds": [1, 2], "fixed": "yes"}}, "calibrate.parameters.k.fixed", "true"),
        (
            {"k": {"bounds": [1, 2], "drives": ["a", "b"]}},
            "calibrate.parameters.k.split",
            "split",
        ),
        (
            {"k": {"bounds": [1, 2], "drives": ["a"], "split": "equall"}},
            "calibrate.parameters.k.split",
            "'equal'",
        ),
        ({"k": {"bounds": [1, 2], "split": "same"}}, "calibrate.parameters.k.split", "drives"),
        ({"k": {"bounds": [1, 2], "drives": []}}, "calibrate.parameters.k.drives", "non-empty"),
        (
            {"k": {"bounds": [1, 2], "drives": ["a", "a"], "split": "same"}},
            "calibrate.parameters.k.drives[1]",
            "twice",
        ),
        (
            {"a": {"bounds": [1, 2]}, "k": {"bounds": [1, 2], "drives": ["a"]}},
            "calibrate.parameters.k.drives[0]",
            "also by 'a'",
        ),
        ({"k": [1, 2]}, "calibrate.parameters.k", "mapping"),
        ({}, "calibrate.parameters", "no parameters"),
    ],
)
def test_bad_config_names_the_key(params, key, words):
    with pytest.raises(ConfigError) as err:
        ParameterSpace.from_config(params)
    assert err.value.key == key
    assert key in str(err.value)
    assert words in str(err.value)


def test_unknown_model_name_suggests_nearest():
    with pytest.raises(ConfigError) as err:
        ParameterSpace.from_config({"k_hdl": {"bounds": [1, 2]}}, known_names=KNOWN)
    assert err.value.key == "calibrate.parameters.k_hdl"
    assert "did you mean 'k_hdl1'" in str(err.value)
    with pytest.raises(ConfigError, match=r"k\.drives\[1\].*did you mean 'k_r2'"):
        ParameterSpace.from_config(
            {"k": {"bounds": [1, 2], "drives": ["k_r1", "k_r3"], "split": "same"}},
            known_names=KNOWN,
        )


def test_custom_key_prefix():
    with pytest.raises(ConfigError, match=r"^cfg\.yaml: calib\.p\.k\.bounds: inverted"):
        try:
            ParameterSpace.from_config({"k": {"bounds": [2, 1]}}, key="calib.p")
        except ConfigError as e:
            raise e.located(file="cfg.yaml") from None


def test_yaml_string_numbers_are_read():
    # YAML 1.1 reads 3e8 (no dot) as a string
    s = ParameterSpace.from_config({"k": {"bounds": ["3e8", "2.5e9"], "scale": "log"}})
    assert s["k"].lo == 3e8


def test_calibrate_section_holds_the_read_specs(space):
    """calibrate.parameters is read once (errors at the key path) into ParameterSpecs that
    build the same space as the mapping."""
    from tbmcal._spec import from_mapping
    from tbmcal.app.fit_problem import CalibrateSpec
    from tbmcal.calibration.space import ParameterSpec

    cal = from_mapping(CalibrateSpec, {"parameters": CONFIG}, "calibrate")
    assert all(isinstance(s, ParameterSpec) for s in cal.parameters.values())
    assert ParameterSpace.from_specs(cal.parameters, known_names=KNOWN) == space
    with pytest.raises(ConfigError, match=r"calibrate\.parameters\.k\.bounds: inverted"):
        from_mapping(CalibrateSpec, {"parameters": {"k": {"bounds": [2, 1]}}}, "calibrate")
