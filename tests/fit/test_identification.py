"""Identification from the defaults on logs made by an integrator that is not tbmcal's.

Chain logs (tests/chain_logs.py) are the exact first-order-hold discretisation of the
continuous model with 5 % sensor noise. Every fit starts from the middle of bounds that span a
factor 25 per stiffness and uses the default optimizer (``auto``: a global search on the logs'
FRF, then least squares on the waveform).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from _helpers import CONFIGS
from chain_logs import TRUTHS, chain_config, write_chain_log

from tbmcal.app.fitting import fit
from tbmcal.config import load_config
from tbmcal.config.schema import config_from_dict

pytestmark = pytest.mark.slow


def _fit_chain(tmp_path, truth, seed, **kw):
    log = write_chain_log(tmp_path / f"chain_{seed}.csv", truth, seed=seed)
    cfg = config_from_dict(chain_config(log, seed=seed, **kw), base_dir=tmp_path)
    r = fit(cfg, out=tmp_path / f"run_{seed}", progress=False)
    return r, np.array([r.values[f"k{i + 1}"] / truth[i] - 1 for i in range(len(truth))])


@pytest.mark.parametrize("truth", TRUTHS, ids=["truth0", "truth1", "truth2"])
def test_chain_recovered_from_defaults(tmp_path, truth):
    """Three truths × five seeds: every stiffness within 2 %, verdict good, phases recorded."""
    for seed in range(1, 6):
        r, err = _fit_chain(tmp_path, truth, seed)
        assert np.max(np.abs(err)) < 0.02, (seed, err)
        s = r.summary
        assert s["verdict"]["status"] == "good", (seed, s["verdict"])
        phases = [p["phase"] for p in s["phases"]]
        assert "frf" in phases and "candidates" in phases and "local[0]" in phases
        local = next(p for p in s["phases"] if p["phase"] == "local[0]")
        assert set(local["parameters"]) == {"k1", "k2", "k3", "k4"}
        saved = json.loads((r.run_dir / "fit.json").read_text())
        assert saved["verdict"] == s["verdict"]
        assert "verdict" in (r.run_dir / "calibrated.yaml").read_text()


def test_frf_metric_alone(tmp_path):
    """metric frf (no time integration) from the defaults: within 2 % of the truth."""
    r, err = _fit_chain(tmp_path, TRUTHS[1], 2, metric="frf")
    assert np.max(np.abs(err)) < 0.02, err
    assert r.summary["metric"] == "frf"


def test_bound_excluding_truth_is_suspect(tmp_path):
    truth = TRUTHS[0]  # k1 = 3e9: bound it to 0.5e9..1.5e9
    log = write_chain_log(tmp_path / "chain.csv", truth, seed=1)
    cfg = config_from_dict(chain_config(log, bounds={"k1": (5e8, 1.5e9)}), base_dir=tmp_path)
    with pytest.warns(UserWarning, match="k1"):
        r = fit(cfg, out=tmp_path / "run", progress=False)
    v = r.summary["verdict"]
    assert v["status"] == "suspect"
    assert any("k1" in reason and "bound" in reason for reason in v["reasons"]), v


def test_fit_started_at_truth_is_good(tmp_path):
    truth = TRUTHS[1]
    log = write_chain_log(tmp_path / "chain.csv", truth, seed=2)
    cfg = chain_config(log, start=truth, optimizer={"name": "least-squares", "max_evals": 60})
    r = fit(config_from_dict(cfg, base_dir=tmp_path), out=tmp_path / "run", progress=False)
    assert r.summary["verdict"]["status"] == "good", r.summary["verdict"]
    assert r.summary["verdict"]["noise_floor"] == pytest.approx(0.05, rel=0.2)  # 5 % noise


def test_wrong_basin_is_suspect(tmp_path):
    """A plain Hooke-Jeeves from the middle of the bounds ends in a wrong basin on this log
    (the failure this verdict exists for): it must not say good."""
    truth = TRUTHS[2]
    log = write_chain_log(tmp_path / "chain.csv", truth, seed=1)
    cfg = chain_config(log, optimizer={"name": "hooke-jeeves", "max_evals": 400})
    with pytest.warns(UserWarning):
        r = fit(config_from_dict(cfg, base_dir=tmp_path), out=tmp_path / "run", progress=False)
    err = np.array([r.values[f"k{i + 1}"] / truth[i] - 1 for i in range(4)])
    assert np.max(np.abs(err)) > 0.05  # the premise: this search does fail here
    assert r.summary["verdict"]["status"] == "suspect"


@pytest.mark.parametrize("truth", TRUTHS, ids=["truth0", "truth1", "truth2"])
def test_output_only_modal_fit(tmp_path, truth):
    """The field case: an unmeasured random force, metric modal on the output-only modes,
    masses known: every stiffness within 3 %."""
    seed = 3
    log = write_chain_log(tmp_path / "chain.csv", truth, seed=seed, force_dof=1)
    cfg = chain_config(log, seed=seed, measured_force=False, metric="modal")
    r = fit(config_from_dict(cfg, base_dir=tmp_path), out=tmp_path / "run", progress=False)
    err = np.array([r.values[f"k{i + 1}"] / truth[i] - 1 for i in range(4)])
    assert np.max(np.abs(err)) < 0.03, err
    assert r.summary["verdict"]["status"] == "good"
    rows = r.errors
    assert list(rows["sensor"]) == ["mode 1", "mode 2", "mode 3", "mode 4"]


def test_berkeley_widened_bounds_every_seed(tmp_path):
    """The shake-table config with stiffness bounds 100-30000 N/m: modes within 2 % of the
    transfer-function peaks 8.1 / 25.2 / 38.9 Hz and verdict good, seeds 1-5."""
    base = load_config(CONFIGS / "berkeley_three_story.yaml")
    for seed in range(1, 6):
        d = copy.deepcopy(dict(base.data))
        for k in ("k1", "k2", "k3"):
            d["calibrate"]["parameters"][k]["bounds"] = [100.0, 30000.0]
        cfg = config_from_dict(d, base_dir=base.base_dir)
        r = fit(cfg, out=tmp_path / f"run{seed}", seed=seed, progress=False)
        f = np.array(r.summary["natural_frequencies_hz"][:3])
        assert np.all(np.abs(f / np.array([8.1, 25.2, 38.9]) - 1) < 0.02), (seed, f)
        assert r.summary["verdict"]["status"] == "good", (seed, r.summary["verdict"])
