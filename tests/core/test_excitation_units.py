"""An excitation entry's ``units`` come from the one unit table (tbmcal.data.units) that the
logs use too: every spelling it knows is accepted with its SI factor, a unit of another
quantity is an error naming the key."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS

from tbmcal.app.scenario import build_scenario
from tbmcal.config import config_from_dict
from tbmcal.exceptions import ConfigError

BASE = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())


def _load_amplitude(units: str | None, dof: str = "head.x") -> float:
    data = copy.deepcopy(BASE)
    entry = {"dof": dof, "sine": {"amplitude": 1.0, "frequency_hz": 12.0}}
    if units is not None:
        entry["units"] = units
    data["excitation"] = [entry]
    ld = build_scenario(config_from_dict(data)).loads[0]
    return float(np.max(np.abs(ld.values)))


@pytest.mark.parametrize(
    ("units", "factor"),
    [(None, 1.0), ("N", 1.0), ("kN", 1e3), ("MN", 1e6), ("N*m", 1.0), ("N·m", 1.0),
     ("kNm", 1e3), ("MN*m", 1e6)],
)  # fmt: skip
def test_force_and_moment_units(units, factor):
    assert _load_amplitude(units) == pytest.approx(factor * _load_amplitude(None), rel=1e-12)


def test_an_acceleration_unit_on_a_force_is_an_error_naming_the_key():
    with pytest.raises(ConfigError, match=r"excitation\[0\]\.units.*unknown unit 'g'"):
        _load_amplitude("g")


@pytest.mark.parametrize(
    ("entry", "key"),
    [({"interpolate": "linear"}, "interpolate"), ({"time_column": "t"}, "time_column")],
)
def test_a_key_of_another_source_is_an_error_naming_it(entry, key):
    """Each source takes its own keys: ``interpolate`` (a channel's) on a sine is not ignored."""
    data = copy.deepcopy(BASE)
    data["excitation"] = [{"dof": "head.x", "sine": {"amplitude": 1.0, "frequency_hz": 12.0},
                           **entry}]  # fmt: skip
    with pytest.raises(ConfigError, match=rf"excitation\[0\]\.{key}: unknown key '{key}'"):
        build_scenario(config_from_dict(data))
