"""The progress line's stage clock: every stage's budget counted, a finished stage's unused
budget dropped, an ETA only from stages that have been timed."""

from __future__ import annotations

import io

from tbmcal._progress import Progress, StageClock


def test_the_total_counts_every_stage_and_drops_a_finished_stages_unused_budget():
    clock = StageClock({"frf": 300, "modal": 300, "target": 20})
    assert clock.total == 620
    clock.record("frf", 100)
    clock.record("frf", 50)
    assert clock.total == 620 and clock.total_done == 150
    clock.record("modal", 10)  # frf is finished: it used 150 of its 300
    assert clock.total == 150 + 300 + 20
    clock.record("target", 5)
    assert clock.total == 150 + 10 + 20


def test_the_eta_names_the_stages_not_timed_yet():
    clock = StageClock({"frf": 300, "target": 20})
    assert clock.eta_text() == "?"  # nothing timed
    clock.record("frf", 100)  # a first batch is not timed (it may hold a compile)
    assert clock.eta()[1] == ["frf", "target"]
    clock.record("frf", 100)
    seconds, untimed = clock.eta()
    assert untimed == ["target"] and seconds >= 0.0
    assert clock.eta_text().endswith("+ target ?")


def test_resumed_evaluations_count_as_done():
    clock = StageClock({"frf": 300, "target": 20}, {"frf": 120, "target": 3})
    assert clock.total_done == 123 and clock.total == 300 + 20


def test_a_progress_line_shows_a_budget_as_a_bound_and_says_what_comes(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    bar = Progress("fit", 100, "evaluations", enabled=True)
    bar.say("the first simulation compiles the kernels")
    bar.update(10, "frf, best 0.1", total=80, eta="≤12 s + target ?", bound=True)
    bar.close()
    text = err.getvalue()
    assert "fit: the first simulation compiles the kernels\n" in text
    assert "10/≤80 evaluations, frf, best 0.1" in text and "ETA ≤12 s + target ?" in text
