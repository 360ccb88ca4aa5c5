"""A logged base acceleration put onto a finer model grid: linear or band-limited."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.app.commands import simulate
from tbmcal.app.scenario import build_scenario
from tbmcal.config.schema import config_from_dict
from tbmcal.exceptions import ConfigError

FS, FREQS = 120.0, (7.0, 22.0, 39.0)  # Hz: a sensor log and components up to 0.33 fs


def _signal(t):
    return sum(np.sin(2 * np.pi * f * t + f) for f in FREQS)


def _config(tmp_path, how):
    t = np.arange(int(6 * FS)) / FS
    log = tmp_path / "table.csv"
    np.savetxt(log, np.column_stack([t, _signal(t)]), delimiter=",", header="t,acc", comments="")
    return config_from_dict(
        {
            "name": "rigid",
            "model": {
                "bodies": [{"name": "floor", "mass": 1.0, "dofs": ["x"]}],
                "springs": [{"name": "k", "between": ["floor.x", "ground"], "k": 1e9}],
                "damping": {"modal_zeta": 0.02},
                "dt": 1 / (10 * FS),
            },
            "excitation": [{"base": "x", "channel": "acc", "interpolate": how}],
            "measurement": {"file": str(log), "time_column": "t", "units": "m/s2"},
            "sensors": [{"name": "floor_x", "dof": "floor.x"}],
        },
        base_dir=tmp_path,
    )


# measured: 0.5 % band-limited, 21 % linear
@pytest.mark.parametrize(("how", "lo", "hi"), [("bandlimited", 0.0, 0.01), ("linear", 0.15, 0.3)])
def test_rigid_floor_follows_the_reconstructed_table(tmp_path, how, lo, hi):
    """Between the log's samples the true motion is the band-limited one: a rigid floor (k/m
    gives 5 kHz) reproduces it with band-limited upsampling; linear interpolation misses the
    upper components by up to 1 - sinc²(0.33) at the samples' midpoints."""
    res = simulate(_config(tmp_path, how), out=tmp_path / "run").result
    inner = (res.time > 1.0) & (res.time < 5.0)  # away from the resampler's edges
    truth = _signal(res.time[inner])
    err = np.sqrt(np.mean((res.outputs[0, inner] - truth) ** 2) / np.mean(truth**2))
    assert lo <= err < hi, err


def test_unknown_interpolation_names_the_key(tmp_path):
    cfg = _config(tmp_path, "cubic")
    with pytest.raises(ConfigError, match=r"excitation\[0\]\.interpolate.*linear, bandlimited"):
        build_scenario(cfg)
