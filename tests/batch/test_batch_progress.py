"""The batch's progress line (issue 14): unchanged logs count as finished, the logs this run
finished and failed are named, and the elapsed time is the wall clock, refreshed while a log
is being fitted."""

from __future__ import annotations

import time

from tbmcal._progress import Progress
from tbmcal.app.batch_executors import _LiveProgress


def test_progress_counts_unchanged_and_finished_logs_and_real_time(capsys):
    bar = _LiveProgress(Progress("batch", 5, "logs", enabled=True), unchanged=3)
    first = capsys.readouterr().err
    assert "batch: 3/5 logs" in first and "3 unchanged" in first and "0 failed" in first
    time.sleep(2.2)  # a fit in progress: the line keeps counting seconds
    ticking = capsys.readouterr().err
    assert ", 2 s," in ticking or ", 1 s," in ticking, ticking
    bar.finished(failed=False)
    bar.finished(failed=True)
    bar.close()
    last = capsys.readouterr().err.rstrip().split("\r")[-1]
    assert "batch: 5/5 logs, 2 calibrated this run, 1 failed, 3 unchanged" in last


def test_progress_is_silent_when_disabled(capsys):
    bar = _LiveProgress(Progress("batch", 2, "logs", enabled=False), unchanged=0)
    bar.finished(failed=False)
    bar.close()
    assert capsys.readouterr().err == ""
