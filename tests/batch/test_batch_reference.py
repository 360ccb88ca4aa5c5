"""A batch whose first log gives a suspect fit and whose warm start comes out suspect (issue 19
part 5), on the demo chain's synthetic logs (measurements/batch_demo/make_batch_demo.py):

- 12-01: k1 three times the upper bound: its fit sits at the bound, far above the noise, and
  comes out suspect. It is the first log in time order, so today's rule would make it the
  reference of every warm start and of the drift table;
- 12-02, 12-03: the documented truth;
- 12-04: k2 −25 %. Its warm fit is given too small a search to get there (Hooke-Jeeves, 8
  evaluations, steps of 0.001 of the unit range), so it comes out suspect; ``fallback_ratio``
  is set out of reach, so the objective alone would never refit it (today's fallback).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from batch_logs import K_DRIFTED, K_TRUE, make_log, write_config

from tbmcal.app.batch import run_batch

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_batch_reference")]

OUTSIDE = "2026-12-01T0800_k1_outside_bounds.csv"
TRUTH = ["2026-12-02T0800_truth.csv", "2026-12-03T0800_truth.csv"]
DRIFT = "2026-12-04T0800_k2drift.csv"


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    base = tmp_path_factory.mktemp("reference")
    data = base / "logs"
    data.mkdir()
    make_log(data / OUTSIDE, (3 * 2.0e7, *K_TRUE[1:]), seed=70)
    for i, name in enumerate(TRUTH):
        make_log(data / name, K_TRUE, seed=71 + i)
    make_log(data / DRIFT, K_DRIFTED, seed=73)
    cfg = write_config(base, data / TRUTH[0], max_evals=300)
    doc = yaml.safe_load(cfg.read_text())
    doc["batch"] = {
        "fallback_ratio": 1e9,
        "warm_optimizer": {"name": "hooke-jeeves", "step": 0.001, "max_evals": 8},
    }
    cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = base / "out"
    with pytest.warns(UserWarning) as caught:
        res = run_batch(cfg, data, out=out, progress=False)
    return res, out, [str(w.message) for w in caught]


def _state(out: Path, name: str) -> dict:
    return json.loads((out / Path(name).stem / "batch.json").read_text())


def test_the_suspect_first_log_is_neither_start_nor_drift_reference(batch):
    res, out, _ = batch
    s = pd.read_csv(out / "summary.csv").set_index("file")
    assert s.loc[OUTSIDE, "verdict"] == "suspect", s.loc[OUTSIDE].to_dict()
    assert s.loc[OUTSIDE, "start"] == "cold"
    # the next log is fitted cold as the next candidate, and is the warm-start reference
    assert s.loc[TRUTH[0], "start"] == "cold" and s.loc[TRUTH[0], "verdict"] == "good"
    assert f"{OUTSIDE} are suspect" in s.loc[TRUTH[0], "start_reason"]
    assert "warm-start reference" in s.loc[TRUTH[0], "role"]
    assert _state(out, TRUTH[1])["start_from"] == TRUTH[0]
    assert s.loc[TRUTH[1], "start_reason"].startswith(f"warm from {TRUTH[0]}")
    # the drift reference: the best-verdict log, not the suspect first one, and it says why
    assert res.reference in TRUTH + [DRIFT] and s.loc[res.reference, "verdict"] == "good"
    assert f"the first ok log, {OUTSIDE}, is suspect" in res.reference_reason
    assert "drift reference" in s.loc[res.reference, "role"]
    assert f"drift reference: {res.reference} (" in res.text()
    assert res.to_dict()["reference_reason"] == res.reference_reason


def test_the_suspect_warm_fit_is_refitted_cold(batch):
    res, out, _ = batch
    s = pd.read_csv(out / "summary.csv").set_index("file")
    row = s.loc[DRIFT]
    assert row["status"] == "ok" and row["start"] == "cold-fallback", row.to_dict()
    assert row["verdict"] == "good"
    assert "came out suspect" in row["start_reason"]
    assert "kept the cold fit (verdict good, the warm attempt's suspect)" in row["start_reason"]
    warm = json.loads((out / Path(DRIFT).stem / "warm_attempt.json").read_text())
    assert warm["verdict"]["status"] == "suspect" and warm["nfev"] <= 8
    assert f"{DRIFT}: {row['start_reason']}" in res.text()  # the console says so too
    # the drift table: the drifted k2 is flagged on that log; nothing on the unchanged ones
    d = res.drift
    flagged = d[d["flagged"]]
    assert set(flagged["log"]) <= {OUTSIDE, DRIFT}
    assert (DRIFT, "k2") in set(zip(flagged["log"], flagged["parameter"], strict=True))
    assert set(d["verdict"]) == {"good", "suspect"}
    # a suspect log's changes are not evidence of drift: not assessable, and the note says why
    sus = d["verdict"] == "suspect"
    assert d.loc[~sus, "assessable"].all()
    assert not d.loc[sus, "assessable"].any()
    assert d.loc[sus, "note"].str.contains("this log's fit is suspect").all()


def test_warnings_name_their_log(batch):
    res, out, messages = batch
    # the suspect fits' verdict reasons come back from the workers named by their log
    outside = [m for m in messages if m.startswith(f"{OUTSIDE}: FitWarning: ")]
    assert outside, messages
    drift = [m for m in messages if m.startswith(f"{DRIFT}: FitWarning: ")]
    assert drift, messages  # the suspect warm attempt's reasons
    s = pd.read_csv(out / "summary.csv").set_index("file")
    assert s.loc[OUTSIDE, "warnings"].startswith("FitWarning: ")
    assert _state(out, OUTSIDE)["warnings"] == s.loc[OUTSIDE, "warnings"].split(" | ")
