"""Kill and resume, the same results in process, in a process pool and on Dask, and units."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _helpers import target_rows
from batch_logs import K_TRUE, TRUTH_LOGS, make_log, write_config

from tbmcal.app.batch import run_batch
from tbmcal.app.batch_tables import physical_band
from tbmcal.app.batch_worker import log_time
from tbmcal.config import Config, load_config
from tbmcal.exceptions import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def _folder(tmp_path: Path, n: int, seed0: int) -> Path:
    data = tmp_path / "logs"
    data.mkdir()
    for i, name in enumerate(TRUTH_LOGS[:n]):
        make_log(data / name, K_TRUE, seed0 + i)
    return data


@pytest.mark.slow
def test_kill_mid_batch_then_resume_loses_nothing(tmp_path):
    data = _folder(tmp_path, 3, 70)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=1500)
    out = tmp_path / "out"
    code = (
        "from tbmcal.app.batch import run_batch\n"
        f"run_batch({str(cfg)!r}, {str(data)!r}, out={str(out)!r}, warm_start='none', "
        "progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    first, second = out / Path(TRUTH_LOGS[0]).stem, out / Path(TRUTH_LOGS[1]).stem
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            st = _state(first)
            if st.get("state") == "done" and target_rows(second / "history.csv") > 20:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the batch finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(30)
    assert _state(first)["state"] == "done"
    killed_mid_fit = _state(second).get("state") == "running"
    done_before = {p.name: p.stat().st_mtime_ns for p in [first / "fit.json"]}

    res = run_batch(cfg, data, out=out, warm_start="none", resume=True, progress=False)
    st = res.summary.set_index("file")["status"]
    assert st[TRUTH_LOGS[0]] == "skipped"
    assert st[TRUTH_LOGS[1]] == "ok" and st[TRUTH_LOGS[2]] == "ok"
    assert {p.name: p.stat().st_mtime_ns for p in [first / "fit.json"]} == done_before
    for name in TRUTH_LOGS[:3]:
        assert json.loads((out / Path(name).stem / "fit.json").read_text())["status"] == "ok"
    assert killed_mid_fit
    s = json.loads((second / "fit.json").read_text())  # continued from its history.csv
    assert s["evaluations_this_run"] < s["nfev"]


def _state(run_dir: Path) -> dict:
    try:
        return json.loads((run_dir / "batch.json").read_text())
    except (OSError, ValueError):
        return {}


def _values(res) -> pd.DataFrame:
    cols = ["file", "status", "start", "objective", "nfev", "k1", "k2", "k3", "k4"]
    cols += [c for c in res.summary.columns if c.startswith("error_")]
    return res.summary[cols].reset_index(drop=True)


@pytest.mark.slow
def test_same_results_in_process_pool_and_dask(tmp_path):
    data = _folder(tmp_path, 3, 80)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=150)
    kw = {"progress": False, "seed": 3}  # warm start from the reference: deterministic
    one = run_batch(cfg, data, out=tmp_path / "w1", workers=1, **kw)
    two = run_batch(cfg, data, out=tmp_path / "w2", workers=2, **kw)
    assert list(one.summary["start"]) == ["cold", "warm", "warm"]
    pd.testing.assert_frame_equal(_values(one), _values(two), check_exact=True)
    distributed = pytest.importorskip("distributed", reason="needs tbmcal[distributed]")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        dask = run_batch(cfg, data, out=tmp_path / "dask", scheduler=cluster.scheduler_address,
                         **kw)  # fmt: skip
    pd.testing.assert_frame_equal(_values(one), _values(dask), check_exact=True)


def test_scheduler_without_distributed_names_the_extra(tmp_path, monkeypatch):
    data = _folder(tmp_path, 1, 90)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0])
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ConfigError, match=r"tbmcal\[distributed\]"):
        run_batch(cfg, data, out=tmp_path / "out", scheduler="tcp://127.0.0.1:1")


def test_bad_batch_options_are_located(tmp_path):
    data = _folder(tmp_path, 1, 91)
    path = write_config(tmp_path, data / TRUTH_LOGS[0])
    cfg = load_config(path)
    bad = Config({**cfg.data, "batch": {"treshold_pct": 5}}, cfg.path, cfg.sha256)
    with pytest.raises(ConfigError, match=r"batch\.treshold_pct.*threshold_pct"):
        run_batch(bad, data, out=tmp_path / "out")
    with pytest.raises(ConfigError, match="warm_start"):
        run_batch(cfg, data, out=tmp_path / "out", warm_start="sideways")
    with pytest.raises(ConfigError, match="reference log 'nope.csv'"):
        run_batch(cfg, data, out=tmp_path / "out", reference="nope.csv")
    with pytest.raises(ConfigError, match="not a folder"):
        run_batch(cfg, tmp_path / "missing", out=tmp_path / "out")


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("2026-12-01T0800_run.csv", datetime(2026, 12, 1, 8, 0)),
        ("2026-12-01T08:00:30_run.csv", datetime(2026, 12, 1, 8, 0, 30)),
        ("2026-12-01_080015.csv", datetime(2026, 12, 1, 8, 0, 15)),
        ("20261201_0800_run.csv", datetime(2026, 12, 1, 8, 0)),
        ("20261201T080010.csv", datetime(2026, 12, 1, 8, 0, 10)),
        ("20261201_shift.csv", datetime(2026, 12, 1)),
        ("2026-12-01.csv", datetime(2026, 12, 1)),
    ],
)
def test_log_time_from_the_file_name(tmp_path, name, expected):
    p = tmp_path / name
    p.write_text("x\n")
    assert log_time(p) == (expected, "name")


@pytest.mark.parametrize("name", ["run_20261201.csv", "2026-13-01_bad.csv", "202612011.csv"])
def test_log_time_falls_back_to_the_modification_time(tmp_path, name):
    p = tmp_path / name
    p.write_text("x\n")
    os.utime(p, (1_800_000_000, 1_800_000_000))
    assert log_time(p) == (datetime(2027, 1, 15, 8, 0), "mtime")


def test_physical_band_log_and_linear():
    lo, hi = physical_band(2.0e6, 0.1, [5e5, 2e7], "log")
    assert np.isclose(hi / 2.0e6, 40**0.1) and np.isclose(2.0e6 / lo, 40**0.1)
    assert np.allclose(physical_band(1.0, 0.05, [0.5, 2.5], "linear"), (0.9, 1.1))
    assert all(np.isnan(physical_band(1.0, None, [0.5, 2.5], "linear")))
