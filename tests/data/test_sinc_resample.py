"""The windowed-sinc downsampler of a drifting clock (tbmcal.data.signal.sinc_operator): at a
ratio 1/down it is scipy.signal.resample_poly (the exact clock's path), and between such
ratios it moves smoothly with the clock."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal as sps

from tbmcal.data.signal import resample, resample_length, resample_plan, sinc_operator


def _x(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.standard_normal((2, n)), axis=1) + 3 * np.sin(np.linspace(0, 200, n))


@pytest.mark.parametrize("down", [2, 3, 10, 17])
def test_at_an_integer_ratio_it_is_resample_poly(down):
    x = _x()
    a = sinc_operator(x.shape[1], float(down), 1.0)
    want = sps.resample_poly(x, 1, down, axis=-1)[:, : a.shape[0]]
    assert a.shape == (resample_length(x.shape[1], down, 1.0), x.shape[1])
    assert np.max(np.abs((a @ x.T).T - want)) < 1e-13 * np.max(np.abs(want))


def test_a_drifting_clock_is_resampled_as_the_exact_clock_next_to_it():
    """120.0048 Hz from 1200 Hz (40 ppm off 1/10): the same signal, sampled 40 ppm later at
    each sample, so the outputs differ from the exact clock's by the drift only."""
    x = _x(6000)
    assert resample_plan(1200.0, 120.0048)[0] == "sinc"
    exact = resample(x, 1200.0, 120.0)
    drift = resample(x, 1200.0, 120.0048)
    k = min(exact.shape[1], drift.shape[1]) - 30  # away from the record's end
    rel = np.max(np.abs(drift[:, 30:k] - exact[:, 30:k])) / np.max(np.abs(exact))
    assert 0 < rel < 0.02


def test_rows_sum_to_one_and_stay_within_ten_output_periods():
    a = sinc_operator(2000, 1000.0, 77.7)
    half = 10 * 1000.0 / 77.7
    interior = slice(20, a.shape[0] - 20)
    assert np.allclose(np.asarray(a.sum(axis=1)).ravel()[interior], 1.0, atol=1e-12)
    for i in (0, 50, a.shape[0] - 1):
        cols = a.indices[a.indptr[i] : a.indptr[i + 1]]
        assert np.all(np.abs(cols - i * 1000.0 / 77.7) <= half)


def test_upsampling_at_another_ratio_keeps_the_spline():
    assert resample_plan(100.0, 120.0048)[0] == "spline"
    with pytest.raises(ValueError, match="downsamples"):
        sinc_operator(100, 100.0, 120.0)
