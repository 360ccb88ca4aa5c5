"""The batch's rules on firm ground (issue 19 part 5), on hand-made fit summaries:

- a suspect reference is not used as one: the warm starts come from the first candidate that
  is not suspect, the drift reference is the best-verdict log (good, then the lowest objective
  relative to its noise floor);
- a warm fit that comes out suspect is refitted cold, and the better attempt is kept;
- drift is judged only on parameters both fits determine;
- multi-file logs (``batch.files``) are grouped by the name ``{log}`` stands for.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from batch_logs import day_log

from tbmcal._spec import from_mapping
from tbmcal.app.batch import MAX_REFERENCE_TRIES, _Context
from tbmcal.app.batch_tables import drift_frame, parameter_sigma, summary_frame
from tbmcal.app.batch_worker import (
    COLD_ATTEMPT,
    WARM_ATTEMPT,
    BatchOptions,
    LogOutcome,
    _attempts,
    _check_file_prefixes,
    group_sha256,
    grouped_logs,
    reference_rank,
    refit_reason,
)
from tbmcal.config import Config
from tbmcal.exceptions import ConfigError

BOUNDS = [1e2, 1e5]


def _summary(k=1000.0, *, verdict="good", objective=0.1, floor=0.1, determined=True,
             interval=None, status="ok"):  # fmt: skip
    p = {"value": k, "bounds": BOUNDS, "scale": "log", "fixed": False, "determined": determined,
         "interval_95": list(interval or (0.99 * k, k / 0.99))}  # fmt: skip
    return {
        "status": status,
        "objective_after": objective,
        "parameters": {"k": p},
        "verdict": {
            "status": verdict,
            "reasons": [] if verdict == "good" else ["a reason"],
            "noise_floor": floor,
        },  # fmt: skip
    }


def _log(day: int, summary=None, status="ok") -> LogOutcome:
    done = summary is not None and status != "pending"
    return day_log(day, summary, status, "ok" if done else "")


def _context(**opts) -> _Context:
    return _Context(Config({}, None, ""), Path("."), Path("out"), BatchOptions(**opts),
                    {}, {}, {}, 1)  # fmt: skip


# -- the reference ----------------------------------------------------------------------------
def test_a_suspect_candidate_passes_the_warm_start_reference_on():
    ctx = _context()
    logs = [
        _log(1, _summary(verdict="suspect")),
        _log(2, None, "pending"),
        _log(3, None, "pending"),
    ]
    # the first log came out suspect: the next one is fitted cold (it is the pending anchor)
    assert ctx._anchor(logs) is logs[1]
    assert ctx._start_for(logs[1], logs, {}) is None
    assert ctx._start_for(logs[2], logs, {}) is False  # waits for the new candidate
    assert "2026-12-01T0800_log.csv are suspect" in ctx._start_reason(logs[1], None, logs)
    logs[1].status, logs[1].result, logs[1].summary = "ok", "ok", _summary()
    assert ctx._start_for(logs[2], logs, {}) is logs[1]
    assert ctx._start_reason(logs[2], logs[1], logs).startswith("warm from 2026-12-02")


def test_after_max_tries_the_best_suspect_candidate_is_the_start():
    ctx = _context()
    objs = (0.5, 0.2, 0.3, 0.1)  # relative to the floor 0.1: 5, 2, 3 (the 4th is not tried)
    logs = [_log(d + 1, _summary(verdict="suspect", objective=o)) for d, o in enumerate(objs)]
    logs.append(_log(9, None, "pending"))
    assert MAX_REFERENCE_TRIES == 3
    assert ctx._anchor(logs) is logs[1]
    assert "it is suspect" in ctx._start_reason(logs[4], logs[1], logs)


def test_a_configured_suspect_reference_is_tried_first_then_passed_on():
    ctx = _context(reference="2026-12-03T0800_log.csv")
    logs = [_log(1, _summary()), _log(2, _summary()), _log(3, _summary(verdict="suspect"))]
    assert ctx._anchor(logs) is logs[0]  # the configured one is suspect: the next candidate
    ref, why = ctx._drift_reference(logs)
    assert "configured reference, 2026-12-03T0800_log.csv, is suspect" in why
    assert ref in (logs[0].name, logs[1].name)


def test_drift_reference_is_the_best_verdict_log():
    ctx = _context()
    logs = [
        _log(1, _summary(verdict="suspect", objective=0.11, floor=0.1)),
        _log(2, _summary(objective=0.30, floor=0.2)),  # 1.5 x its floor
        _log(3, _summary(objective=0.12, floor=0.1)),  # 1.2 x: the best good one
        _log(4, _summary(objective=0.05, floor=0.01)),  # lowest objective, but 5 x its floor
    ]
    ref, why = ctx._drift_reference(logs)
    assert ref == logs[2].name
    assert "first ok log, 2026-12-01T0800_log.csv, is suspect" in why and "1.2 x" in why
    roles = ctx._roles(logs, ref, why)
    assert roles[logs[2].name] == f"drift reference ({why})"
    assert roles[logs[1].name] == "warm-start reference"  # the first that is not suspect
    s = summary_frame(logs, roles).set_index("file")
    assert s.loc[logs[2].name, "role"].startswith("drift reference (")
    assert s.loc[logs[0].name, "role"] == ""
    # a good first log stays the reference, whatever the others score
    logs[0].summary = _summary(objective=0.5, floor=0.1)
    assert ctx._drift_reference(logs) == (logs[0].name, "the first ok log")


def test_reference_rank_orders_status_verdict_then_misfit():
    good, suspect = _summary(objective=0.2, floor=0.1), _summary(verdict="suspect", objective=0.1)
    failed = _summary(status="failed", objective=0.01)
    no_floor = _summary(objective=0.01, floor=None)
    ranked = sorted([failed, suspect, no_floor, good], key=reference_rank)
    assert ranked == [good, no_floor, suspect, failed]


def test_previous_mode_skips_a_suspect_log():
    ctx = _context(warm_start="previous")
    logs = [_log(1, _summary()), _log(2, _summary(verdict="suspect")), _log(3, None, "pending")]
    assert ctx._start_for(logs[2], logs, {}) is logs[0]


# -- the warm fit and its cold refit ----------------------------------------------------------
def test_refit_reason():
    assert refit_reason(_summary(), 0.1, 2.0) is None
    assert "came out suspect (a reason)" in refit_reason(_summary(verdict="suspect"), 0.1, 1e9)
    assert "> 2 x its start log's" in refit_reason(_summary(objective=0.5), 0.1, 2.0)
    assert refit_reason(_summary(status="failed"), 0.1, 2.0) == "ended failed"


class _Runs:
    """A stand-in for the fits of one log: each kind returns its summary and writes fit.json."""

    def __init__(self, run_dir: Path, **summaries):
        self.run_dir, self.summaries, self.kinds = run_dir, summaries, []

    def __call__(self, kind: str, resume: bool):
        self.kinds.append(kind)
        s = self.summaries["warm" if kind == "warm-kept" else kind]
        (self.run_dir / "fit.json").write_text(json.dumps({**s, "attempt": kind}))
        return s


def _state():
    return {"start_from": "ref.csv", "start_objective": 0.1}


JOB = {"fallback_ratio": 2.0, "start_reason": "warm from ref.csv"}


def test_a_suspect_warm_fit_is_refitted_cold_and_the_cold_fit_kept(tmp_path):
    runs = _Runs(tmp_path, warm=_summary(verdict="suspect", objective=0.15),
                 **{"cold-fallback": _summary(objective=0.12)})  # fmt: skip
    state = _state()
    s = _attempts(runs, "warm", False, state, JOB, tmp_path)
    assert runs.kinds == ["warm", "cold-fallback"]
    assert s["verdict"]["status"] == "good" and state["start"] == "cold-fallback"
    assert "came out suspect" in state["start_reason"]
    assert "kept the cold fit (verdict good, the warm attempt's suspect)" in state["start_reason"]
    assert json.loads((tmp_path / WARM_ATTEMPT).read_text())["attempt"] == "warm"
    assert json.loads((tmp_path / "fit.json").read_text())["attempt"] == "cold-fallback"


def test_a_worse_cold_refit_keeps_the_warm_fit(tmp_path):
    runs = _Runs(tmp_path, warm=_summary(verdict="suspect", objective=0.15),
                 **{"cold-fallback": _summary(verdict="suspect", objective=0.4)})  # fmt: skip
    state = _state()
    s = _attempts(runs, "warm", False, state, JOB, tmp_path)
    # the warm fit is fitted again, so that every file in the run directory is the kept fit's
    assert runs.kinds == ["warm", "cold-fallback", "warm-kept"]
    assert s["objective_after"] == 0.15 and state["start"] == "warm"
    assert "kept the warm fit (verdict suspect, objective 0.15 against the cold refit attempt's "
    assert "0.4)" in state["start_reason"]
    assert json.loads((tmp_path / COLD_ATTEMPT).read_text())["attempt"] == "cold-fallback"
    assert json.loads((tmp_path / "fit.json").read_text())["attempt"] == "warm-kept"


def test_of_two_good_fits_the_cold_refit_is_kept(tmp_path):
    # refitted for its objective (above fallback_ratio x the start's): both good, and the cold
    # one is kept although its objective is higher: it inherits nothing from the reference
    runs = _Runs(tmp_path, warm=_summary(objective=0.5),
                 **{"cold-fallback": _summary(objective=0.6)})  # fmt: skip
    state = _state()
    s = _attempts(runs, "warm", False, state, JOB, tmp_path)
    assert runs.kinds == ["warm", "cold-fallback"] and s["objective_after"] == 0.6
    assert "reached objective 0.5 > 2 x its start log's 0.1" in state["start_reason"]
    assert state["start"] == "cold-fallback"
    assert "neither is suspect, and the cold fit inherits nothing" in state["start_reason"]


def test_a_good_warm_fit_is_kept_without_a_refit(tmp_path):
    runs = _Runs(tmp_path, warm=_summary(objective=0.11))
    state = _state()
    _attempts(runs, "warm", False, state, JOB, tmp_path)
    assert runs.kinds == ["warm"] and state["start"] == "warm"
    assert state["start_reason"] == "warm from ref.csv" and not (tmp_path / WARM_ATTEMPT).exists()


# -- drift on determined parameters -----------------------------------------------------------
def test_an_undetermined_parameter_is_not_assessable():
    logs = [_log(1, _summary(1000.0)), _log(2, _summary(1500.0, determined=False)),
            _log(3, _summary(1500.0))]  # fmt: skip
    d = drift_frame(logs, logs[0].name).set_index("log")
    r2, r3 = d.loc[logs[1].name], d.loc[logs[2].name]
    assert not r2["assessable"] and not r2["flagged"] and math.isnan(r2["z"])
    assert r2["note"] == "not assessable: this log's fit does not determine it"
    assert r2["change_pct"] == pytest.approx(50.0)  # still reported, as a change
    assert r3["assessable"] and r3["flagged"]  # the same change, determined: drift
    # an undetermined reference: no change against it is judged, even with drift_min_pct
    logs[0].summary = _summary(1000.0, determined=False)
    d = drift_frame(logs, logs[0].name, drift_min_pct=1.0).set_index("log")
    assert not d["flagged"].any() and not d["assessable"].any()
    assert "reference's fit (2026-12-01T0800_log.csv)" in d.loc[logs[2].name, "note"]


def test_drift_uses_interval_95_as_written():
    # an interval widened for a second basin (fit.json interval_95) is what z is built on,
    # not the narrower local std
    wide = _summary(1000.0, interval=(700.0, 1400.0))
    wide["parameters"]["k"]["std"] = 5.0
    lo, hi, sigma, src = parameter_sigma(wide["parameters"]["k"])
    assert (lo, hi, src) == (700.0, 1400.0, "interval_95")
    assert sigma == pytest.approx(math.log(2.0) / (2 * 1.959963984540054))
    logs = [_log(1, _summary(1000.0)), _log(2, wide)]
    logs[1].summary["parameters"]["k"]["value"] = 1100.0
    r = drift_frame(logs, logs[0].name).iloc[1]
    assert r["assessable"] and not r["flagged"] and abs(r["z"]) < 1


# -- multi-file logs --------------------------------------------------------------------------
def test_grouped_logs_by_name_and_in_sub_folders(tmp_path):
    for rec in ("Bonus", "Sine_1.0"):
        for part in ("Ground", "Top"):
            (tmp_path / f"S3__{rec}__{part}.csv").write_text(f"{rec} {part}\n")
    (tmp_path / "S3__Lone__Ground.csv").write_text("no top\n")
    (tmp_path / "S1__Other__Ground.csv").write_text("another building\n")
    groups = grouped_logs(tmp_path, {"table": "S3__{log}__Ground.csv", "top": "S3__{log}__Top.csv"})
    assert list(groups) == ["Bonus", "Lone", "Sine_1.0"]
    assert groups["Sine_1.0"]["top"] == tmp_path / "S3__Sine_1.0__Top.csv"
    assert not groups["Lone"]["top"].exists()  # its fit fails naming the missing file
    assert group_sha256(groups["Bonus"]) != group_sha256(groups["Sine_1.0"])
    sub = tmp_path / "sub"
    for rec in ("r1", "r2"):
        (sub / rec).mkdir(parents=True)
        (sub / rec / "table.csv").write_text(rec)
        (sub / rec / "top.csv").write_text(rec)
    assert list(grouped_logs(sub, {"table": "{log}/table.csv", "top": "{log}/top.csv"})) == [
        "r1",
        "r2",
    ]


def test_batch_files_must_name_the_measurement_prefixes():
    cfg = Config({"measurement": {"file": {"table": "a.csv", "top": "b.csv"}}}, None, "")
    _check_file_prefixes(cfg, {"table": "{log}_a.csv", "top": "{log}_b.csv"})
    with pytest.raises(ConfigError, match="prefixes of measurement.file .table, top."):
        _check_file_prefixes(cfg, {"table": "{log}_a.csv"})
    with pytest.raises(ConfigError, match="'\\{log\\}' once"):
        from_mapping(BatchOptions, {"files": {"table": "a.csv"}}, "batch")


# -- per-log settings -------------------------------------------------------------------------
def test_overrides_merge_into_one_logs_config_and_key(tmp_path):
    from tbmcal.app.batch_worker import _log_config

    data = {
        "measurement": {"file": {"table": "t.csv", "f1": "a.csv"}, "units": "m/s2",
                        "channels": {"f1.Acc_X": {"sign": -1}}},
        "sensors": [{"name": "s1", "channel": "f1.Acc_X", "dof": "m.x"}],
        "calibrate": {"parameters": {"k": {"bounds": [1, 2]}}},
    }  # fmt: skip
    cfg = Config(data, None, "")
    change = {"measurement": {"channels": {"f1.Acc_X": {"sign": 1}}},
              "sensors": [{"name": "s1", "channel": "f2.Acc_X", "dof": "m.x"}]}  # fmt: skip
    files = {"table": tmp_path / "r_t.csv", "f1": tmp_path / "r_a.csv"}
    c = _log_config(cfg, files, None, {"name": "least-squares"}, change).data
    assert c["measurement"]["channels"] == {"f1.Acc_X": {"sign": 1}}  # merged key by key
    assert c["measurement"]["units"] == "m/s2"  # the rest kept
    assert c["sensors"][0]["channel"] == "f2.Acc_X"  # a list replaced
    assert c["measurement"]["file"] == {k: str(v) for k, v in files.items()}
    assert data["measurement"]["channels"]["f1.Acc_X"]["sign"] == -1  # CONFIG unchanged
    ctx = _context(overrides={"2026-12-02T0800_log.csv": change})
    logs = [_log(1, _summary()), _log(2, _summary())]
    before = [lg.key for lg in logs]
    ctx._with_overrides(logs, every=True)
    assert logs[0].key == before[0] and logs[1].key != before[1]  # only that log's key
    assert ctx._override(logs[1]) == change and ctx._override(logs[0]) is None
    with pytest.raises(ConfigError, match="names no log .*: nope"):
        _context(overrides={"nope": change})._with_overrides(logs, every=True)


def test_overrides_cannot_set_what_the_batch_sets():
    with pytest.raises(ConfigError, match="cannot set batch or measurement.file"):
        from_mapping(BatchOptions, {"overrides": {"a.csv": {"measurement": {"file": "x"}}}},
                     "batch")  # fmt: skip
    with pytest.raises(ConfigError, match="expected a mapping of config changes"):
        from_mapping(BatchOptions, {"overrides": {"a.csv": 3}}, "batch")


def test_the_batch_report_names_the_drift_reference_and_the_unjudged_changes():
    from tbmcal.report.batch_page import _reference_notices
    from tbmcal.report.builder import Builder

    ctx = _context()
    logs = [_log(1, _summary(verdict="suspect")), _log(2, _summary()),
            _log(3, _summary(2000.0, determined=False))]  # fmt: skip
    ref, why = ctx._drift_reference(logs)
    b = Builder()
    _reference_notices(b, drift_frame(logs, ref), summary_frame(logs, ctx._roles(logs, ref, why)))
    texts = [(n.title, n.text, n.items) for n in b.blocks]
    assert texts[0][0] == f"Drift reference: {logs[1].name}." and texts[0][1] == f" {why}"
    assert texts[1][0] == "2 change(s) not assessable."  # the suspect log's and log 3's
    assert set(texts[1][2]) == {
        f"{logs[0].name}: k: not assessable: this log's fit is suspect (see its verdict)",
        f"{logs[2].name}: k: not assessable: this log's fit does not determine it",
    }
