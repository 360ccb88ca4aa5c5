"""One live run per run directory: a second ``tbmcal fit`` is refused with the holder's pid; a
killed run leaves no stuck lock (its lock is taken over, with a note) and ``tbmcal report``
calls it interrupted, not in progress."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import pytest
from _helpers import CONFIGS, ROOT, run_cli

from tbmcal._lock import LOCK_NAME, RunLock, RunLocked, holder
from tbmcal.exceptions import TbmcalWarning

HOLD = ("import sys, time; from tbmcal._lock import RunLock; RunLock(sys.argv[1]).acquire(); "
        "print('held', flush=True); time.sleep(120)")  # fmt: skip


def _holder_process(run_dir):
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(run_dir)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_live_holder_is_refused_and_a_killed_one_taken_over(tmp_path):
    proc = _holder_process(tmp_path)
    try:
        info = json.loads((tmp_path / LOCK_NAME).read_text())
        assert info["pid"] == proc.pid and info["host"] and info["started_utc"]
        assert holder(tmp_path)["pid"] == proc.pid
        with pytest.raises(RunLocked, match=f"in use by tbmcal fit \\(pid {proc.pid} on host"):
            RunLock(tmp_path).acquire()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert (tmp_path / LOCK_NAME).exists() and holder(tmp_path) is None  # left by a dead run
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with RunLock(tmp_path, "tbmcal batch"):
            assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
            assert holder(tmp_path)["command"] == "tbmcal batch"
    assert [str(w.message) for w in caught if issubclass(w.category, TbmcalWarning)] == [
        f"{tmp_path / LOCK_NAME}: took over the lock of tbmcal fit (pid {proc.pid} on host "
        f"{info['host']}, started {info['started_utc']}), which is no longer running"
    ]
    assert not (tmp_path / LOCK_NAME).exists()  # released


def test_a_stale_lock_of_a_reused_pid_or_an_empty_lock_is_taken_over(tmp_path):
    path = tmp_path / LOCK_NAME
    path.write_text(json.dumps({"pid": os.getpid(), "host": "h", "proc_start": "1"}))
    with pytest.warns(TbmcalWarning, match="took over the lock"), RunLock(tmp_path):
        pass  # nobody holds its flock: stale, whatever its pid says
    path.write_text("")  # a run killed between creating the lock and writing it
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to report about an empty lock
        with RunLock(tmp_path):
            pass
    assert not path.exists()


def _rows(path):
    try:
        return max(len(path.read_text().splitlines()) - 1, 0)
    except FileNotFoundError:
        return 0


@pytest.mark.slow
def test_second_fit_is_refused_and_a_killed_fit_reads_as_interrupted(tmp_path):
    out = tmp_path / "run"
    args = ["fit", str(CONFIGS / "synthetic_recovery.yaml"), "--optimizer", "optuna",
            "--max-evals", "2000", "--quiet", "--out", str(out)]  # fmt: skip
    first = subprocess.Popen([sys.executable, "-m", "tbmcal.cli", *args], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while _rows(out / "history.csv") < 10:
            assert first.poll() is None, first.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        before = (out / "history.csv").read_text()
        second = run_cli(*args)
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 1 and len(lines) == 1, second.stderr
        assert lines[0].startswith(f"tbmcal: error: {out / LOCK_NAME}: this run directory is "
                                   f"in use by tbmcal fit (pid {first.pid} on host")  # fmt: skip
        assert (out / "history.csv").read_text().startswith(before)  # nothing of the second
        rep = run_cli("report", out, "--out", tmp_path / "live")
        assert rep.returncode == 0 and "(run status: running)" in rep.stdout, rep.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.communicate()
    assert json.loads((out / "fit.json").read_text())["status"] == "running"
    rep = run_cli("report", out)
    assert rep.returncode == 0 and "(run status: interrupted)" in rep.stdout, rep.stderr
    md = (out / "report.md").read_text()
    assert "The fit was interrupted (its process is gone)." in md
    assert f"(pid {first.pid}) stopped without finishing" in md and "--resume" in md
    assert "in progress" not in md
