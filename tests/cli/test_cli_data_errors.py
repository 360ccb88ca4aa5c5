"""Bad logs a field engineer can produce: `tbmcal check` exits 1 with one message naming the
log and what is wrong in it, and no traceback (issue 4's list)."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, ROOT, run_cli

from tbmcal.cli import main

BASE = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
LOG = pd.read_csv(ROOT / BASE["measurement"]["file"])


def _repeated(d):
    d.loc[100, "time_s"] = d.loc[99, "time_s"]
    return d


def _decreasing(d):
    d.loc[100:101, "time_s"] = d.loc[100:101, "time_s"].to_numpy()[::-1]
    return d


def _jitter(d):  # still increasing, but the step varies by ±30 %
    d["time_s"] += 0.3 * 0.005 * np.sin(np.arange(len(d)))
    return d


def _nan(d):
    d.loc[500:510, "A2"] = np.nan
    return d


def _gap(d):
    return d.drop(index=range(500, 540))


def _constant(d):
    d["A3"] = 1.0
    return d


def _clipped(d):
    lim = d["A1"].abs().quantile(0.9)
    d["A1"] = d["A1"].clip(-lim, lim)
    return d


def _mixed_units(d):
    return d.rename(columns={"A1": "A1 [g]", "A2": "A2 [m/s2]"})


CASES = [
    ("repeated time", _repeated, ["time_s", "repeated value at sample 100"]),
    ("decreasing time", _decreasing, ["time_s", "not monotonic"]),
    ("non-uniform rate", _jitter, ["time_s", "uniform"]),
    ("NaN run", _nan, ["A2", "NaN", "sample 500", "gaps: interpolate"]),
    ("time gap", _gap, ["time_s", "40 missing", "gaps: interpolate"]),
    ("constant channel", _constant, ["sensors[2].channel", "A3", "constant"]),
    ("clipped channel", _clipped, ["sensors[0].channel", "A1", "clipped"]),
]


def _config(tmp_path, log_path, edit=None):
    data = copy.deepcopy(BASE)
    data["measurement"]["file"] = str(log_path)
    if edit:
        edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _check(path, capsys):
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code == 1, err
    assert len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize(("name", "corrupt", "expected"), CASES, ids=[c[0] for c in CASES])
def test_bad_log_exits_1_naming_log_and_problem(tmp_path, capsys, name, corrupt, expected):
    d = corrupt(LOG.copy())
    log = tmp_path / "log.csv"
    d.to_csv(log, index=False)
    err = _check(_config(tmp_path, log), capsys)
    assert str(log) in err
    for text in expected:
        assert text in err, (text, err)


def test_mixed_units_without_a_unit_per_sensor(tmp_path, capsys):
    d = _mixed_units(LOG.copy())
    log = tmp_path / "log.csv"
    d.to_csv(log, index=False)

    def edit(data):
        data["measurement"]["units"] = "g"
        data["sensors"][0]["channel"] = "A1 [g]"
        data["sensors"][1]["channel"] = "A2 [m/s2]"

    err = _check(_config(tmp_path, log, edit), capsys)
    assert "sensors[1].channel: mixed units" in err and str(log) in err


@pytest.mark.parametrize(
    ("content", "expected"),
    [(b"", "the file is empty"), (bytes(range(256)) * 40, "not a text (CSV) file")],
    ids=["empty file", "binary file named .csv"],
)
def test_unreadable_file(tmp_path, capsys, content, expected):
    log = tmp_path / "log.csv"
    log.write_bytes(content)
    err = _check(_config(tmp_path, log), capsys)
    assert expected in err and str(log) in err and "measurement.file" in err


def test_no_traceback_in_a_real_process(tmp_path):
    d = _nan(LOG.copy())
    log = tmp_path / "log.csv"
    d.to_csv(log, index=False)
    proc = run_cli("check", _config(tmp_path, log))
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "NaN" in proc.stderr
