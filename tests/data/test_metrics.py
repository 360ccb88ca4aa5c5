"""Metrics against hand values; rainflow against the reference package and the numpy twins."""

from __future__ import annotations

import numpy as np
import pytest
import rainflow as rf_ref

from tbmcal.calibration.metrics import (
    band_rms,
    log_psd_error,
    moving_rms,
    nrmse,
    peak_frequencies,
    rainflow,
    rainflow_count,
    rainflow_interval_stats,
    relative_error,
    rms,
)
from tbmcal.kernels.signal import (
    rainflow_cycles,
    rainflow_cycles_numpy,
    reversals,
    reversals_numpy,
)

FS = 1000.0
T = np.arange(20000) / FS


def test_rms_of_sine():
    a = 1.7
    x = a * np.sin(2 * np.pi * 10 * T)
    assert rms(x) == pytest.approx(a / np.sqrt(2), rel=1e-9)
    both = rms(np.vstack([x, 2 * x]))
    np.testing.assert_allclose(both, [a / np.sqrt(2), 2 * a / np.sqrt(2)], rtol=1e-9)
    assert rms(x, window=slice(0, 100)) == pytest.approx(a / np.sqrt(2), rel=1e-9)  # 1 period
    np.testing.assert_allclose(moving_rms(x, 100), a / np.sqrt(2), rtol=1e-9)
    assert moving_rms(x, 100, 50).shape == (399,)


def test_nrmse_and_relative_error():
    m = np.sin(2 * np.pi * 5 * T)
    assert nrmse(1.1 * m, m) == pytest.approx(0.1, rel=1e-9)
    assert nrmse(np.zeros_like(m), m) == pytest.approx(1.0)
    shifted = np.sin(2 * np.pi * 5 * T + np.pi)
    assert nrmse(shifted, m) == pytest.approx(2.0, rel=1e-6)
    np.testing.assert_allclose(
        relative_error([0.3722, 0.2586], [0.3533, 0.2410]), [0.0534956, 0.0730290], rtol=1e-5
    )
    with pytest.raises(ValueError, match="shapes differ"):
        nrmse(m[:10], m)


def test_band_rms_two_tone():
    x = 2.0 * np.sin(2 * np.pi * 10 * T) + 0.5 * np.sin(2 * np.pi * 55 * T)
    b = band_rms(x, FS, [(5, 20), (40, 70), (100, 200)])
    np.testing.assert_allclose(b[:2], [2.0 / np.sqrt(2), 0.5 / np.sqrt(2)], rtol=1e-3)
    assert b[2] < 1e-3
    b2 = band_rms(np.vstack([x, x]), FS, [(5, 20)])
    assert b2.shape == (2, 1)


def test_log_psd_error():
    rng = np.random.default_rng(2)
    m = rng.standard_normal(T.size)
    e = log_psd_error(2.0 * m, m, FS, [(1, 50), (50, 400)])
    np.testing.assert_allclose(e, 20 * np.log10(2.0), rtol=1e-9)  # 6.02 dB everywhere
    assert np.all(log_psd_error(m, m, FS, [(1, 50)]) == 0)


def test_peak_frequencies():
    rng = np.random.default_rng(5)
    x = (
        np.sin(2 * np.pi * 8.1 * T)
        + 0.6 * np.sin(2 * np.pi * 25.2 * T)
        + 0.3 * np.sin(2 * np.pi * 38.9 * T)
        + 0.01 * rng.standard_normal(T.size)
    )
    p = peak_frequencies(x, FS, 3, fmax=100)
    np.testing.assert_allclose(p, [8.1, 25.2, 38.9], atol=0.05)
    p2 = peak_frequencies(np.vstack([x, x]), FS, 5, fmin=20, fmax=30)
    assert p2.shape == (2, 5)
    assert p2[0, 0] == pytest.approx(25.2, abs=0.05)


@pytest.mark.parametrize("seed", range(6))
def test_rainflow_matches_reference_package(seed):
    rng = np.random.default_rng(seed)
    n = [3, 10, 101, 1000, 5000, 20000][seed]
    x = np.cumsum(rng.standard_normal(n)) if seed % 2 else rng.standard_normal(n)
    ours = rainflow(x)
    ref = np.array(list(rf_ref.extract_cycles(x)))
    np.testing.assert_allclose(ours.range, ref[:, 0], rtol=1e-12)
    np.testing.assert_allclose(ours.mean, ref[:, 1], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(ours.count, ref[:, 2])
    np.testing.assert_array_equal(ours.i_start, ref[:, 3])
    np.testing.assert_array_equal(ours.i_end, ref[:, 4])
    r, c = rainflow_count(np.round(x, 1))
    ref_rc = np.array(rf_ref.count_cycles(np.round(x, 1)))
    np.testing.assert_allclose(r, ref_rc[:, 0])
    np.testing.assert_allclose(c, ref_rc[:, 1])


def test_rainflow_plateaus_match_reference():
    rng = np.random.default_rng(9)
    x = np.round(2 * rng.standard_normal(500))  # many repeated values
    ours = rainflow(x)
    ref = np.array(list(rf_ref.extract_cycles(x)))
    np.testing.assert_allclose(np.column_stack(ours), ref)


def test_rainflow_hand_example():
    # ASTM E1049 fig. 6 load history -2, 1, -3, 5, -1, 3, -4, 4, -2
    x = np.array([-2, 1, -3, 5, -1, 3, -4, 4, -2], dtype=float)
    r, c = rainflow_count(x)
    got = dict(zip(r.tolist(), c.tolist(), strict=True))
    assert got == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


@pytest.mark.parametrize("n", [0, 1, 2, 3, 57, 4000])
def test_kernels_match_numpy_twins(n):
    rng = np.random.default_rng(n)
    for x in (rng.standard_normal(n), np.round(rng.standard_normal(n))):
        r = reversals(x)
        np.testing.assert_array_equal(r, reversals_numpy(x))
        for a, b in zip(rainflow_cycles(x, r), rainflow_cycles_numpy(x, r), strict=True):
            np.testing.assert_allclose(a, b)


def test_rainflow_interval_stats():
    fs = 100.0
    t = np.arange(1000) / fs
    x = np.sin(2 * np.pi * 5 * t)  # amplitude 1 in every interval ...
    x[250] = 3.0  # ... but an impact in the third one
    s = rainflow_interval_stats(x, fs, interval_s=1.0)
    assert s.peak.shape == (10,)
    expected = np.ones(10)
    expected[2] = 2.0  # the impact cycle: range from -1 up to 3 -> amplitude 2
    np.testing.assert_allclose(s.peak, expected, atol=1e-9)
    assert s.peak_mean == pytest.approx(1.1)
    assert s.peak_std == pytest.approx(0.3)
    for j in (0, 2, 9):
        ref = np.array(list(rf_ref.extract_cycles(x[j * 100 : (j + 1) * 100])))
        amp = np.sum(0.5 * ref[:, 0] * ref[:, 2]) / np.sum(ref[:, 2])
        assert s.mean_amplitude[j] == pytest.approx(amp, rel=1e-12)
    assert s.amplitude_mean == pytest.approx(np.mean(s.mean_amplitude))
    assert s.amplitude_std == pytest.approx(np.std(s.mean_amplitude))
    s2 = rainflow_interval_stats(np.vstack([x, 2 * x]), fs, n_intervals=5)
    assert s2.peak.shape == (2, 5)
    np.testing.assert_allclose(s2.peak_mean[1], 2 * s2.peak_mean[0])
    with pytest.raises(ValueError, match="exactly one"):
        rainflow_interval_stats(x, fs)
