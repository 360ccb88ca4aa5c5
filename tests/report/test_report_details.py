"""Issue 14's report details: the measured trace on top of the fit, the search start and the
error table's 'before' explained, PSD axes limited to the data's dynamic range, the wall time
saying what it includes, and a batch rerun that does not render unchanged reports again."""

from __future__ import annotations

import io
import os
import time

import numpy as np
import pytest
from report_helpers import parse

from tbmcal.report import plots, render_report
from tbmcal.report.freshness import report_is_current


def _text(out) -> str:
    return " ".join(parse(out.html.read_text(encoding="utf-8")).text)


def test_before_and_search_start_are_explained(report):
    text = _text(report)
    assert "search start" in text
    assert "Before: the model with the config's own values" in text
    assert "before: the model at the config's own values" in text


def test_wall_time_says_it_includes_the_compile(report):
    assert "one-time numba compile" in _text(report)


def _line_zorders(png_fn, *args, **kwargs):
    """The zorder of each labelled line a plot function draws (matplotlib Axes.plot spied)."""
    from matplotlib.axes import Axes

    seen: list[tuple[str, float]] = []
    real_plot, real_semilogy = Axes.plot, Axes.semilogy

    def spy(real):
        def f(self, *a, **kw):
            lines = real(self, *a, **kw)
            for ln in lines:
                if ln.get_label() in ("measured", "after", "calibrated", "before"):
                    seen.append((ln.get_label(), ln.get_zorder(), ln.get_linestyle()))
            return lines

        return f

    Axes.plot, Axes.semilogy = spy(real_plot), spy(real_semilogy)
    try:
        png_fn(*args, **kwargs)
    finally:
        Axes.plot, Axes.semilogy = real_plot, real_semilogy
    return seen


def test_measured_and_calibrated_traces_stay_distinct():
    """Spectra: the measured line on top of the fit. Time series: measured solid, the
    calibrated model dashed on top (the black shows through its gaps), before dotted."""
    t = np.arange(2000) / 200.0
    x = np.sin(2 * np.pi * 5 * t)
    chans = [("a1", x, 0.8 * x, x + 1e-4)]
    z, style = {}, {}
    for label, zo, _ls in _line_zorders(plots.psd_overlay, t, chans, unit="m/s2"):
        z.setdefault(label, zo)
    assert z["measured"] > z["after"] > z["before"], z
    z = {}
    for label, zo, ls in _line_zorders(plots.time_series, t, chans, unit="m/s2"):
        z.setdefault(label, zo)
        style.setdefault(label, ls)
    assert z["calibrated"] > z["measured"] > z["before"], z
    assert style["measured"] == "-" and style["calibrated"] not in ("-", "solid"), style
    assert style["before"] == ":", style


def test_psd_limits_follow_the_data_not_the_model_tail():
    f = np.linspace(0.1, 100, 1000)
    measured = 1e-2 * np.exp(-((f - 10) ** 2) / 20) + 1e-6
    tail = 1e-22 * np.ones_like(f)  # a model spectrum that ends 16 decades down
    (lo, hi), xhi = plots.psd_limits({"measured": (f, measured), "before": (f, tail)}, 100.0)
    assert hi > 1e-2 and lo >= hi * 10.0**-plots.PSD_DECADES and lo > 1e-12
    assert xhi == 100.0
    # a low-passed log: the x axis stops where the data drop into the floor
    low = np.where(f < 40, measured, 1e-14)
    (lo, hi), xhi = plots.psd_limits({"measured": (f, low)}, 100.0)
    assert 40 <= xhi < 50


def test_psd_panel_y_axis_is_limited(monkeypatch):
    """A flat simulated tail 1e-20 below the data does not set the y axis."""
    from matplotlib.axes import Axes

    limits = []
    real = Axes.set_ylim

    def spy(self, *a, **kw):
        limits.append(a)
        return real(self, *a, **kw)

    monkeypatch.setattr(Axes, "set_ylim", spy)
    t = np.arange(4000) / 200.0
    rng = np.random.default_rng(0)
    meas = rng.standard_normal(t.size)
    plots.psd_overlay(t, [("a1", meas, 1e-10 * meas, meas)], unit="m/s2")
    ((lo, hi),) = [a for a in limits if len(a) == 2]
    assert hi / lo <= 10.0 ** (plots.PSD_DECADES + 1e-9)
    assert lo > 1e-6  # the 'before' curve, 1e-20 times the data, is below the axis


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_report_is_current_until_a_run_file_changes(run_copy):
    assert not report_is_current(run_copy)
    render_report(run_copy)
    assert report_is_current(run_copy)
    later = time.time() + 5
    os.utime(run_copy / "fit.json", (later, later))
    assert not report_is_current(run_copy)


def test_plot_functions_return_png_bytes():
    t = np.arange(400) / 100.0
    x = np.sin(t)
    png = plots.psd_overlay(t, [("a", x, None, x)], unit="g")
    assert io.BytesIO(png).read(8) == b"\x89PNG\r\n\x1a\n"


def test_batch_listing_calls_a_killed_log_interrupted(tmp_path):
    """A log's fit.json that still says running with no live lock holder was killed."""
    import json

    from tbmcal._lock import RunLock
    from tbmcal.report.batch_page import _fit_status

    rd = tmp_path / "log1"
    rd.mkdir()
    (rd / "fit.json").write_text(json.dumps({"status": "running"}))
    assert _fit_status(rd) == "interrupted"
    lock = RunLock(rd, "test").acquire()
    try:
        assert _fit_status(rd) == "running"
    finally:
        lock.release()


def test_rms_envelope_is_the_metrics_moving_rms_and_skips_gaps():
    """The envelope of the time-series figure: calibration.metrics.moving_rms over windows of
    window_s, a NaN sample left out of its window's mean, an all-NaN window not drawn."""
    t = np.arange(1000) / 100.0  # 100 Hz: 1 s windows of 100 samples
    x = np.sin(2 * np.pi * 3.0 * t) * (1.0 + t)
    tc, r = plots.rms_envelope(t, x, 1.0)
    np.testing.assert_allclose(tc, t.reshape(10, 100).mean(axis=1))
    np.testing.assert_allclose(r, np.sqrt((x.reshape(10, 100) ** 2).mean(axis=1)), rtol=1e-12)
    x[150:160] = np.nan
    x[300:400] = np.nan
    _, r = plots.rms_envelope(t, x, 1.0)
    w = x.reshape(10, 100)
    expected = [np.sqrt(np.mean(v[np.isfinite(v)] ** 2)) if np.isfinite(v).any() else np.nan
                for v in w]  # fmt: skip
    np.testing.assert_allclose(r, expected, rtol=1e-12)
    assert np.isnan(r[3]) and np.isfinite(r[1])
