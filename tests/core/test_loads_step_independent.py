"""Generated loads do not depend on the model step: one seed, one load history at any dt."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.exceptions import ConfigError
from tbmcal.model import build_model
from tbmcal.simulation.excitation import Load, load_matrix
from tbmcal.simulation.load_specs import cutterhead_spec, impacts_spec
from tbmcal.simulation.loads import generate_impacts, generate_loads, own_grid

DURATION = 20.0


def _loads(entry: dict, t: np.ndarray) -> dict:
    """The generator's loads for a config entry, read as a config's is."""
    return generate_loads(cutterhead_spec(entry), t)


def _impacts(entry: dict, t: np.ndarray) -> dict:
    """The actuator impacts for a config entry, read as a config's is."""
    return generate_impacts(impacts_spec(entry), t)


def _grid(dt: float) -> np.ndarray:
    return dt * np.arange(int(round(DURATION / dt)) + 1)


def _compare(coarse: dict, fine: dict, dt: float, ratio: int, start_s: float) -> None:
    """Every series: correlation >= 0.99 at the common times, RMS within 1 %."""
    assert coarse.keys() == fine.keys()
    t = _grid(dt)
    keep = t >= start_s
    keep_fine = _grid(dt / ratio) >= start_s
    for dof in coarse:
        a, b = coarse[dof], fine[dof]
        assert b.size == (a.size - 1) * ratio + 1
        at_common = b[::ratio]
        r = np.corrcoef(a[keep], at_common[keep])[0, 1]
        assert r >= 0.99, (dof, r)
        # the fluctuation's RMS (the mean would hide a different realisation) and the RMS
        rms_a = np.std(a[keep])
        rms_b = np.std(b[keep_fine])
        assert rms_a == pytest.approx(rms_b, rel=0.01), dof
        assert np.sqrt(np.mean(a[keep] ** 2)) == pytest.approx(
            np.sqrt(np.mean(b[keep_fine] ** 2)), rel=0.01
        )


@pytest.mark.parametrize("mode", ["statistical", "cutters"])
@pytest.mark.parametrize("dt", [0.005, 0.00125])
def test_cutterhead_loads_same_at_dt_and_dt_over_4(mode, dt):
    spec = {"mode": mode, "seed": 3, "motors": 2}
    coarse = _loads(spec, _grid(dt))
    fine = _loads(spec, _grid(dt / 4))
    _compare(coarse, fine, dt, 4, start_s=1.0)  # after the 1 s ramp


def test_statistical_rms_is_the_requested_one_at_any_step():
    spec = {"mode": "statistical", "seed": 8, "motors": 0, "rms": {"lateral_kn": 150.0}}
    for dt in (0.005, 0.0003125):
        x = _loads(spec, _grid(dt))["cutterhead.x"]
        steady = _grid(dt) >= 1.0
        assert np.sqrt(np.mean(x[steady] ** 2)) == pytest.approx(150e3, rel=0.01)


def test_a_step_that_does_not_divide_the_duration_draws_the_same_realisation():
    spec = {"mode": "statistical", "seed": 2, "motors": 0}
    t1 = np.arange(0.0, 10.0 + 1e-9, 0.004)  # ends at 10.0 s
    t2 = 0.003 * np.arange(int(10.0 / 0.003) + 1)  # ends at 9.999 s
    a, b = _loads(spec, t1), _loads(spec, t2)
    common = np.intersect1d(np.round(t1, 9), np.round(t2, 9))
    assert common.size > 500
    for dof in a:
        xa = np.interp(common, t1, a[dof])
        xb = np.interp(common, t2, b[dof])
        # the same draw; only the RMS normalisation over a 1 ms shorter window differs
        np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-3 * np.abs(a[dof]).max())


def test_the_generators_own_grid_follows_the_band_not_the_step():
    g = own_grid(24.9, 80.0)
    assert 1.0 / (g[1] - g[0]) == pytest.approx(2048.0)  # 16 × 80 Hz, rounded up to 2^11
    assert g[-1] == pytest.approx(25.0)  # whole seconds
    assert 1.0 / (own_grid(3.0, 200.0)[1]) == pytest.approx(4096.0)
    with pytest.raises(ConfigError) as err:
        _loads({"band_hz": [0.2, 900.0]}, _grid(0.001))
    assert err.value.key == "excitation[0].band_hz"


def test_a_coarse_grid_drops_only_what_it_cannot_carry():
    """Above the model's Nyquist frequency the content is left out; below it, it is the same
    realisation as on a fine grid (the same series low-passed)."""
    spec = {"mode": "statistical", "seed": 5, "motors": 0, "periodic_share": 0.0}
    coarse = _loads(spec, _grid(0.01))["cutterhead.x"]  # Nyquist 50 Hz < 80 Hz
    fine = _loads(spec, _grid(0.00125))["cutterhead.x"]
    steady = _grid(0.01) >= 1.0
    r = np.corrcoef(coarse[steady], fine[::8][steady])[0, 1]
    assert 0.5 < r < 0.99  # shares the band below 50 Hz only (flat band: ~ sqrt(50/80))
    assert r == pytest.approx(np.sqrt((50.0 - 0.2) / (80.0 - 0.2)), abs=0.08)


@pytest.mark.parametrize(("dt", "dur"), [(0.001, 0.004), (0.0005, 0.001)])
def test_actuator_impacts_same_at_dt_and_dt_over_4(dt, dur):
    spec = {"seed": 4, "axial_kn": 50.0, "horizontal_kn": 20.0, "duration_s": dur, "rate_hz": 5}
    coarse = _impacts(spec, _grid(dt))
    fine = _impacts(spec, _grid(dt / 4))
    assert set(coarse) == {"cutterhead.z", "cutterhead.x"}
    _compare(coarse, fine, dt, 4, start_s=0.0)
    assert coarse["cutterhead.z"].max() == 0.0  # the axial actuator pushes the head back (-z)
    assert coarse["cutterhead.x"].min() == 0.0
    assert -fine["cutterhead.z"].min() > 0.5 * 50e3  # in N: the level is in kN


def test_actuator_impacts_rate_levels_and_independent_streams():
    t = _grid(0.0005)
    one = _impacts({"seed": 1, "axial_kn": 10.0, "spread": 0.0, "duration_s": 0.002}, t)
    both = _impacts(
        {"seed": 1, "axial_kn": 10.0, "horizontal_kn": 7.0, "spread": 0.0, "duration_s": 0.002}, t
    )
    # adding the horizontal actuator leaves the axial one's impacts as they were
    np.testing.assert_array_equal(one["cutterhead.z"], both["cutterhead.z"])
    fz = -one["cutterhead.z"]
    # spread 0: every peak is the level; half-sine of 2 ms: impulse 2/pi · F · T per impact
    assert fz.max() == pytest.approx(10e3, rel=1e-3)
    n_impacts = fz.sum() * 0.0005 / (2.0 / np.pi * 10e3 * 0.002)
    assert 20 <= n_impacts <= 60  # Poisson, mean 2 per second over 20 s
    assert not np.allclose(both["cutterhead.x"] / 7.0, both["cutterhead.z"] / -10.0)


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        ({"seed": 1}, "excitation[0]"),
        ({"axial_kn": 10.0, "duration_s": 0.001}, "excitation[0].duration_s"),  # < 2 steps
        ({"axial_kn": -1.0}, "excitation[0].axial_kn"),
        ({"axial_kn": 1.0, "spread": 2.0}, "excitation[0].spread"),
        ({"axial_kn": 1.0, "lateral_kn": 1.0}, "excitation[0].lateral_kn"),
    ],
)
def test_bad_impact_spec_names_the_key(spec, key):
    with pytest.raises(ConfigError) as err:
        _impacts(spec, _grid(0.001))
    assert err.value.key == key


def test_load_matrix_applies_a_calibrated_level_to_its_loads_only():
    model = build_model(
        {
            "bodies": [{"name": "a", "mass": 1.0, "dofs": ["x", "z"]}],
            "springs": [
                {"name": "kx", "between": ["a.x", "ground"], "k": 1.0},
                {"name": "kz", "between": ["a.z", "ground"], "k": 1.0},
            ],
            "dt": 0.01,
        }
    )
    t = np.arange(3.0)
    axial = Load("a.z:imp", t, t, gauge={"a.z": 1.0}, level=("impact_axial_kn", 4.0))
    other = Load("a.x:file", t, t, gauge={"a.x": 2.0})
    B = load_matrix(model, [axial, other], {"load_scale": 0.5, "impact_axial_kn": 12.0})
    x, z = model.dof_names.index("a.x"), model.dof_names.index("a.z")
    assert B[z, 0] == pytest.approx(0.5 * 12.0 / 4.0)  # generated at 4 kN, calibrated to 12
    assert B[x, 1] == pytest.approx(2.0 * 0.5)  # no level: load_scale only
    np.testing.assert_array_equal(load_matrix(model, [axial, other], 0.5), B * [[1 / 3, 1]])
