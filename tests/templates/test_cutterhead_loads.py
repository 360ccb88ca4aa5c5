"""The cutterhead_loads generator: determinism, CSM, table 4 levels, composite faces, motors."""

import math

import numpy as np
import pytest

from tbmcal.exceptions import ConfigError
from tbmcal.simulation.load_specs import cutterhead_spec
from tbmcal.simulation.loads import TABLE4, csm_forces, generate_loads

T = np.arange(0.0, 30.0 + 1e-9, 0.005)
STEADY = T >= 1.0  # after the default 1 s ramp


def _loads(entry: dict, t: np.ndarray) -> dict:
    """The generator's loads for a config entry, read as a config's is."""
    return generate_loads(cutterhead_spec(entry), t)


def _rms(x):
    return float(np.sqrt(np.mean(x[STEADY] ** 2)))


def test_same_seed_same_loads_other_seed_different():
    for mode in ("cutters", "statistical"):
        a = _loads({"mode": mode, "seed": 4}, T)
        b = _loads({"mode": mode, "seed": 4}, T)
        c = _loads({"mode": mode, "seed": 5}, T)
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
        assert not np.allclose(a["cutterhead.x"], c["cutterhead.x"])
        assert not np.allclose(a["cutterhead.z"], c["cutterhead.z"])


def test_csm_by_hand():
    # R = 0.2413 m, T = 0.019 m, S = 0.08 m, p = 5 mm, UCS 100 MPa, tensile 8 MPa
    phi = math.acos((0.2413 - 0.005) / 0.2413)  # 0.2039 rad
    assert phi == pytest.approx(0.20393, abs=1e-4)
    inner = 0.08 * (100e6) ** 2 * 8e6 / (phi * math.sqrt(0.2413 * 0.019))  # 4.635e23 Pa^3
    assert inner == pytest.approx(4.635e23, rel=1e-3)
    p0 = 2.12 * inner ** (1 / 3)  # 2.12 * 7.739e7 = 1.641e8 Pa
    ft = p0 * phi * 0.2413 * 0.019 / 1.2  # 1.278e5 N
    assert p0 == pytest.approx(1.641e8, rel=1e-3)
    assert ft == pytest.approx(1.278e5, rel=1e-3)
    got = csm_forces(100e6, 8e6, 0.005, 0.2413, 0.019, 0.08)
    assert got[0] == pytest.approx(ft, rel=1e-12)
    assert got[1] == pytest.approx(ft * math.cos(phi / 2), rel=1e-12)
    assert got[2] == pytest.approx(ft * math.sin(phi / 2), rel=1e-12)


def test_cutter_mode_means_and_signs():
    loads = _loads(
        {"penetration_mm": 5, "fluctuation": 0.0, "impacts": {"rate_hz": 0}, "seed": 1}, T
    )
    _, fn, fr = csm_forces(100e6, 8e6, 0.005, 0.2413, 0.019, 4.265 / 55)
    fz = loads["cutterhead.z"][STEADY]
    assert fz.mean() == pytest.approx(-55 * fn, rel=1e-9)  # rock pushes back: -z
    r = (np.arange(55) + 0.5) * 4.265 / 55
    assert loads["cutterhead.rz"][STEADY].mean() == pytest.approx(-fr * r.sum(), rel=1e-9)


@pytest.mark.parametrize("p", [3, 4, 5, 6, 7])
def test_statistical_rms_matches_table4(p):
    loads = _loads({"mode": "statistical", "penetration_mm": p, "seed": 2}, T)
    row = TABLE4[TABLE4[:, 0] == p][0]
    targets = {
        "rz": row[1] * 1e3,
        "z": row[2] * 1e3,
        "x": row[3] * 1e3,
        "y": row[4] * 1e3,
        "ry": row[5] * 1e3,
        "rx": row[6] * 1e3,
    }
    for comp, target in targets.items():
        assert _rms(loads[f"cutterhead.{comp}"]) == pytest.approx(target, rel=0.10), comp
    # the axial RMS is mostly the mean thrust (acting in -z)
    assert loads["cutterhead.z"][STEADY].mean() < -0.95 * row[2] * 1e3


def test_statistical_spectrum_broadband_with_rotation_part():
    loads = _loads(
        {"mode": "statistical", "penetration_mm": 5, "rpm": 5, "seed": 3, "periodic_share": 0.5}, T
    )
    x = loads["cutterhead.x"][STEADY]
    spec = np.abs(np.fft.rfft(x - x.mean())) ** 2
    f = np.fft.rfftfreq(x.size, 0.005)
    power = lambda lo, hi: spec[(f >= lo) & (f < hi)].sum()  # noqa: E731
    total = spec.sum()
    assert power(0.05, 0.12) / total > 0.3  # the 0.083 Hz rotation part
    assert power(20, 80) / total > 0.2  # broadband
    assert power(85, 100) / total < 1e-3  # only window leakage above the band


def test_torque_law_option():
    loads = _loads({"mode": "statistical", "penetration_mm": 4, "torque_law": True, "seed": 1}, T)
    mean = -loads["cutterhead.rz"][STEADY].mean()
    assert mean == pytest.approx((212.9 * 4 + 1659) * 1e3, rel=0.01)


def test_cutter_mode_all_components_rise_with_penetration():
    levels = []
    for p in (3, 5, 7):
        loads = _loads({"penetration_mm": p, "seed": 7}, T)
        levels.append([_rms(loads[f"cutterhead.{c}"]) for c in ("x", "y", "z", "rx", "ry", "rz")])
    levels = np.array(levels)
    assert np.all(np.diff(levels, axis=0) > 0), levels


def test_composite_face_raises_overturning():
    base = {"penetration_mm": 5, "seed": 3}
    uniform = _loads(base, T)
    # soft rock above y = 1 m: hard cutters below push harder -> static pitch moment (+rx)
    mixed = _loads({**base, "composite": {"interface_m": 1.0}}, T)
    assert _rms(mixed["cutterhead.rx"]) > 2.0 * _rms(uniform["cutterhead.rx"])
    assert mixed["cutterhead.rx"][STEADY].mean() > 0
    # soft rock on the +x side: yaw moment (ry) instead
    side = _loads({**base, "composite": {"interface_m": 1.0, "direction_deg": 0}}, T)
    assert _rms(side["cutterhead.ry"]) > 2.0 * _rms(uniform["cutterhead.ry"])
    share = _loads({**base, "composite": {"soft_share": 0.35}}, T)
    assert _rms(share["cutterhead.rx"]) == pytest.approx(_rms(mixed["cutterhead.rx"]), rel=0.1)


@pytest.mark.parametrize("mode", ["cutters", "statistical"])
def test_motor_torques_balance_the_load_torque(mode):
    spec = {"mode": mode, "seed": 1, "motor_ripple": 0.0}
    loads = _loads(spec, T)
    motors = [loads[f"motor_{i}.rz"] for i in range(1, 9)]
    ratio = 22 * 174 / 14
    total = sum(m[STEADY].mean() for m in motors) * ratio
    assert total > 0  # motors drive in +rz
    # the balance is exact on the generator's own grid; the model grid's sample means of the
    # fluctuating load torque differ from it by sampling only
    assert total == pytest.approx(-loads["cutterhead.rz"][STEADY].mean(), rel=1e-4)
    rippled = _loads({**spec, "motor_ripple": 0.05, "motors": 4}, T)
    assert "motor_5.rz" not in rippled
    m1 = rippled["motor_1.rz"][STEADY]
    assert m1.std() / m1.mean() == pytest.approx(0.05, rel=0.1)
    inst = _loads({**spec, "motor_balance": "instantaneous"}, T)
    total = sum(inst[f"motor_{i}.rz"] for i in range(1, 9)) * ratio
    np.testing.assert_allclose(total, -inst["cutterhead.rz"], rtol=1e-12, atol=1e-6)


def test_options_body_components_scale_ramp():
    a = _loads({"mode": "statistical", "seed": 1}, T)
    b = _loads(
        {
            "mode": "statistical",
            "seed": 1,
            "body": "head",
            "motors": 0,
            "components": ["z", "rx"],
            "load_scale": 2.0,
        },
        T,
    )
    assert set(b) == {"head.z", "head.rx"}
    np.testing.assert_allclose(b["head.z"], 2.0 * a["cutterhead.z"])
    assert a["cutterhead.z"][0] == 0.0  # the ramp starts from zero
    c = _loads(
        {"mode": "statistical", "seed": 1, "include_mean": False, "motor_dofs": ["m1.rz"]}, T
    )
    # zero mean on the generator's own grid; on the model grid, to sampling accuracy
    assert abs(c["cutterhead.z"][STEADY].mean()) < 1e-4 * _rms(a["cutterhead.z"])
    assert set(c) >= {"m1.rz"}


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        ({"mode": "statistic"}, "excitation[0].mode"),
        ({"penetraton_mm": 5}, "excitation[0].penetraton_mm"),
        ({"penetration_mm": -1}, "excitation[0].penetration_mm"),
        ({"mode": "statistical", "penetration_mm": 9}, "excitation[0].penetration_mm"),
        ({"rock": {"ucs": 100}}, "excitation[0].rock.ucs"),
        ({"seed": "one"}, "excitation[0].seed"),
        ({"composite": {"interface_m": 9.0}}, "excitation[0].composite.interface_m"),
        ({"mode": "statistical", "rms": {"axial_kn": -3}}, "excitation[0].rms.axial_kn"),
        ({"mode": "statistical", "rock": {}}, "excitation[0].rock"),
        ({"components": ["x", "w"]}, "excitation[0].components"),
        ({"motor_balance": "full"}, "excitation[0].motor_balance"),
    ],
)
def test_bad_spec_names_the_key(spec, key):
    with pytest.raises(ConfigError) as err:
        _loads(spec, T)
    assert err.value.key == key
    assert str(err.value).startswith(key + ": ")


@pytest.mark.parametrize(
    ("spec", "key", "interval"),
    [
        ({"cutter": {"psi": 0.3}}, "excitation[0].cutter.psi", "[-0.2, 0.2]"),
        ({"gear_efficiency": 0.0}, "excitation[0].gear_efficiency", "(0, 1]"),
        ({"composite": {"soft_share": 1.0}}, "excitation[0].composite.soft_share", "(0, 1)"),
        ({"mode": "statistical", "periodic_share": -0.1}, "excitation[0].periodic_share",
         "[0, 1]"),
    ],
)  # fmt: skip
def test_a_fraction_outside_its_interval_names_key_and_interval(spec, key, interval):
    with pytest.raises(ConfigError) as err:
        cutterhead_spec(spec)
    assert err.value.key == key and f"must be in {interval}" in str(err.value)


def test_the_ends_of_the_intervals_that_include_them_are_accepted():
    s = cutterhead_spec({"gear_efficiency": 1.0, "cutter": {"psi": -0.2}})
    assert s.gear_efficiency == 1.0 and s.cutter.psi == -0.2
    assert cutterhead_spec({"mode": "statistical", "periodic_share": 0.0}).periodic_share == 0.0
