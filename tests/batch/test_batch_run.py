"""A batch over synthetic logs: failures, drift flags, incremental reruns, watch mode."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from batch_logs import CORRUPT_LOG, DRIFT_LOG, K_TRUE, TRUTH_LOGS, make_log, write_config

from tbmcal.app.batch import BatchInterrupted, run_batch

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_batch_run")]


@pytest.fixture(scope="module")
def first_run(logs_and_config, tmp_path_factory):
    data, cfg = logs_and_config
    out = tmp_path_factory.mktemp("out") / "batch"
    # the intervals alone decide (drift_min_pct 0, the default): on these demo logs the
    # unchanged machine's |z| stays below 3 and the 25 % drop of k2 has |z| in the hundreds
    return data, cfg, out, run_batch(cfg, data, out=out, progress=False)


def test_outcomes_and_summary(first_run):
    data, _, out, res = first_run
    c = res.counts
    assert (c["total"], c["ok"], c["failed"], c["skipped"]) == (6, 5, 1, 0)
    assert res.data_failures == 1 and res.other_failures == 0 and res.exit_code == 0
    s = pd.read_csv(out / "summary.csv")
    assert list(s.columns[:6]) == ["file", "sha256", "log_time", "status", "reason", "objective"]
    for col in ("error_a1_pct", "error_a4_pct", "k1", "k2", "k3", "k4"):
        assert col in s.columns
    assert list(s["log_time"]) == sorted(s["log_time"])  # time order
    bad = s[s["file"] == CORRUPT_LOG].iloc[0]
    assert bad["status"] == "failed" and bad["failure_kind"] == "data"
    assert CORRUPT_LOG in bad["reason"] and "binary" in bad["reason"]
    ok = s[s["status"] == "ok"]
    assert ok["objective"].notna().all() and (ok["objective"] < 0.2).all()
    # the reference is fitted cold, the others start warm from it
    assert ok.set_index("file").loc[TRUTH_LOGS[0], "start"] == "cold"
    assert set(ok["start"].iloc[1:]) <= {"warm", "cold-fallback"}
    for name in TRUTH_LOGS + [DRIFT_LOG]:
        run = out / Path(name).stem
        assert (run / "fit.json").exists() and (run / "calibrated.yaml").exists()
    assert (out / "drift.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_drift_flags_only_the_drifted_stiffness(first_run):
    _, _, out, res = first_run
    d = pd.read_csv(out / "drift.csv")
    assert set(d.columns) >= {"log", "log_time", "parameter", "value", "lower", "upper",
                              "reference", "change_pct", "z", "flagged"}  # fmt: skip
    flagged = d[d["flagged"]]
    assert list(zip(flagged["log"], flagged["parameter"], strict=True)) == [(DRIFT_LOG, "k2")]
    change = float(flagged["change_pct"].iloc[0])
    assert -32 < change < -18  # truth: -25 %
    assert float(flagged["z"].iloc[0]) < -3.0
    assert (d["lower"] <= d["value"]).all() and (d["value"] <= d["upper"]).all()
    assert res.reference == TRUTH_LOGS[0]


def test_rerun_skips_everything(first_run):
    data, cfg, out, _ = first_run
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/fit.json")}
    res = run_batch(cfg, data, out=out, progress=False)
    assert res.fitted == 0
    # an unchanged ok log reads skipped; one that failed before stays failed (issue 14)
    st = res.summary.set_index("file")["status"]
    assert st[CORRUPT_LOG] == "failed" and set(st.drop(CORRUPT_LOG)) == {"skipped"}
    assert set(res.summary["this_run"]) == {"not retried (unchanged since the last run)"}
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/fit.json")} == before
    # skipped rows keep the calibrated values, so drift is unchanged
    assert list(res.drift[res.drift["flagged"]]["log"]) == [DRIFT_LOG]
    bad = res.summary.set_index("file").loc[CORRUPT_LOG]
    assert bad["result"] == "failed" and "binary" in bad["reason"]
    assert res.data_failures == 0 and res.exit_code == 0


def test_changed_and_new_logs_are_calibrated(first_run, tmp_path):
    data0, _, out0, _ = first_run
    data, out = tmp_path / "logs", tmp_path / "out"
    shutil.copytree(data0, data)
    shutil.copytree(out0, out)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0])  # same content: same config sha256
    make_log(data / TRUTH_LOGS[2], K_TRUE, seed=99)  # modified
    make_log(data / "2026-12-06T0800_new.csv", K_TRUE, seed=98)  # new
    res = run_batch(cfg, data, out=out, progress=False)
    st = res.summary.set_index("file")["status"]
    assert st[TRUTH_LOGS[2]] == "ok" and st["2026-12-06T0800_new.csv"] == "ok"
    assert res.fitted == 2
    assert (st.drop([TRUTH_LOGS[2], "2026-12-06T0800_new.csv", CORRUPT_LOG]) == "skipped").all()
    assert st[CORRUPT_LOG] == "failed"  # not retried, and still failed (issue 14)
    state = json.loads((out / Path(TRUTH_LOGS[2]).stem / "batch.json").read_text())
    assert state["state"] == "done" and state["start_from"] == TRUTH_LOGS[0]


def test_warm_fit_falls_back_to_cold(tmp_path):
    data = tmp_path / "logs"
    data.mkdir()
    for i, name in enumerate(TRUTH_LOGS[:2]):
        make_log(data / name, K_TRUE, 30 + i)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=150)
    res = run_batch(cfg, data, out=tmp_path / "out", fallback_ratio=1e-9, progress=False)
    row = res.summary.set_index("file").loc[TRUTH_LOGS[1]]
    assert row["start"] == "cold-fallback" and row["status"] == "ok"
    assert (tmp_path / "out" / Path(TRUTH_LOGS[1]).stem / "warm_attempt.json").exists()


def test_previous_mode_chains_the_logs(tmp_path):
    data = tmp_path / "logs"
    data.mkdir()
    for i, name in enumerate(TRUTH_LOGS[:3]):
        make_log(data / name, K_TRUE, 40 + i)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=150)
    res = run_batch(cfg, data, out=tmp_path / "out", warm_start="previous", progress=False)
    assert list(res.summary["start"]) == ["cold", "warm", "warm"]
    state = json.loads((tmp_path / "out" / Path(TRUTH_LOGS[2]).stem / "batch.json").read_text())
    assert state["start_from"] == TRUTH_LOGS[1]


def test_watch_picks_up_a_log_written_later(tmp_path):
    data = tmp_path / "logs"
    data.mkdir()
    make_log(data / TRUTH_LOGS[0], K_TRUE, 50)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=100)
    late = data / TRUTH_LOGS[1]
    seen = []

    def on_log(lg):
        seen.append(lg.name)
        if not late.exists():
            make_log(late, K_TRUE, 51)

    res = run_batch(cfg, data, out=tmp_path / "out", watch=True, poll_s=0.05, max_polls=4,
                    on_log=on_log, progress=False)  # fmt: skip
    assert seen == [TRUTH_LOGS[0], TRUTH_LOGS[1]]
    st = res.summary.set_index("file")["status"]
    assert st[TRUTH_LOGS[0]] == "skipped" and st[TRUTH_LOGS[1]] == "ok"


def test_interrupt_in_process_raises_batch_interrupted(tmp_path):
    data = tmp_path / "logs"
    data.mkdir()
    for i, name in enumerate(TRUTH_LOGS[:2]):
        make_log(data / name, K_TRUE, 60 + i)
    cfg = write_config(tmp_path, data / TRUTH_LOGS[0], max_evals=100)

    def stop(lg):
        raise KeyboardInterrupt

    with pytest.raises(BatchInterrupted, match="1 of 2 logs finished"):
        run_batch(cfg, data, out=tmp_path / "out", on_log=stop, progress=False)
    s = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert list(s["status"]) == ["ok", "pending"]
