"""tbmcal sweep --params RUN_DIR: prediction bands from a fit's intervals (issue 13 item 4)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from _helpers import CONFIGS

from tbmcal.app.commands import read_params, simulate
from tbmcal.app.sweep import sweep
from tbmcal.app.sweep_draws import draw_parameters
from tbmcal.cli import main
from tbmcal.exceptions import ConfigError

pytestmark = pytest.mark.filterwarnings("ignore::tbmcal.exceptions.TimeStepWarning")

TWO_MASS = CONFIGS / "two_mass.yaml"
VALUES = [5e5, 1e6, 2e6]


def _fit_json(std_k=2e5, std_m=2.5, rho=0.6, with_interval=False) -> dict:
    k = {"value": 4.0e6, "bounds": [1e6, 1.6e7], "scale": "log", "fixed": False}
    m = {"value": 50.0, "bounds": [30.0, 70.0], "scale": "linear", "fixed": False}
    if with_interval:  # the other engineer's fields: interval_95 (SI) and std
        k["interval_95"] = [4.0e6 * math.exp(-1.96 * std_k / 4e6),
                            4.0e6 * math.exp(1.96 * std_k / 4e6)]  # fmt: skip
        m["interval_95"] = [50.0 - 1.96 * std_m, 50.0 + 1.96 * std_m]
    k["std"], m["std"] = std_k, std_m
    return {
        "status": "ok",
        "parameters": {"k_ground": k, "head.mass": m},
        "identifiability": {
            "parameters": ["k_ground", "head.mass"],
            "correlation": [[1.0, rho], [rho, 1.0]],
            "unit_std": {"k_ground": 1e-4, "head.mass": 1e-4},
        },
    }


def _run_dir(tmp_path, name="run", **kw):
    d = tmp_path / name
    d.mkdir()
    (d / "fit.json").write_text(json.dumps(_fit_json(**kw)))
    return d


def test_read_params_takes_a_run_directory(tmp_path):
    run = _run_dir(tmp_path)
    assert read_params(run) == {"k_ground": 4.0e6, "head.mass": 50.0}
    only_yaml = tmp_path / "yaml_run"
    only_yaml.mkdir()
    (only_yaml / "calibrated.yaml").write_text("calibration:\n  parameters: {k_link: 2.0e6}\n")
    assert read_params(only_yaml) == {"k_link": 2.0e6}
    with pytest.raises(ConfigError, match="calibrated run directory"):
        read_params(tmp_path / "yaml_run" / "..")  # tmp_path: no fit.json, no calibrated.yaml


def test_draws_follow_the_fit_gaussian():
    fit = _fit_json(std_k=2e5, std_m=2.5, rho=0.6)
    draws = draw_parameters(fit, 4000, seed=3)
    assert len(draws) == 4000 and set(draws[0]) == {"k_ground", "head.mass"}
    lk = np.log([d["k_ground"] for d in draws])
    m = np.array([d["head.mass"] for d in draws])
    assert np.std(lk) == pytest.approx(2e5 / 4e6, rel=0.05)  # log space: std / value
    assert np.mean(lk) == pytest.approx(math.log(4e6), abs=0.005)
    assert np.std(m) == pytest.approx(2.5, rel=0.05)
    assert np.corrcoef(lk, m)[0, 1] == pytest.approx(0.6, abs=0.05)
    assert (m >= 30).all() and (m <= 70).all()
    assert draw_parameters(fit, 5, seed=3) == draw_parameters(fit, 5, seed=3)
    # no correlation matrix: independent; no std at all: nothing to draw
    fit["identifiability"].pop("correlation")
    d2 = draw_parameters(fit, 4000, seed=3)
    lk2 = np.log([d["k_ground"] for d in d2])
    assert abs(np.corrcoef(lk2, [d["head.mass"] for d in d2])[0, 1]) < 0.05
    bare = {"parameters": {"k_ground": {"value": 4e6, "bounds": [1e6, 1.6e7], "scale": "log"}}}
    assert draw_parameters(bare, 10) == []


def test_sweep_bands_are_percentiles_of_the_draws(tmp_path):
    run = _run_dir(tmp_path)
    res = sweep(TWO_MASS, "k_link", VALUES, params=run, draws=30, seed=7, out=tmp_path / "sw")
    assert res.status == ["ok"] * 3 and res.n_draws == [30, 30, 30] and res.draws == 30
    table = pd.read_csv(tmp_path / "sw" / "sweep.csv")
    assert list(table.columns) == [
        "k_link", "head_x_rms_m_s2", "head_x_lo", "head_x_hi",
        "frame_x_rms_m_s2", "frame_x_lo", "frame_x_hi", "draws_ok", "status", "message",
    ]  # fmt: skip
    # the line is the calibrated values' RMS, the same as simulate --params
    one = simulate(TWO_MASS, params={**read_params(run), "k_link": VALUES[1]}, out=tmp_path / "s")
    assert res.rms[1, 0] == pytest.approx(one.rms["head_x"], rel=1e-10)
    # the band: the 2.5 / 97.5 percentiles of separate simulate runs of the same draws
    draws = draw_parameters(json.loads((run / "fit.json").read_text()), 30, seed=7)
    rms = [
        simulate(TWO_MASS, params={**d, "k_link": VALUES[1]}, out=tmp_path / f"d{i}").rms
        for i, d in enumerate(draws)
    ]
    for j, s in enumerate(res.sensors):
        lo, hi = np.percentile([r[s] for r in rms], [2.5, 97.5])
        assert res.lo[1, j] == pytest.approx(lo, rel=1e-9)
        assert res.hi[1, j] == pytest.approx(hi, rel=1e-9)
    assert (res.lo < res.hi).all()
    assert (res.lo <= res.rms).all() and (res.rms <= res.hi).all()
    np.testing.assert_allclose(table[["head_x_lo", "frame_x_lo"]].to_numpy(), res.lo, rtol=1e-8)
    assert (tmp_path / "sw" / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_wider_intervals_give_wider_bands(tmp_path):
    narrow = sweep(TWO_MASS, "k_link", VALUES, params=_run_dir(tmp_path, "a", std_k=1e5,
                   std_m=1.0, with_interval=True), draws=40, write=False)  # fmt: skip
    wide = sweep(TWO_MASS, "k_link", VALUES, params=_run_dir(tmp_path, "b", std_k=4e5,
                 std_m=4.0, with_interval=True), draws=40, write=False)  # fmt: skip
    assert ((wide.hi - wide.lo) > (narrow.hi - narrow.lo)).all()


def test_swept_parameter_overrides_its_draw(tmp_path):
    # sweeping a calibrated parameter: its drawn value is replaced by the swept one
    run = _run_dir(tmp_path, std_m=1e-9)  # head.mass practically fixed
    res = sweep(TWO_MASS, "k_ground", [3e6, 5e6], params=run, draws=10, write=False)
    for i, v in enumerate([3e6, 5e6]):
        one = simulate(TWO_MASS, params={"k_ground": v, "head.mass": 50.0},
                       out=tmp_path / f"o{i}")  # fmt: skip
        assert res.lo[i, 0] == pytest.approx(one.rms["head_x"], rel=1e-6)
        assert res.hi[i, 0] == pytest.approx(one.rms["head_x"], rel=1e-6)


def test_without_a_fit_there_is_no_band(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("head.mass: 55.0\n")
    res = sweep(TWO_MASS, "k_link", VALUES, params=params, out=tmp_path / "sw")
    assert res.lo is None and res.draws == 0
    cols = pd.read_csv(tmp_path / "sw" / "sweep.csv").columns
    assert not any(c.endswith(("_lo", "_hi")) for c in cols)
    one = simulate(TWO_MASS, params={"head.mass": 55.0, "k_link": 2e6}, out=tmp_path / "s")
    assert res.rms[2, 0] == pytest.approx(one.rms["head_x"], rel=1e-10)
    bad = tmp_path / "bad.yaml"
    bad.write_text("head.mas: 55.0\n")
    with pytest.raises(ConfigError, match=r"head\.mass"):
        sweep(TWO_MASS, "k_link", VALUES, params=bad, write=False)


def test_cli_params_run_dir_json(tmp_path, capsys):
    run = _run_dir(tmp_path)
    argv = ["sweep", str(TWO_MASS), "--param", "k_link", "--values", "5e5,2e6", "--params",
            str(run), "--draws", "12", "--out", str(tmp_path / "sw"), "--json"]  # fmt: skip
    assert main(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["draws"] == 12 and payload["params"] == str(run)
    for row in payload["rows"]:
        assert row["draws_ok"] == 12
        for s in payload["sensors"]:
            lo, hi = row["band_95"][s]
            assert lo <= row["rms"][s] <= hi
    assert main(argv[:-1]) == 0
    assert "95 % bands from 12 parameter sets drawn from the fit of" in capsys.readouterr().out


def test_mcmc_samples_are_used_when_the_run_has_them(tmp_path):
    run = _run_dir(tmp_path)
    fit = json.loads((run / "fit.json").read_text())
    fit["uncertainty"] = {"method": "mcmc", "mcmc": {"burn_in": 20, "thin": 2, "n_steps": 60}}
    (run / "fit.json").write_text(json.dumps(fit))
    rng = np.random.default_rng(0)
    chain = rng.uniform(0.45, 0.55, size=(70, 8, 2))  # (steps, walkers, free parameters)
    chain[:20] = 0.0  # burn-in: never used
    np.savez(run / "mcmc_state.npz", chain=chain, step=np.int64(70))
    res = sweep(TWO_MASS, "k_link", VALUES, params=run, draws=25, write=False)
    assert res.draws == 25 and res.params_source.endswith("(mcmc samples)")
    from tbmcal.app.sweep_draws import mcmc_parameters

    sets = mcmc_parameters(run, fit, 500)
    assert len(sets) == 20 * 8  # steps 20..59, every second, 8 walkers
    k = np.array([d["k_ground"] for d in sets])
    lo, hi = 1e6, 1.6e7
    assert (k > lo * (hi / lo) ** 0.45 * 0.999).all() and (k < lo * (hi / lo) ** 0.55 * 1.001).all()
    m = np.array([d["head.mass"] for d in sets])
    assert (m > 30 + 0.45 * 40 - 1e-9).all() and (m < 30 + 0.55 * 40 + 1e-9).all()
    # a chain of another dimension than fit.json's free parameters: the Gaussian is used
    np.savez(run / "mcmc_state.npz", chain=chain[..., :1], step=np.int64(70))
    assert mcmc_parameters(run, fit, 10) is None
