"""The report's posterior section: a corner plot from mcmc_state.npz and fit.json's mcmc block
(a faked run directory; no fit)."""

from __future__ import annotations

import json

import numpy as np
from report_helpers import data_uri_png, decode_png, parse

from tbmcal.calibration.mcmc import sample
from tbmcal.report import render_report
from tbmcal.report.plots import corner_plot

PARAMS = {
    "k_link": {"value": 2.0e7, "initial": 1e7, "bounds": [1e6, 1e9], "scale": "log",
               "fixed": False, "drives": ["k_link"]},
    "mass": {"value": 300.0, "initial": 250.0, "bounds": [100.0, 500.0], "scale": "linear",
             "fixed": True, "drives": ["m"]},
    "c_frame": {"value": 0.05, "initial": 0.02, "bounds": [0.0, 0.1], "scale": "linear",
                "fixed": False, "drives": ["c"]},
}  # fmt: skip


def _run(tmp_path, with_state=True):
    run = tmp_path / "run"
    run.mkdir()
    u0 = np.array([np.log(20.0) / np.log(1000.0), 0.5])  # the optimum in the unit cube

    def lp(x):
        return -0.5 * np.sum(((x - u0) / 0.02) ** 2, axis=1)

    post = sample(lp, u0, n_steps=200, seed=1,
                  checkpoint=run / "mcmc_state.npz" if with_state else None)  # fmt: skip
    fit = {
        "status": "ok",
        "parameters": PARAMS,
        "uncertainty": {"method": "mcmc", "mcmc": post.to_dict()},
    }
    (run / "fit.json").write_text(json.dumps(fit))
    return run, post


def test_posterior_section_draws_the_corner_plot(tmp_path, monkeypatch):
    run, post = _run(tmp_path)
    seen = {}
    import tbmcal.report.plots as plots

    real = plots.corner_plot

    def spy(names, samples_si, truths=None, **kw):
        seen.update(names=names, samples=samples_si, truths=truths, **kw)
        return real(names, samples_si, truths, **kw)

    monkeypatch.setattr(plots, "corner_plot", spy)
    out = render_report(run)
    assert "posterior" in {p.stem for p in out.images}
    page = parse(out.html.read_text(encoding="utf-8"))
    assert any("Posterior" in t for t in page.text)
    for img in page.images:
        decode_png(data_uri_png(img["src"]))
    # free parameters only, in fit.json order; unit-cube samples mapped to SI by scale
    assert seen["names"] == ["k_link", "c_frame"]
    assert seen["scales"] == ["log", "linear"]
    assert seen["samples"].shape == post.samples.shape
    expect_k = 1e6 * 1000.0 ** post.samples[:, 0]
    np.testing.assert_allclose(seen["samples"][:, 0], expect_k, rtol=1e-12)
    np.testing.assert_allclose(seen["samples"][:, 1], 0.1 * post.samples[:, 1], rtol=1e-12)
    assert 1.5e7 < np.median(seen["samples"][:, 0]) < 2.7e7  # around the optimum, 2e7


def test_no_state_file_no_section(tmp_path):
    run, _ = _run(tmp_path, with_state=False)
    out = render_report(run)
    assert "posterior" not in {p.stem for p in out.images}


def test_corner_plot_is_a_png():
    rng = np.random.default_rng(0)
    x = np.column_stack([10 ** rng.normal(7, 0.1, 500), rng.normal(0.05, 0.01, 500)])
    png = corner_plot(["k", "c"], x, [1e7, 0.05], scales=["log", "linear"])
    assert decode_png(png).shape[0] > 100
    assert decode_png(corner_plot(["k"], x[:, :1])).ndim == 3
