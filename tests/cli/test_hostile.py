"""Hostile use at the command line (issue 14): every bad input or situation exits 1 (wrong input)
or 2 (usage) with exactly one ``tbmcal: error:`` line on stderr that names the file and the key
(or column, or option), no traceback, and nothing lost: the run directory of an earlier run and
every file the case wrote beforehand are byte-for-byte untouched, and nothing new appears.

Read-only folders: the suite runs as root here, and root writes into a ``chmod 555`` folder, so
the table's "read-only" case is a path under an existing *file* (which nobody can create);
:func:`test_out_in_a_read_only_folder` also tries ``chmod 555`` and skips, saying so, when
``os.access`` reports the folder writable anyway.
"""

from __future__ import annotations

import copy
import importlib.util
import os
import stat
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, ROOT

from tbmcal.cli import main

SYNTH = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
SYNTH["measurement"]["file"] = str(ROOT / SYNTH["measurement"]["file"])
TWO_MASS = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())
LOG = ROOT / "measurements" / "synthetic_chain4_noise3pct.csv"
DEMO = ROOT / "measurements" / "batch_demo"


# -- building blocks of the cases -------------------------------------------------------------
def _config(tmp: Path, base: dict, edit: Callable[[dict], None] | None = None,
            name: str = "hostile.yaml") -> Path:  # fmt: skip
    data = copy.deepcopy(base)
    if edit:
        edit(data)
    path = tmp / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _set(*path_and_value):
    *path, value = path_and_value

    def fn(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return fn


def _log(tmp: Path, edit: Callable[[pd.DataFrame], pd.DataFrame | None], name="log.csv") -> Path:
    d = pd.read_csv(LOG)
    d = edit(d) if edit else d
    path = tmp / name
    d.to_csv(path, index=False)
    return path


def _with_log(tmp: Path, edit, name="log.csv") -> Path:
    log = _log(tmp, edit, name)
    return _config(tmp, SYNTH, _set("measurement", "file", str(log)))


def _inf(d):
    d.loc[500:502, "A2"] = np.inf
    return d


def _dup_header(d):
    d.columns = ["A1" if c == "A3" else c for c in d.columns]
    return d


def _batch_config(tmp: Path) -> Path:
    data = yaml.safe_load((DEMO / "batch_demo.yaml").read_text())
    data["measurement"]["file"] = str(DEMO / "2026-12-01T0800_synthetic_truth.csv")
    data["calibrate"]["optimizer"]["max_evals"] = 30
    path = tmp / "batch.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@dataclass
class Case:
    """``setup(tmp)`` writes the inputs and returns the command line (``{tmp}`` in an argument
    becomes the case's folder); ``expect`` are texts the one error line must hold; ``code``
    the exit code; ``new_ok`` a folder (relative to tmp) where new files may appear (a batch
    writes its summary before it says that nothing was calibrated)."""

    name: str
    setup: Callable[[Path], list[str]]
    expect: list[str]
    code: int = 1
    new_ok: str | None = None
    absent: list[str] = field(default_factory=list)  # texts the message must NOT hold
    skip: str | None = None


def _file(tmp: Path) -> Path:
    f = tmp / "afile"
    f.write_text("not a folder\n")
    return f


def _sim(edit=None):
    def setup(tmp):
        return ["simulate", str(_config(tmp, TWO_MASS, edit)), "--out", str(tmp / "run")]

    return setup


def _check(edit=None):
    return lambda tmp: ["check", str(_config(tmp, SYNTH, edit))]


def _fit(edit=None, *extra):
    def setup(tmp):
        return ["fit", str(_config(tmp, SYNTH, edit)), "--out", str(tmp / "run"),
                "--max-evals", "2", *extra]  # fmt: skip

    return setup


def _no_match(tmp):
    data = tmp / "logs"
    data.mkdir()
    (data / "notes.txt").write_text("no logs here\n")
    return ["batch", str(_batch_config(tmp)), str(data), "--out", str(tmp / "b"), "--quiet"]


def _no_match_cli_pattern(tmp):
    data = tmp / "logs"
    data.mkdir()
    (data / "2026-12-01T0800_a.csv").write_text("time_s,A1\n0,1\n")
    return ["batch", str(_batch_config(tmp)), str(data), "--pattern", "*.parquet",
            "--out", str(tmp / "b"), "--quiet"]  # fmt: skip


def _all_failed(tmp):
    data = tmp / "logs"
    data.mkdir()
    (data / "2026-12-01T0800_corrupt.csv").write_bytes(b"time_s,F2_N\n\x00\x01\xff garbage\n")
    return ["batch", str(_batch_config(tmp)), str(data), "--out", str(tmp / "b"), "--quiet",
            "--no-report"]  # fmt: skip


def _not_a_run(tmp):
    d = tmp / "holiday_photos"
    d.mkdir()
    (d / "beach.jpg").write_bytes(b"\xff\xd8\xff")
    return ["report", str(d)]


def _empty_dir(tmp):
    d = tmp / "empty"
    d.mkdir()
    return ["report", str(d)]


MYSQL = importlib.util.find_spec("MySQLdb") is not None

CASES = [
    # --out
    Case("out on an existing file",
         lambda tmp: ["simulate", str(_config(tmp, TWO_MASS)), "--out", str(_file(tmp))],
         ["--out", "afile", "found a file"]),
    Case("out under a file (cannot be created, even by root)",
         lambda tmp: ["fit", str(_config(tmp, SYNTH)), "--out", str(_file(tmp) / "run")],
         ["--out", "afile", "is a file"]),
    Case("report --out under a file",
         lambda tmp: ["report", str(ROOT / "configs"), "--out", str(_file(tmp) / "r")],
         ["--out", "afile"]),
    # seeds, workers, storage
    Case("seed 1.5 in the config", _fit(_set("calibrate", "seed", 1.5)),
         ["hostile.yaml", "calibrate.seed", "1.5"]),
    Case("seed true in the config", _check(_set("calibrate", "seed", True)),
         ["hostile.yaml", "calibrate.seed"]),
    Case("--seed -1", _fit(None, "--seed", "-1"), ["--seed", "-1"]),
    Case("optimizer neither a name nor a mapping", _fit(_set("calibrate", "optimizer", 5)),
         ["hostile.yaml", "calibrate.optimizer", "found 5"]),
    Case("--seed beyond 2**32", _fit(None, "--seed", str(2**32)), ["--seed", str(2**32)]),
    Case("--seed not a number", _fit(None, "--seed", "one"), ["--seed"], code=2),
    Case("--storage mysql without its driver", _fit(None, "--storage", "mysql://u@localhost/db"),
         ["--storage", "MySQLdb", "pip install mysqlclient"],
         skip="MySQLdb is installed" if MYSQL else None),
    Case("--storage of an unknown kind", _fit(None, "--storage", "foo://x"), ["--storage", "foo"]),
    Case("fit --workers 0", _fit(None, "--workers", "0"), ["--workers", "found 0"]),
    Case("fit --workers -3", _fit(None, "--workers", "-3"), ["--workers", "found -3"]),
    Case("batch --workers far above the cores",
         lambda tmp: ["batch", str(_batch_config(tmp)), str(DEMO), "--out", str(tmp / "b"),
                      "--workers", str(4 * (os.cpu_count() or 1) + 1)],
         ["--workers", "cores"]),
    # report
    Case("report on an empty folder", _empty_dir, ["empty", "not a run directory"]),
    Case("report on a folder that is no run", _not_a_run, ["holiday_photos", "not a run"]),
    # batch
    Case("batch: no log matches batch.pattern", _no_match,
         ["batch.yaml", "batch.pattern", "logs", "matches", "notes.txt"]),
    Case("batch: no log matches --pattern", _no_match_cli_pattern,
         ["--pattern", "logs", "*.parquet"]),
    Case("batch: no log succeeded", _all_failed,
         ["logs", "no log was calibrated", "2026-12-01T0800_corrupt.csv", "binary"], new_ok="b"),
    # time grid and segment
    Case("segment shorter than 3 periods of the lowest mode",
         _check(_set("measurement", "segment", {"start_s": 2.0, "duration_s": 0.1})),
         ["hostile.yaml", "measurement.segment", "periods", "Hz"]),
    Case("dt far coarser than the log step", _check(_set("model", "dt", 0.05)),
         ["hostile.yaml", "model.dt", "times the log's sample step"]),
    Case("dt so small the run would take hours", _check(_set("model", "dt", 1e-7)),
         ["hostile.yaml", "model.dt", "time steps", "hours"]),
    # names and folders
    Case("name escaping reports/", _sim(_set("name", "../../x")),
         ["hostile.yaml", "name", "../../x"]),
    Case("output.dir escaping the config's folder", lambda tmp: [
        "simulate", str(_config(tmp, TWO_MASS, _set("output", {"dir": "../../x"})))],
         ["hostile.yaml", "output.dir", "../../x"]),
    # values
    Case("negative linear bounds on a stiffness",
         _fit(_set("calibrate", "parameters", "k1", {"bounds": [-1.0e6, 2.0e7]})),
         ["hostile.yaml", "calibrate.parameters.k1.bounds", "stiffness", "> 0"]),
    Case("zero lower bound on a mass, linear",
         lambda tmp: ["fit", str(_config(tmp, SYNTH, _set(
             "calibrate", "parameters", {"m1.mass": {"bounds": [0.0, 400.0]}}))),
             "--out", str(tmp / "run")],
         ["hostile.yaml", "calibrate.parameters.m1.mass.bounds", "mass"]),
    Case("k = 1e30: ill-conditioned, not 'no path to ground'",
         _sim(_set("model", "springs", 0, "k", 1.0e30)),
         ["hostile.yaml", "model.springs[0].k", "ill-conditioned", "1e+30"],
         absent=["path to ground"]),
    Case("a 1e-30 kg body: ill-conditioned",
         _sim(_set("model", "bodies", 1, "mass", 1.0e-30)),
         ["hostile.yaml", "model.bodies[1].mass", "ill-conditioned", "1e-30"],
         absent=["path to ground"]),
    # logs
    Case("inf in a log is not called NaN", lambda tmp: ["check", str(_with_log(tmp, _inf))],
         ["log.csv", "A2", "infinite", "sample 500"], absent=["NaN"]),
    Case("a duplicated column header", lambda tmp: ["check", str(_with_log(tmp, _dup_header))],
         ["log.csv", "'A1'", "twice"], absent=["A1.1"]),
    # usage
    Case("unknown command", lambda tmp: ["frobnicate", "x.yaml"], [], code=2),
]  # fmt: skip


def _snapshot(root: Path) -> dict[str, tuple[bytes, int] | None]:
    out: dict[str, tuple[bytes, int] | None] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = (p.read_bytes(), p.stat().st_mtime_ns) if p.is_file() else None
    return out


@pytest.fixture
def earlier_run(tmp_path, monkeypatch):
    """A finished earlier run in reports/earlier/ of the working directory (the case's folder)."""
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "reports" / "earlier"
    run.mkdir(parents=True)
    (run / "fit.json").write_text('{"status": "ok", "objective_after": 0.07}\n')
    (run / "history.csv").write_text("index,objective,status\n0,0.5,ok\n1,0.07,ok\n")
    (run / "calibrated.yaml").write_text("k1: 4.0e6\n")
    return run


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input_exits_1_or_2_with_one_line(case, tmp_path, earlier_run, capsys):
    if case.skip:
        pytest.skip(case.skip)
    argv = case.setup(tmp_path)
    before = _snapshot(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == case.code, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tbmcal: error: "), err
    for text in case.expect:
        assert text in err, (text, err)
    for text in case.absent:
        assert text not in err, (text, err)
    # nothing lost: every earlier file untouched; nothing new beside an allowed output folder
    after = _snapshot(tmp_path)
    for rel, content in before.items():
        assert after.get(rel, "gone") == content, f"{rel} changed or vanished"
    new = [r for r in after if r not in before]
    if case.new_ok:
        new = [r for r in new if not r.startswith(case.new_ok)]
    assert not new, f"new files: {new}"


def test_out_in_a_read_only_folder(tmp_path, capsys):
    """chmod 555: refused with exit 1 naming --out; skipped when this user (root) can write
    there regardless of the mode bits, which os.access tells."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("this user can write into a chmod-555 folder (root): os.access says so")
        code = main(["simulate", str(_config(tmp_path, TWO_MASS)), "--out", str(ro / "run")])
        err = capsys.readouterr().err
        assert code == 1 and "--out" in err and "not writable" in err
        assert len(err.strip().splitlines()) == 1
    finally:
        ro.chmod(stat.S_IRWXU)


def test_utf16_log_is_read(tmp_path, capsys):
    """A spreadsheet's "Unicode text" (UTF-16 with a byte-order mark, or without one) is read
    like UTF-8, not refused as binary."""
    d = pd.read_csv(LOG)
    for enc in ("utf-16", "utf-16-le"):
        log = tmp_path / f"log_{enc}.csv"
        log.write_text(d.to_csv(index=False), encoding=enc)
        cfg = _config(tmp_path, SYNTH, _set("measurement", "file", str(log)), f"{enc}.yaml")
        code = main(["check", str(cfg)])
        out = capsys.readouterr()
        assert code == 0, out.err
        assert "binary" not in out.err


def test_align_without_segment_uses_the_span_every_channel_covers(tmp_path, capsys):
    """With align and no segment the window is where every aligned channel has data (was: an
    error that the simulation window reaches beyond the data after the time offset)."""
    fs, n = 200.0, 4000
    rng = np.random.default_rng(3)
    base = np.convolve(rng.standard_normal(n + 50), np.ones(4) / 4, "same")
    ref, late = base[50:], base[50 - 9 : n + 50 - 9]  # 'late' is 9 samples (45 ms) behind
    t = np.arange(n) / fs
    log = tmp_path / "two_clocks.csv"
    pd.DataFrame({"time_s": t, "ref": ref, "late": late}).to_csv(log, index=False)
    data = {
        "name": "aligned",
        "model": {"bodies": [{"name": "b", "mass": 10.0, "dofs": ["x"]}],
                  "springs": [{"name": "k", "between": ["b.x", "ground"], "k": 4.0e4}],
                  "damping": {"modal_zeta": 0.05}, "dt": 0.005},
        "excitation": [{"base": "x", "channel": "ref"}],
        "measurement": {"file": str(log), "time_column": "time_s", "units": "m/s2",
                        "align": {"reference": "ref", "channels": ["late"], "max_lag_s": 0.5}},
        "sensors": [{"name": "top", "channel": "late", "dof": "b.x"}],
    }  # fmt: skip
    cfg = tmp_path / "aligned.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    code = main(["check", str(cfg), "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "reaches beyond" not in out.err


def test_output_dir_is_relative_to_the_config_folder(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "project"
    folder.mkdir()
    cfg = _config(folder, TWO_MASS, _set("output", {"dir": "runs/first"}))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["simulate", str(cfg), "--quiet"]) == 0, capsys.readouterr().err
    assert (folder / "runs" / "first" / "simulated.csv").is_file()
    assert not (elsewhere / "runs").exists()


def test_least_squares_says_why_it_stopped_in_words(tmp_path, capsys):
    """scipy's "`ftol` termination condition is satisfied" becomes a sentence."""
    import json

    cfg = _config(tmp_path, SYNTH, _set("measurement", "segment",
                                        {"start_s": 2.0, "duration_s": 4.0}))  # fmt: skip
    run = tmp_path / "run"
    code = main(["fit", str(cfg), "--out", str(run), "--optimizer", "least-squares",
                 "--max-evals", "200", "--quiet"])  # fmt: skip
    assert code in (0, 3), capsys.readouterr().err
    message = json.loads((run / "fit.json").read_text())["message"]
    assert "termination condition" not in message and "`" not in message, message
    assert message.startswith(("converged:", "stopped:")), message


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


def test_a_bare_optimizer_name_is_accepted(tmp_path):
    """``calibrate.optimizer: hooke-jeeves`` (a name, not a mapping) runs that optimizer."""
    cfg = _config(tmp_path, SYNTH, _set("calibrate", "optimizer", "hooke-jeeves"))
    assert main(["fit", str(cfg), "--out", str(tmp_path / "run"), "--max-evals", "4",
                 "--quiet"]) == 0  # fmt: skip
    import json

    fit = json.loads((tmp_path / "run" / "fit.json").read_text())
    assert fit["optimizer"]["name"] == "hooke-jeeves"
