"""Fit options and time bases that are easy to get wrong."""

from __future__ import annotations

import numba
import pandas as pd
import yaml
from _helpers import CONFIGS, ROOT

from tbmcal.app.fitting import fit


def test_workers_do_not_leak_into_later_fits(tmp_path):
    before = numba.get_num_threads()
    fit(CONFIGS / "synthetic_recovery.yaml", out=tmp_path / "run", workers=1, max_evals=8,
        progress=False)  # fmt: skip
    assert numba.get_num_threads() == before


def test_model_step_that_does_not_divide_the_log_step(tmp_path):
    """dt = 1.5 ms against a 5 ms log: the grid reaches the window's last sample."""
    data = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    data["model"]["dt"] = 0.0015
    data["measurement"]["file"] = str(ROOT / data["measurement"]["file"])
    data["measurement"]["segment"] = {"start_s": 2.0}  # to the log's last sample
    cfg = tmp_path / "dt.yaml"
    cfg.write_text(yaml.safe_dump(data))
    res = fit(cfg, out=tmp_path / "run", max_evals=6, progress=False)
    assert res.summary["status"] == "ok"
    errors = pd.read_csv(tmp_path / "run" / "errors.csv")
    assert list(errors["sensor"]) == ["a1", "a2", "a3", "a4"]
    assert (errors["error_after_pct"] <= errors["error_before_pct"] + 1e-9).all()


def test_an_unseeded_fit_records_the_seed_it_drew(tmp_path):
    data = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    data["measurement"]["file"] = str(ROOT / data["measurement"]["file"])
    del data["calibrate"]["seed"]
    cfg = tmp_path / "unseeded.yaml"
    cfg.write_text(yaml.safe_dump(data))
    first = fit(cfg, out=tmp_path / "a", max_evals=40, progress=False)
    seed = first.summary["seed"]
    assert isinstance(seed, int)
    again = fit(cfg, out=tmp_path / "b", max_evals=40, seed=seed, progress=False)
    assert again.parameters == first.parameters
