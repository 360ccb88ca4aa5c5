"""A batch killed (kill -9) in a log's warm start or in its cold fallback: ``--resume`` finishes
it exactly as the uninterrupted batch does, nothing evaluated twice; a second batch on the same
folder meanwhile is refused with the holder's pid."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import yaml
from _helpers import ROOT, run_cli, stage_points
from batch_logs import TRUTH_LOGS, make_folder, write_config

WARM_LOG = TRUTH_LOGS[1].removesuffix(".csv")  # started from the reference's values

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_batch_resume")


@pytest.fixture(scope="module")
def setups(tmp_path_factory):
    """kind -> (config, data dir, uninterrupted batch folder); "fallback": every warm attempt
    counts as poor (fallback_ratio tiny), so the log is refitted cold."""
    base = tmp_path_factory.mktemp("batch-resume")
    data = make_folder(base / "logs", drift=False, corrupt=False, n_truth=2)
    out = {}
    for kind in ("warm", "fallback"):
        (base / kind).mkdir()
        cfg = write_config(base / kind, data / TRUTH_LOGS[0])
        if kind == "fallback":
            d = yaml.safe_load(cfg.read_text())
            d["batch"] = {"fallback_ratio": 1e-9}
            cfg.write_text(yaml.safe_dump(d, sort_keys=False))
        whole = base / kind / "whole"
        proc = run_cli("batch", cfg, data, "--out", whole, "--quiet", "--no-report")
        assert proc.returncode == 0, proc.stderr
        out[kind] = (cfg, data, whole)
    return out


def _rows(path):
    try:
        return max(len(path.read_text().splitlines()) - 1, 0)
    except FileNotFoundError:
        return 0


def _attempt(run_dir):
    try:
        return json.loads((run_dir / "batch.json").read_text()).get("attempt")
    except (OSError, ValueError):
        return None


def _fitting(run_dir):
    try:
        return json.loads((run_dir / "fit.json").read_text()).get("status") == "running"
    except (OSError, ValueError):
        return False


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["warm", "fallback"])
def test_killed_batch_resumes_to_the_uninterrupted_result(tmp_path, setups, kind):
    cfg, data, whole = setups[kind]
    out = tmp_path / "out"
    args = ["batch", str(cfg), str(data), "--out", str(out), "--quiet", "--no-report"]
    proc = subprocess.Popen([sys.executable, "-m", "tbmcal.cli", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    attempt = "warm" if kind == "warm" else "cold-fallback"
    run = out / WARM_LOG
    try:
        deadline = time.monotonic() + 300
        half = _rows(whole / WARM_LOG / "history.csv") // 2  # killed halfway through the log
        while not (
            _attempt(run) == attempt and _fitting(run) and _rows(run / "history.csv") >= half
        ):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.005)
        proc.send_signal(signal.SIGSTOP)  # alive, holding the folder, while the second tries
        second = run_cli(*args)
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 1 and len(lines) == 1, second.stderr
        assert lines[0].startswith(f"tbmcal: error: {out / '.lock'}: this run directory is in "
                                   f"use by tbmcal batch (pid {proc.pid} on host")  # fmt: skip
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
    done = pd.read_csv(run / "history.csv")

    res = run_cli(*args, "--resume")
    assert res.returncode == 0, res.stderr
    hist = pd.read_csv(run / "history.csv")
    ref = pd.read_csv(whole / WARM_LOG / "history.csv")
    points = stage_points(hist)
    assert len(points) == len(set(points)), "an evaluation was repeated"
    assert points[: len(done)] == stage_points(done)
    assert points == stage_points(ref)
    assert hist["index"].tolist() == list(range(len(hist)))
    fit = json.loads((run / "fit.json").read_text())
    fit_ref = json.loads((whole / WARM_LOG / "fit.json").read_text())
    assert fit["objective_after"] == fit_ref["objective_after"]
    assert fit["parameters"] == fit_ref["parameters"]
    summary = pd.read_csv(out / "summary.csv").set_index("file")
    summary_ref = pd.read_csv(whole / "summary.csv").set_index("file")
    cols = ["result", "objective", "start", "nfev", "k1", "k2", "k3", "k4"]
    pd.testing.assert_frame_equal(summary[cols], summary_ref[cols])
    assert summary.loc[f"{WARM_LOG}.csv", "start"] == ("warm" if kind == "warm" else attempt)
