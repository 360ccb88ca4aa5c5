"""Drift flags built on the fits' intervals (issue 13 item 3), on logs of an independent
generator (tests/chain_logs.py: exact first-order-hold discretisation, 5 % noise).

(a) ten repeat logs of an unchanged machine (same truth, other seeds): no flag (|z| > 3), and z
    about standard normal;
(b) the same and one log with k2 6 % lower: that log is flagged, on k2 alone.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from chain_logs import TRUTHS, chain_config, write_chain_log

from tbmcal.app.batch import run_batch

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_drift_intervals")]

TRUTH = TRUTHS[0]
DROPPED = (TRUTH[0], 0.94 * TRUTH[1], TRUTH[2], TRUTH[3])  # k2 −6 %
DURATION_S = 12.0
N_REPEAT = 10
DROP_LOG = "2026-12-11T0800_k2drop6pct.csv"


def _name(day: int) -> str:
    return f"2026-12-{day:02d}T0800_repeat.csv"


def _config(folder: Path, first) -> Path:
    # the reference is fitted cold (least squares from 5 % off the truth: this test is about
    # the flags, not the global search), the others warm from it
    data = chain_config(first, start=tuple(1.05 * k for k in TRUTH))
    data["measurement"]["segment"] = {"start_s": 1.0, "duration_s": DURATION_S - 1.5}
    data["calibrate"]["optimizer"] = {"name": "least-squares", "max_evals": 300}
    data["batch"] = {"warm_start": "reference", "drift_min_pct": 0}
    path = folder / "chain_batch.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def repeat_batch(tmp_path_factory):
    base = tmp_path_factory.mktemp("drift_intervals")
    logs = base / "logs"
    logs.mkdir()
    first = None
    for i in range(N_REPEAT):
        log = write_chain_log(logs / _name(i + 1), TRUTH, seed=100 + i, duration_s=DURATION_S)
        first = first or log
    cfg = _config(base, first)
    out = base / "out"
    return base, logs, cfg, out, run_batch(cfg, logs, out=out, progress=False)


def _needs_intervals(drift: pd.DataFrame) -> None:
    sources = set(drift["interval_source"].fillna(""))
    if not sources <= {"std", "interval_95"}:
        pytest.skip(
            "fit.json carries no parameters.NAME.std / interval_95 yet (issue 13 item 1): "
            f"drift fell back to {sorted(sources)}"
        )


def _z_table(drift: pd.DataFrame) -> str:
    t = drift.pivot(index="log", columns="parameter", values="z")
    return t.round(2).to_string()


def test_repeat_logs_of_an_unchanged_machine_are_not_flagged(repeat_batch):
    *_, res = repeat_batch
    assert res.counts["ok"] == N_REPEAT, res.summary[["file", "status", "reason"]]
    d = res.drift
    _needs_intervals(d)
    assert not d["flagged"].any(), "false drift flags; z:\n" + _z_table(d)
    assert d["z"].notna().sum() == 4 * (N_REPEAT - 1)
    # honest intervals: an unchanged machine's z is about standard normal (measured std 0.99);
    # ~10x too narrow intervals (the Gauss-Newton band without the effective sample size) give
    # a std near 10, too wide ones (a step bias counted in both estimates) well below 1
    assert 0.6 < d["z"].std() < 1.6, _z_table(d)


def test_a_six_percent_drop_of_k2_is_flagged_on_k2_alone(repeat_batch, tmp_path):
    base, logs0, _, out0, _ = repeat_batch
    logs, out = tmp_path / "logs", tmp_path / "out"
    shutil.copytree(logs0, logs)
    shutil.copytree(out0, out)
    write_chain_log(logs / DROP_LOG, DROPPED, seed=200, duration_s=DURATION_S)
    first = write_chain_log(tmp_path / "unused.csv", TRUTH, seed=100, duration_s=1.0)
    cfg = _config(tmp_path, first)
    # same config content but measurement.file: the ten repeat logs are not refitted
    data = yaml.safe_load(cfg.read_text())
    data["measurement"]["file"] = str(logs / _name(1))
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    res = run_batch(cfg, logs, out=out, progress=False)
    c = res.counts
    assert (res.fitted, c["ok"], c["skipped"]) == (1, 1, N_REPEAT), res.summary[["file", "status"]]
    d = res.drift
    _needs_intervals(d)
    flagged = d[d["flagged"]]
    pairs = list(zip(flagged["log"], flagged["parameter"], strict=True))
    assert pairs == [(DROP_LOG, "k2")], "flags " + repr(pairs) + "; z:\n" + _z_table(d)
    row = flagged.iloc[0]
    assert -8.0 < row["change_pct"] < -4.0 and row["z"] < -3.0
    assert row["lower"] < row["value"] < row["upper"]
