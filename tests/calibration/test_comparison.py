"""Comparison (the precomputed model grid -> compared signals map) against the direct path.

The direct path is what ``_condition``'s ``to_signals`` did before: resample the simulated
signals to the log's rate, take the simulation window, filter (zero-phase), cut the segment.
It is copied here as it was (``_old_resample``, ``_old_to_signals``), so these tests hold the
new code to the old numbers even where tbmcal.data.signal is refactored; a drifting clock's
downsampling (issue 22: the windowed sinc, no longer a low-pass and a spline) is held to
tbmcal.data.signal.resample, and that to scipy's resample_poly in tests/data/test_sinc_resample.py.
"""

from __future__ import annotations

import copy
import dataclasses
from fractions import Fraction

import numpy as np
import pytest
import scipy.sparse as sp
from _helpers import CONFIGS
from scipy import signal as sps

from tbmcal.app.fit_problem import build_problem
from tbmcal.calibration.comparison import (
    Comparison,
    FiltFilt,
    csr_kernel,
    csr_numpy,
    filtfilt_kernel,
    filtfilt_numpy,
    probe_operator,
)
from tbmcal.calibration.objective import Objective
from tbmcal.config import load_config
from tbmcal.config.schema import Config
from tbmcal.data.signal import FilterSpec, resample, resample_length
from tbmcal.exceptions import DataError

THREE = CONFIGS / "berkeley_three_story.yaml"
BERKELEY_FS = 120.00480019200718  # the three-story log's rate from its time column
RTOL = 1e-9


# -- the path before Comparison, as it was ---------------------------------------------------------
def _old_resample(x, fs_from, fs_to, *, max_denominator=1000):
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[-1]
    n_out = resample_length(n, fs_from, fs_to)
    ratio = fs_to / fs_from
    if abs(ratio - 1.0) < 1e-12:
        return x.copy()
    frac = Fraction(ratio).limit_denominator(max_denominator)
    if frac.numerator > 0 and abs(frac.numerator / frac.denominator / ratio - 1.0) < 1e-9:
        y = sps.resample_poly(x, frac.numerator, frac.denominator, axis=-1)
        return y[..., :n_out]
    from scipy.interpolate import CubicSpline

    if fs_to < fs_from:
        return resample(x, fs_from, fs_to)
    t_in = np.arange(n) / fs_from
    t_out = np.arange(n_out) / fs_to
    return CubicSpline(t_in, x, axis=-1)(np.minimum(t_out, t_in[-1]))


def _old_filter(x, fs, flt):
    sos = flt.sos(fs)
    x = np.asarray(x, dtype=np.float64)
    if sos is None:
        return x.copy()
    if not np.all(np.isfinite(x)):
        raise DataError("cannot filter a signal with NaN or inf values", key=flt.key)
    return sps.sosfiltfilt(sos, x, axis=-1)


def _old_to_signals(y, fs_model, fs, n_sim, seg, flt):
    if abs(fs_model - fs) > 1e-9 * fs:
        y = _old_resample(y, fs_model, fs)
    if y.shape[1] < n_sim:
        raise DataError(f"simulated {y.shape[1]} samples for a window of {n_sim}", key="model.dt")
    return _old_filter(y[:, :n_sim], fs, flt)[:, seg]


def _signals(n_sensors, n, seed=0):
    """Band-limited random walks with a tone: like accelerations, with a large low band."""
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.standard_normal((n_sensors, n)), axis=1)
    x += 5 * np.sin(np.linspace(0, 300, n))[None]
    return x


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# (fs_model, fs_log, method): same rate, integer ratio, rational up, a drifting clock
RATES = {
    "same": (120.0, 120.0, "same"),
    "model_10x": (1200.0, 120.0, "poly"),
    "berkeley_dt": (1 / 8.333e-4, BERKELEY_FS, "poly"),  # 1/10 to 4e-15: the FIR path
    "drift_dt_8333us": (1 / 8.333e-4, 120.0048, "sinc"),  # 1.6e-9 off 1/10
    "drift_1200": (1200.0, BERKELEY_FS, "sinc"),
    "up_3x": (100.0, 300.0, "poly"),
    "up_drift": (100.0, BERKELEY_FS, "spline"),
}
FILTERS = {
    "none": FilterSpec(),
    "lowpass": FilterSpec(lowpass_hz=30.0),
    "highpass": FilterSpec(highpass_hz=1.0),
    "bandpass": FilterSpec(highpass_hz=1.0, lowpass_hz=50.0),
}


def _case(rates, n_model=4000, tail=3, seg_start=60):
    fs_model, fs, method = RATES[rates]
    n_out = resample_length(n_model, fs_model, fs) if method != "same" else n_model
    n_sim = n_out - tail
    return fs_model, fs, method, n_model, n_sim, slice(seg_start, n_sim)


@pytest.mark.parametrize("flt", list(FILTERS))
@pytest.mark.parametrize("rates", list(RATES))
def test_equals_old_path(rates, flt):
    fs_model, fs, method, n_model, n_sim, seg = _case(rates)
    c = Comparison(n_model, fs_model, fs, n_sim, seg, FILTERS[flt])
    assert c.method == method
    assert c.exact_operator
    y = _signals(3, n_model)
    got = c.apply(y)
    want = _old_to_signals(y, fs_model, fs, n_sim, seg, FILTERS[flt])
    assert got.shape == want.shape == (3, n_sim - seg.start)
    assert got.flags.c_contiguous
    assert _rel(got, want) < RTOL
    if method != "spline":  # the FIR's and the filter's own operations: to rounding
        assert _rel(got, want) < 1e-13


def test_comparison_twins_agree():
    """kernel=False (the numpy twins) gives the kernels' result."""
    for rates in ("drift_1200", "model_10x", "same"):
        fs_model, fs, _, n_model, n_sim, seg = _case(rates)
        y = _signals(2, n_model, seed=3)
        a = Comparison(n_model, fs_model, fs, n_sim, seg, FILTERS["bandpass"]).apply(y)
        b = Comparison(n_model, fs_model, fs, n_sim, seg, FILTERS["bandpass"], kernel=False)
        assert np.allclose(a, b.apply(y), rtol=0, atol=1e-13 * np.max(np.abs(a)))


def test_shape_and_segment():
    fs_model, fs, _, n_model, n_sim, _ = _case("drift_1200")
    y = _signals(2, n_model)
    seg = slice(37, n_sim - 5)
    c = Comparison(n_model, fs_model, fs, n_sim, seg)  # no filter: the segment of the window
    window = c.resampled(y)
    assert window.shape == (2, n_sim)
    assert np.array_equal(c.apply(y), window[:, seg])
    assert c.n_seg == seg.stop - seg.start
    assert _rel(window, _old_resample(y, fs_model, fs)[:, :n_sim]) < 1e-12
    # with a filter: the whole window filtered, then cut
    f = FILTERS["bandpass"]
    cf = Comparison(n_model, fs_model, fs, n_sim, seg, f)
    assert np.allclose(cf.apply(y), _old_filter(window, fs, f)[:, seg], rtol=0, atol=1e-12)
    # one sensor, and a batch of five
    for m in (1, 5):
        ym = _signals(m, n_model, seed=m)
        assert cf.apply(ym).shape == (m, seg.stop - seg.start)
    with pytest.raises(ValueError, match="expected simulated signals"):
        cf.apply(y[:, :-1])


@pytest.mark.parametrize("rates", ["same", "model_10x", "drift_1200"])
def test_short_simulation_same_error(rates):
    fs_model, fs, method, n_model, n_sim, seg = _case(rates, tail=0)
    y = _signals(2, n_model)
    with pytest.raises(DataError) as old:
        _old_to_signals(y, fs_model, fs, n_sim + 1, seg, FILTERS["none"])
    with pytest.raises(DataError) as new:
        Comparison(n_model, fs_model, fs, n_sim + 1, seg).apply(y)
    assert str(new.value) == str(old.value)
    assert new.value.key == old.value.key == "model.dt"


def test_non_finite_with_filter_is_a_data_error():
    fs_model, fs, _, n_model, n_sim, seg = _case("model_10x")
    y = _signals(2, n_model)
    y[1, 2000] = np.nan  # log sample 200, in the segment
    with pytest.raises(DataError, match="NaN or inf"):
        Comparison(n_model, fs_model, fs, n_sim, seg, FILTERS["bandpass"]).apply(y)
    out = Comparison(n_model, fs_model, fs, n_sim, seg).apply(y)  # no filter: NaN passes
    assert np.isnan(out[1]).any() and np.isfinite(out[0]).all()


# -- the kernels and their twins -------------------------------------------------------------------
@pytest.mark.parametrize(
    "sos",
    [
        sps.butter(8, 54.0, "lowpass", fs=1200.0, output="sos"),
        sps.butter(4, [1.0, 50.0], "bandpass", fs=120.0, output="sos"),
        sps.butter(3, 10.0, "highpass", fs=120.0, output="sos"),  # odd: a first-order section
    ],
)
def test_filtfilt_kernel_twin_and_scipy(sos):
    x = _signals(3, 900, seed=5)
    f, g = FiltFilt(sos), FiltFilt(sos, kernel=False)
    want = sps.sosfiltfilt(sos, x, axis=-1)
    assert np.array_equal(g(x.T).T, want)  # the twin: scipy's own passes, bit for bit
    assert _rel(f(x.T).T, want) < 1e-14
    ext = np.ascontiguousarray(_signals(2, 300, seed=6).T)
    assert _rel(filtfilt_kernel(f.sos, f.zi, ext), filtfilt_numpy(f.sos, f.zi, ext)) < 1e-14
    with pytest.raises(ValueError, match="padlen"):
        f(x[:, : f.edge].T)


@pytest.mark.parametrize("m", [1, 3, 4, 6])
def test_csr_kernel_twin(m):
    rng = np.random.default_rng(m)
    a = sp.random(50, 80, density=0.2, random_state=rng, format="csr")
    a.indptr, a.indices = a.indptr.astype(np.int64), a.indices.astype(np.int64)
    x = rng.standard_normal((80, m))
    want = csr_numpy(a.indptr, a.indices, a.data, x)
    assert np.allclose(csr_kernel(a.indptr, a.indices, a.data, x), want, rtol=0, atol=1e-13)
    assert np.allclose(want, a.toarray() @ x, rtol=0, atol=1e-13)


def test_probe_operator_recovers_a_banded_map():
    rng = np.random.default_rng(2)
    n, rows, w = 300, 70, 6
    centres = np.linspace(3, n - 2, rows)
    dense = np.zeros((rows, n))
    for i, c in enumerate(np.rint(centres).astype(int)):
        lo, hi = max(c - w, 0), min(c + w + 1, n)
        dense[i, lo:hi] = rng.standard_normal(hi - lo)
    op = probe_operator(lambda x: x @ dense.T, n, centres, w, chunk=5)
    assert np.array_equal(op.toarray(), dense)
    small = probe_operator(lambda x: x @ dense[:, :20].T, 20, centres, 12)  # n <= 2w + 1
    assert np.allclose(small.toarray(), dense[:, :20])


# -- the shake-table config's fit objective ------------------------------------------------------
def _berkeley(dt=None):
    cfg = load_config(THREE)
    if dt is None:
        return cfg
    data = copy.deepcopy(dict(cfg.data))
    data["model"]["dt"] = dt
    return Config(data, cfg.path, cfg.sha256)


def _old_condition(problem, c):
    sc = problem.scenarios[0]
    m = sc.measurement
    n_sim = m.simulation.stop - m.simulation.start
    seg = slice(m.segment.start - m.simulation.start, m.segment.stop - m.simulation.start)
    fs_model = 1.0 / sc.model.dt

    class OldComparison:
        def apply(self, y):
            return _old_to_signals(y, fs_model, m.fs, n_sim, seg, m.spec.filter)

    return dataclasses.replace(c, comparison=OldComparison())


@pytest.mark.parametrize("dt", [None, 1 / 1200], ids=["as_configured", "drifting_clock"])
def test_berkeley_objective_unchanged(dt):
    """configs/berkeley_three_story.yaml at its initial parameters: the same objective and
    residuals as the old path (as configured the log's 120.0048 Hz is 1/10 of the model's rate
    and the FIR path runs; with dt = 1/1200 s the windowed sinc)."""
    problem = build_problem(_berkeley(dt))
    obj = problem.objective
    c = obj.conditions[0]
    assert c.comparison.method == ("poly" if dt is None else "sinc")
    old = Objective([_old_condition(problem, c)], obj.targets)
    values = [problem.space.targets(problem.space.x0())]
    new_ev, old_ev = obj.evaluate(values)[0], old.evaluate(values)[0]
    assert new_ev.ok and old_ev.ok
    assert abs(new_ev.objective - old_ev.objective) <= 1e-6 * abs(old_ev.objective)
    assert abs(new_ev.objective - old_ev.objective) <= 1e-12 * abs(old_ev.objective)
    assert np.allclose(new_ev.residuals, old_ev.residuals, rtol=0, atol=1e-12)
