"""A real fit process killed mid-run and resumed: nothing finished is lost or repeated."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from _helpers import CONFIGS, ROOT

ARGS = ["fit", str(CONFIGS / "scaled_testbed.yaml"), "--optimizer", "hooke-jeeves",
        "--max-evals", "700", "--quiet"]  # fmt: skip

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_resume")


def _start(out):
    return subprocess.Popen([sys.executable, "-m", "tbmcal.cli", *ARGS, "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip


def _rows(path):
    try:
        return max(len(path.read_text().splitlines()) - 1, 0)
    except FileNotFoundError:
        return 0


def _run_until(out, rows, sig):
    proc = _start(out)
    deadline = time.monotonic() + 300
    while _rows(out / "history.csv") < rows:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def _unit_points(history):
    cols = [c for c in history.columns if c.startswith("unit.")]
    return [tuple(r) for r in history[cols].to_numpy()]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    proc = subprocess.run([sys.executable, "-m", "tbmcal.cli", *ARGS, "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_killed_fit_resumes_to_the_uninterrupted_result(tmp_path, uninterrupted, sig):
    out = tmp_path / "run"
    code, err = _run_until(out, 80, sig)
    if sig == signal.SIGINT:
        assert code == 3, err
        assert "--resume" in err and "Traceback" not in err
        state = json.loads((out / "fit.json").read_text())
        assert state["status"] == "interrupted"
    else:
        assert code == -signal.SIGKILL
    done = pd.read_csv(out / "history.csv")
    assert len(done) >= 80
    proc = subprocess.run([sys.executable, "-m", "tbmcal.cli", *ARGS, "--out", str(out),
                           "--resume"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    resumed = json.loads((out / "fit.json").read_text())
    whole = json.loads((uninterrupted / "fit.json").read_text())
    assert resumed["status"] == "ok"
    assert resumed["evaluations_this_run"] < whole["nfev"]
    for name, p in whole["parameters"].items():
        assert resumed["parameters"][name]["value"] == p["value"], name
    assert resumed["objective_after"] == whole["objective_after"]
    hist = pd.read_csv(out / "history.csv")
    points = _unit_points(hist)
    assert len(points) == len(set(points)), "an evaluation was repeated"
    assert points[: len(done)] == _unit_points(done)  # the finished rows are kept as they were
    assert sorted(points) == sorted(_unit_points(pd.read_csv(uninterrupted / "history.csv")))
    assert hist["index"].tolist() == list(range(len(hist)))


def test_resume_refuses_a_changed_config(tmp_path):
    import yaml

    from tbmcal.app.fitting import fit
    from tbmcal.exceptions import ConfigError

    cfg = tmp_path / "c.yaml"
    data = yaml.safe_load((CONFIGS / "scaled_testbed.yaml").read_text())
    cfg.write_text(yaml.safe_dump(data))
    fit(cfg, out=tmp_path / "run", max_evals=5, optimizer="hooke-jeeves", progress=False)
    data["targets"]["rms"]["cutterhead_axial"] = 0.4
    cfg.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="changed since this run started"):
        fit(cfg, out=tmp_path / "run", max_evals=5, resume=True, progress=False)
    assert os.path.exists(tmp_path / "run" / "history.csv")
