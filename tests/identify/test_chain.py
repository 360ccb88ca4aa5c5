"""Measured modes of synthetic 4-mass chains (tests/chain_logs.py, ζ = 0.02, 5 % noise)."""

from __future__ import annotations

import numpy as np
import pytest
from identify_cases import FREQ_TOL, IO_CASES, OO_CASES, ZETA_TOL, chain_arrays, match

from tbmcal.data.modes import MeasuredModes, identify_modes

SENSORS = ("a1", "a3", "a4")


def _check(log, modes: MeasuredModes, method: str) -> None:
    df, dz = match(log.frequencies_hz, modes)
    print(f"{method}: df % {np.round(100 * df, 3)}, dzeta % {np.round(100 * dz, 1)}")
    assert modes.method == method
    assert np.all(np.abs(df) < FREQ_TOL), df
    assert np.all(np.abs(dz) < ZETA_TOL), dz
    assert len(modes) == 4  # nothing spurious, no duplicates
    assert np.all(np.diff(modes.frequency_hz) > 0)
    assert np.all((modes.quality >= 0) & (modes.quality <= 1))
    assert modes.shapes.shape == (4, 3)
    assert np.allclose(np.max(np.abs(modes.shapes), axis=1), 1.0)
    assert np.allclose(modes.shapes[np.arange(4), np.argmax(np.abs(modes.shapes), axis=1)], 1.0)


@pytest.mark.parametrize(("truth", "seed"), IO_CASES)
def test_input_output(tmp_path, truth, seed):
    log, y, u, fs = chain_arrays(tmp_path / "log.csv", truth, seed)
    modes = identify_modes(y, fs, sensors=SENSORS, inputs=u)  # default band 0 .. 400 Hz
    _check(log, modes, "po-moesp")


@pytest.mark.parametrize(("truth", "seed", "force_dof"), OO_CASES)
def test_output_only(tmp_path, truth, seed, force_dof):
    log, y, _, fs = chain_arrays(
        tmp_path / "log.csv", truth, seed, fs=200.0, duration_s=600.0, force_dof=force_dof
    )
    modes = identify_modes(y, fs, sensors=SENSORS)
    _check(log, modes, "ssi-cov")


def test_shapes_match_the_chain(tmp_path):
    """The identified shapes are the chain's at the sensors (MAC ≥ 0.99), in sensor order."""
    from chain_logs import MASSES, TRUTHS, chain_modes

    log, y, u, fs = chain_arrays(tmp_path / "log.csv", 0, 0)
    modes = identify_modes(y, fs, sensors=SENSORS, inputs=u, fmax=60.0)
    _, phi = chain_modes(MASSES, TRUTHS[0])
    true = phi[[0, 2, 3]].T  # (modes, sensors)
    for est, ref in zip(modes.shapes, true, strict=True):
        mac = (est @ ref) ** 2 / ((est @ est) * (ref @ ref))
        assert mac > 0.99


def test_one_sensor_three_inputs_and_determinism(tmp_path):
    log, y, u, fs = chain_arrays(tmp_path / "log.csv", 1, 0)
    rng = np.random.default_rng(5)
    u3 = np.vstack([u, rng.standard_normal((2, u.shape[1]))])  # two inputs that do nothing
    a = identify_modes(y[2:3], fs, sensors=["a4"], inputs=u3, fmax=60.0)
    b = identify_modes(y[2:3], fs, sensors=["a4"], inputs=u3, fmax=60.0)
    df, dz = match(log.frequencies_hz, a)
    assert np.all(np.abs(df) < FREQ_TOL) and np.all(np.abs(dz) < ZETA_TOL)
    assert np.all(a.shapes == 1.0)
    assert np.array_equal(a.frequency_hz, b.frequency_hz)
    assert np.array_equal(a.damping_ratio, b.damping_ratio)
    rows = a.table()
    assert rows[0]["index"] == 1 and set(rows[0]) == {
        "index", "frequency_hz", "damping_ratio", "shape", "quality"
    }  # fmt: skip


def test_band_limits_the_modes(tmp_path):
    log, y, u, fs = chain_arrays(tmp_path / "log.csv", 0, 0)
    modes = identify_modes(y, fs, sensors=SENSORS, inputs=u, fmin=12.0, fmax=26.0)
    assert modes.frequency_hz.size == 2
    assert np.allclose(modes.frequency_hz, log.frequencies_hz[1:3], rtol=FREQ_TOL)


def test_real_shape_rotation():
    from tbmcal.data.modes import _real_shape

    phi = np.array([0.3, -1.0, 0.5]) * np.exp(1j * 1.1) + 1e-3j
    r = _real_shape(phi)
    assert np.allclose(r, [-0.3, 1.0, -0.5], atol=2e-3)


def test_bad_arrays():
    from tbmcal.exceptions import DataError

    y = np.random.default_rng(0).standard_normal((2, 4000))
    with pytest.raises(DataError, match="sensors"):
        identify_modes(y, 100.0, sensors=["a"])
    with pytest.raises(DataError, match="fmin < fmax"):
        identify_modes(y, 100.0, sensors=["a", "b"], fmin=20.0, fmax=10.0)
    with pytest.raises(DataError, match="samples"):
        identify_modes(y, 100.0, sensors=["a", "b"], inputs=y[:1, :100])
