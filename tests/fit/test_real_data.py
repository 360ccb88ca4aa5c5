"""Calibration on real shake-table logs nobody here generated (measurements/real/...).

The Berkeley mini shake table (README beside the logs): one Xsens sensor per level, the table
included, 120 Hz, separate clocks. configs/berkeley_one_story.yaml and
configs/berkeley_three_story.yaml model them as shear chains over a moving base; these tests
fit them and compare with the transfer-function peaks the README states (1-story 21.9 Hz;
stiff 3-story 8.1, 25.2, 38.9 Hz). Measured figures: docs/real_data.md.
"""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS, REAL_DATA

import tbmcal
from tbmcal.app.fit_problem import build_problem
from tbmcal.app.fitting import fit
from tbmcal.calibration.objective import Objective
from tbmcal.config import load_config
from tbmcal.config.schema import config_from_dict
from tbmcal.data import shift_signal

ONE = CONFIGS / "berkeley_one_story.yaml"
THREE = CONFIGS / "berkeley_three_story.yaml"
ONE_STORY_HZ = 21.9
THREE_STORY_HZ = (8.1, 25.2, 38.9)
FLOOR_MASS = 0.179  # kg, the 1-story's lumped floor (README)

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_real_data")


@pytest.fixture(scope="module")
def one_story(tmp_path_factory):
    return fit(ONE, out=tmp_path_factory.mktemp("one_story"), progress=False)


@pytest.fixture(scope="module")
def three_story(tmp_path_factory):
    return fit(THREE, out=tmp_path_factory.mktemp("three_story"), progress=False)


def _frequency_hz(k: float, m: float = FLOOR_MASS) -> float:
    return float(np.sqrt(k / m) / (2 * np.pi))


def _variant(path, change):
    """The config at ``path`` with ``change(data)`` applied (paths still relative to it)."""
    data = copy.deepcopy(yaml.safe_load(path.read_text()))
    change(data)
    return config_from_dict(data, base_dir=path.parent)


def _compared(problem, values):
    """The simulated signals (n_sensors, n) the objective compares, for ``values``."""
    out = Objective.signals(problem.objective.conditions[0], [values])[0]
    assert not isinstance(out, str), out
    return out


def _table_in_band(problem):
    """The table's Acc_X as the objective sees measured signals: filtered, segment only."""
    m = problem.scenarios[0].measurement
    seg = slice(m.segment.start - m.simulation.start, m.segment.stop - m.simulation.start)
    return m.bandpass(m.channel("table.Acc_X", window="simulation"), m.fs)[seg]


def _nrmse(x, ref):
    return float(np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean(ref**2)))


# ------------------------------------------------------------------------------ 1-story
@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_one_story_fit_recovers_the_transfer_function_peak(one_story):
    s = one_story.summary
    assert s["status"] == "ok"
    f = _frequency_hz(one_story.values["k_story"])
    # measured: 22.05 Hz (+0.7 %); the README's 21.9 Hz is a peak read off a Welch transfer
    # function whose bins are 0.23 Hz (1 %) apart at 120 Hz / 512, so 3 % is what the two
    # estimates can be expected to agree to, not a margin tuned to the result
    assert f == pytest.approx(ONE_STORY_HZ, rel=0.03), f
    assert s["natural_frequencies_hz"][0] == pytest.approx(f, rel=1e-6)
    # the modal command on the calibrated parameters says the same
    modes = tbmcal.modal(ONE, params=one_story.values, write=False)
    assert modes.frequencies_hz[0] == pytest.approx(f, rel=1e-6)
    # waveform NRMSE: measured 1.16 (start at 18.8 Hz) -> 0.35; what stays is model form
    # (one linear mode with one damping ratio for a real bench model) and sensor noise
    assert s["objective_after"] < 0.45
    assert s["objective_after"] < 0.4 * s["objective_before"]
    ident = s["identifiability"]
    assert set(ident["determined"]) == {"k_story", "modal_zeta"}
    assert not ident["at_bound"]
    # light damping, as a bolted steel bench model has (measured 0.7 %)
    assert 0.002 < one_story.values["modal_zeta"] < 0.03


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_one_story_alignment_uses_the_estimated_lag(one_story):
    problem = build_problem(load_config(ONE))
    m = problem.scenarios[0].measurement
    lag, corr = m.lags["top.Acc_X"]
    # estimated below the 22 Hz mode (align.filter 0.5-10 Hz), where the floor moves with the
    # table: a clock offset of ~15 ms (1.8 samples) with a near-perfect correlation
    assert 0.005 < lag < 0.03 and corr > 0.9
    # one clock per device: every channel of the top sensor's file moves by the same offset
    for name in ("top.Acc_X", "top.Acc_Y", "top.Gyr_Z"):
        assert m.offsets[name] == pytest.approx(-lag)
    # and the compared channel is the raw one shifted by it (de-meaned: detrend mean)
    raw = m.raw("top.Acc_X")
    expected = shift_signal(raw, -lag, m.fs)
    got = m.channel("top.Acc_X")
    ok = np.isfinite(expected) & np.isfinite(got)
    assert ok.sum() > 0.99 * raw.size
    np.testing.assert_allclose(got[ok] - got[ok].mean(), expected[ok] - expected[ok].mean())

    # at the calibrated parameters the aligned floor fits far better than the unaligned one
    # or one aligned in the fit band, where the resonant phase pulls the lag to ~24 ms
    # (measured NRMSE 0.35, 1.55 and 1.14)
    values = one_story.values
    aligned = problem.objective.evaluate([values])[0].objective
    unaligned = build_problem(_variant(ONE, lambda d: d["measurement"].pop("align")))
    fit_band = build_problem(_variant(ONE, lambda d: d["measurement"]["align"].pop("filter")))
    assert fit_band.scenarios[0].measurement.lags["top.Acc_X"][0] > lag + 0.005
    assert aligned < 0.5 * unaligned.objective.evaluate([values])[0].objective
    assert aligned < 0.5 * fit_band.objective.evaluate([values])[0].objective


# ------------------------------------------------------------------------------ base excitation
def test_base_excitation_rigid_and_soft_limits(tmp_path):
    """Absolute acceleration: a rigid story carries the table's motion, a soft one isolates."""
    zeta = {"modal_zeta": 0.02}
    rigid = {"k_story": 1e9, **zeta}  # 12 kHz: far above everything the data hold

    def linear(d):
        d["excitation"][0]["interpolate"] = "linear"

    # linear interpolation onto the model grid: on that grid, in the compared 1-45 Hz band,
    # the floor's absolute acceleration is the table's interpolated (measured NRMSE 9e-6);
    # unfiltered they differ by 0.4 %, all above 100 Hz (the unresolved stiff mode)
    res = tbmcal.simulate(_variant(ONE, linear), params=rigid, out=tmp_path).result
    problem = build_problem(_variant(ONE, linear))
    m = problem.scenarios[0].measurement
    fs_model = 1.0 / (res.time[1] - res.time[0])
    table = np.interp(res.time, m.time, m.channel("table.Acc_X"))
    inside = res.time >= m.segment_start_s
    floor = m.bandpass(res.outputs[0], fs_model)[inside]
    assert _nrmse(floor, m.bandpass(table, fs_model)[inside]) < 1e-4
    # ... but compared on the data grid (output resampled back, anti-aliased) linear
    # interpolation has kept only sinc²(f/fs) of the table (0.89 at 22 Hz): measured 11 %
    table_band = _table_in_band(problem)
    lin = _compared(problem, rigid)[0]
    assert 0.05 < _nrmse(lin, table_band) < 0.15
    assert 0.9 < np.std(lin) / np.std(table_band) < 0.97

    # the config's band-limited upsampling reconstructs the table between its samples:
    # the rigid floor equals the logged table on the data grid (measured 0.3 %)
    problem = build_problem(load_config(ONE))
    bl = _compared(problem, rigid)[0]
    assert _nrmse(bl, table_band) < 0.01
    assert 0.99 < np.std(bl) / np.std(table_band) < 1.01

    # soft (k = 1 N/m: 0.38 Hz, below the 1 Hz high-pass): the floor stays put in the band,
    # |a_abs / a_table| ~ (f_n / f)^2; measured RMS ratio 0.03
    soft = _compared(problem, {"k_story": 1.0, **zeta})[0]
    assert np.std(soft) < 0.06 * np.std(table_band)


# ------------------------------------------------------------------------------ 3-story
@pytest.mark.slow
def test_three_story_fit_recovers_the_first_two_modes(three_story):
    s = three_story.summary
    assert s["status"] == "ok"
    f = tbmcal.modal(THREE, params=three_story.values, write=False).frequencies_hz
    assert np.allclose(sorted(s["natural_frequencies_hz"]), f, rtol=1e-6)
    # measured 8.05, 25.19, 38.99 Hz (-0.6 %, -0.04 %, +0.2 %) with seed 1. The first two
    # modes carry most of the floors' response and are fixed by the waveform fit; 3 % is the
    # agreement two peak-picking estimates on 0.23 Hz bins can claim (1-3 % of these).
    assert f[0] == pytest.approx(THREE_STORY_HZ[0], rel=0.03)
    assert f[1] == pytest.approx(THREE_STORY_HZ[1], rel=0.03)
    # The third mode is NOT determined by this data: with other seeds the same budget finds
    # an equally good fit (0.5019 against 0.5023) with it at 47 Hz (+21 %), and a 30-50 Hz
    # band fitted on its own leaves 65-90 % NRMSE. 38.9 Hz is 0.65 of Nyquist (3.1 samples a
    # period), the floors' 39 Hz response is small, and linear interpolation of the 120 Hz
    # table keeps 70 % of its input there. The assertion is therefore only that it stays in the
    # band the data cover and is roughly right; 25 % is what the two minima span.
    assert f[2] == pytest.approx(THREE_STORY_HZ[2], rel=0.25)
    assert f[2] < 55.0

    # per-story identification found something real: the stories are not equal (the README:
    # an equal-story shear model matching mode 1 misses the others by 10-20 %), measured
    # k = 2.24e3, 3.38e3, 4.99e3 N/m
    k = [three_story.values[n] for n in ("k1", "k2", "k3")]
    assert max(k) / min(k) > 1.5
    # NRMSE: measured 1.59 -> 0.50 (per floor 57, 48, 44 %)
    assert s["objective_after"] < 0.6
    assert s["objective_after"] < 0.4 * s["objective_before"]
    assert three_story.errors["error_after_pct"].max() < 70


@pytest.mark.slow
def test_three_story_floors_aligned_to_the_table():
    m = build_problem(load_config(THREE)).scenarios[0].measurement
    for name in ("f1.Acc_X", "f2.Acc_X", "f3.Acc_X"):
        lag, corr = m.lags[name]
        # below the 8.1 Hz mode (0.5-5 Hz) each floor follows the table: clock offsets of
        # 7-34 ms; f1's positive correlation is after its sign: -1 (mounted reversed)
        assert 0.0 < lag < 0.05, (name, lag)
        assert corr > 0.9, (name, corr)


@pytest.mark.slow
def test_three_story_files_as_named_fit_worse(three_story, tmp_path):
    """The config crosses the 1st_Floor and 2nd_Floor files (see its sensors comment): as the
    files are named, the fit is clearly worse and no model mode matches the 38.9 Hz mode the
    logs show, so the verdict is suspect. (The staged search ends at 0.638 with the third
    mode at 47 Hz, from a spectral sibling's probe, and a rival at 0.645 with it at 43 Hz; a
    plain global search on the waveform reached 0.625 by pushing it out of the band to 72-82
    Hz: wrong either way, which is what the verdict says.)"""

    def as_named(d):
        d["sensors"][0]["channel"] = "f1.Acc_X"
        d["sensors"][1]["channel"] = "f2.Acc_X"

    named = fit(_variant(THREE, as_named), out=tmp_path, progress=False)
    # measured 0.638 (modes 8.06, 25.2, 47.0 Hz) against 0.499
    assert named.summary["objective_after"] > three_story.summary["objective_after"] + 0.07
    verdict = named.summary["verdict"]
    assert verdict["status"] == "suspect"
    unpaired = [m for m in verdict["modes"] if m["pairing"] == "unmodelled"
                and 38.8 < (m["measured_hz"] or 0.0) < 39.0]  # fmt: skip
    assert unpaired or any("38.9" in r or "38.87" in r for r in verdict["reasons"]), verdict


def test_align_filter_is_validated():
    """align.filter (the correlation band) has the keys and checks of measurement.filter."""
    from tbmcal.data import load_measurement, parse_measurement_spec

    files = {
        "table": "Stiff_1_story__El_Centro_Trial_1__Ground_Floor.csv",
        "top": "Stiff_1_story__El_Centro_Trial_1__Top_Floor.csv",
    }
    for band, message in [
        ({"lowpass": 5.0}, "measurement.align.filter.lowpass: unknown key 'lowpass'; did you "),
        ({"highpass_hz": 6.0, "lowpass_hz": 5.0}, "highpass_hz (6) must be below lowpass_hz"),
        ({"lowpass_hz": 70.0}, "measurement.align.filter.lowpass_hz: must be below the Nyquist"),
    ]:
        spec = {"file": files, "align": {"reference": "table.Acc_X", "filter": band}}
        with pytest.raises(tbmcal.ConfigError, match=re.escape(message)):
            load_measurement(parse_measurement_spec(spec), base_dir=REAL_DATA)


@pytest.mark.slow  # the module's 1-story fit
def test_one_story_interval_is_widened_to_the_modes_estimate(one_story):
    """Model form: the identified 21.96 Hz alone implies about 3409 N/m, outside the waveform's
    local interval (about ±0.05 %) around its estimate; the interval is widened to cover it and
    the fit names the parameter."""
    unc = one_story.summary["uncertainty"]
    assert unc["model_form"] == ["k_story"], unc.get("model_form")
    k = one_story.values["k_story"]
    lo, hi = one_story.parameters["k_story"].interval
    k_modes = FLOOR_MASS * (2 * np.pi * 21.96) ** 2  # the identified frequency (docs/real_data.md)
    assert lo <= k_modes * 1.002 and hi > k
    assert k / lo - 1.0 > 0.003  # far wider than the local ±0.05 % on the modes' side
