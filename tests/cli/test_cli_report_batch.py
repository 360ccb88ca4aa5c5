"""`tbmcal report` and `tbmcal batch` as a user runs them: real subprocesses, real files."""

from __future__ import annotations

import json
import sys

import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, ROOT, run_cli

DEMO = ROOT / "measurements" / "batch_demo"


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_fit_then_report(tmp_path):
    run = tmp_path / "run"
    fit = run_cli("fit", CONFIGS / "synthetic_recovery.yaml", "--out", run, "--max-evals", "40")
    assert fit.returncode == 0, fit.stderr
    rep = run_cli("report", run, "--json")
    assert rep.returncode == 0, rep.stderr
    out = json.loads(rep.stdout)
    assert out["status"] == "ok"
    assert (run / "report.html").stat().st_size > 10_000
    assert (run / "report.md").is_file()
    assert all((run / "report_files").joinpath(p).is_file() for p in map(str, out["images"]))


def test_report_of_a_missing_folder_is_bad_input(tmp_path):
    rep = run_cli("report", tmp_path / "nowhere")
    assert rep.returncode == 1
    assert "Traceback" not in rep.stderr
    assert "nowhere" in rep.stderr


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_batch_counts_data_failures_and_exits_0(tmp_path):
    sys.path.insert(0, str(DEMO))
    from make_batch_demo import K_TRUE, make_log

    logs = tmp_path / "logs"
    logs.mkdir()
    make_log(logs / "2026-12-01T0800_a.csv", K_TRUE, seed=3)
    make_log(logs / "2026-12-02T0800_b.csv", K_TRUE, seed=4)
    rows = "".join(f"{i * 0.0025},{i % 3}\n" for i in range(3000))
    (logs / "2026-12-03T0800_bad.csv").write_text("time_s,A1\n" + rows)  # channels missing
    cfg = yaml.safe_load((DEMO / "batch_demo.yaml").read_text())
    cfg["measurement"]["file"] = str(logs / "2026-12-01T0800_a.csv")
    cfg["calibrate"]["optimizer"]["max_evals"] = 120
    path = tmp_path / "batch.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))

    out = tmp_path / "out"
    res = run_cli("batch", path, logs, "--out", out, "--quiet", "--no-report")
    assert res.returncode == 0, res.stderr
    summary = pd.read_csv(out / "summary.csv").set_index("file")
    assert summary.loc["2026-12-03T0800_bad.csv", "status"] == "failed"
    assert "F2_N" in summary.loc["2026-12-03T0800_bad.csv", "reason"]
    assert (summary.drop("2026-12-03T0800_bad.csv")["status"] == "ok").all()

    again = run_cli("batch", path, logs, "--out", out)
    assert again.returncode == 0, again.stderr
    assert "0 calibrated, 2 unchanged (skipped), 1 failed (1 of them unchanged" in again.stdout
    assert "1 unchanged log(s) had failed before" in again.stdout
    assert "2026-12-03T0800_bad.csv" in again.stdout
    assert (out / "report.html").is_file()
