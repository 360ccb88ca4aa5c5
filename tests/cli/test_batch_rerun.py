"""A batch rerun as a user runs it (issue 14): a failed log stays ``failed`` in summary.csv and
``this_run`` says it was not retried; a rerun with nothing new renders no unchanged report
again (the timing is in the issue's report, not asserted here)."""

from __future__ import annotations

import sys

import pandas as pd
import pytest
import yaml
from _helpers import ROOT, run_cli

DEMO = ROOT / "measurements" / "batch_demo"


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_rerun_keeps_failed_status_and_leaves_reports_alone(tmp_path):
    sys.path.insert(0, str(DEMO))
    from make_batch_demo import K_TRUE, make_log

    logs = tmp_path / "logs"
    logs.mkdir()
    good, bad = "2026-12-01T0800_a.csv", "2026-12-02T0800_corrupt.csv"
    make_log(logs / good, K_TRUE, seed=5)
    (logs / bad).write_bytes(b"time_s,F2_N\n\x00\x01\xff garbage\n")
    cfg = yaml.safe_load((DEMO / "batch_demo.yaml").read_text())
    cfg["measurement"]["file"] = str(logs / good)
    cfg["calibrate"]["optimizer"]["max_evals"] = 60
    path = tmp_path / "batch.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    out = tmp_path / "out"

    first = run_cli("batch", path, logs, "--out", out, "--quiet")
    assert first.returncode == 0, first.stderr
    s = pd.read_csv(out / "summary.csv").set_index("file")
    assert s.loc[bad, "status"] == "failed" and s.loc[good, "status"] == "ok"
    assert set(s["this_run"]) == {"calibrated", "calibrated (failed)"}

    second = run_cli("batch", path, logs, "--out", out)
    assert second.returncode == 0, second.stderr
    s = pd.read_csv(out / "summary.csv").set_index("file")
    assert s.loc[bad, "status"] == "failed", "a failed log must not turn into 'skipped'"
    assert s.loc[bad, "this_run"].startswith("not retried")
    assert s.loc[good, "status"] == "skipped" and s.loc[good, "result"] == "ok"

    watched = [out / "2026-12-01T0800_a" / "report.html", out / "summary.csv",
               out / "drift.png", out / "report.html"]  # fmt: skip
    before = [p.stat().st_mtime_ns for p in watched]
    third = run_cli("batch", path, logs, "--out", out)
    assert third.returncode == 0, third.stderr
    assert "report.html is up to date" in third.stdout
    after = [p.stat().st_mtime_ns for p in watched]
    assert after == before  # nothing new: nothing rewritten, nothing rendered again
