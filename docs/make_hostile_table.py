"""Run the hostile cases of issue 21 and write docs/hostile_cases.md (case, expected, seen).

Each case builds its inputs in a fresh temporary folder, runs the command line in this process
(``tbmcal.cli.main``, as a user would type it), and compares what happened with what the README
promises: the exit code, the key words of the one ``tbmcal: error:`` line, that every input file
is byte-for-byte unchanged (sha256 before and after) and, where the case says, the state left on
disk. ``python docs/make_hostile_table.py`` rewrites the table; ``--check`` exits 1 when the
committed table differs from what the cases produce now. tests/cli/test_hostile_cases.py runs
every case.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import errno
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "hostile_cases.md"
SYNTH = yaml.safe_load((ROOT / "configs" / "synthetic_recovery.yaml").read_text())
LOG = ROOT / "measurements" / "synthetic_chain4_noise3pct.csv"
DEMO = ROOT / "measurements" / "batch_demo"


# -- building blocks ---------------------------------------------------------------------------
def config(folder: Path, edit: Callable[[dict], None] | None = None, name: str = "cfg.yaml",
           log: Path | None = None) -> Path:  # fmt: skip
    """The synthetic-recovery config (a 4 s segment, 8 evaluations) in folder, edited."""
    data = copy.deepcopy(SYNTH)
    data["measurement"]["file"] = str(log or LOG)
    data["measurement"]["segment"] = {"start_s": 2.0, "duration_s": 4.0}
    data["calibrate"]["optimizer"] = {"name": "hooke-jeeves", "max_evals": 8}
    if edit:
        edit(data)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def put(*keys_and_value):
    *keys, value = keys_and_value

    def edit(d):
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value

    return edit


def quiet(argv: list[str]) -> int:
    """Run a preparing command, its output swallowed; it must succeed."""
    from tbmcal.cli import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main([*argv, "--quiet"])
    if code != 0:
        raise RuntimeError(f"preparing {argv} exited {code}")
    return code


def running_state(run: Path) -> None:
    """fit.json as a killed (kill -9) fit leaves it: the running state."""
    fit = json.loads((run / "fit.json").read_text())
    keys = ("config_sha256", "seed", "measurement_sha256", "started_utc", "tbmcal_version")
    state = {k: fit.get(k) for k in keys}
    state["measurement_sha256"] = [m["sha256"] for m in fit["measurement"]]
    state["status"] = "running"
    (run / "fit.json").write_text(json.dumps(state, indent=2))
    for name in ("calibrated.yaml", "errors.csv", "errors.md", "signals.csv"):
        (run / name).unlink(missing_ok=True)


def batch_config(folder: Path) -> Path:
    data = yaml.safe_load((DEMO / "batch_demo.yaml").read_text())
    data["measurement"]["file"] = str(DEMO / "2026-12-01T0800_synthetic_truth.csv")
    data["calibrate"]["optimizer"] = {"name": "hooke-jeeves", "max_evals": 6}
    data["measurement"]["segment"] = {"start_s": 1.0, "duration_s": 3.0}
    data.get("batch", {}).pop("reference", None)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "batch.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def demo_logs(folder: Path, n: int = 2) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for src in sorted(DEMO.glob("*.csv"))[:n]:
        (folder / src.name).write_bytes(src.read_bytes())
    return folder


# -- the cases ---------------------------------------------------------------------------------
@dataclass
class Case:
    """setup(tmp) writes the inputs and returns the command line; the run happens in
    ``tmp/cwd`` when cwd is set. words: texts stderr must hold; after(tmp, stdout): a problem
    with what is left on disk or printed, or None; outputs: folders (relative to tmp) whose
    files the command may write or change; everything else present before must be unchanged;
    errors: how many ``tbmcal: error:`` lines (0 for a success or a failed run)."""

    name: str
    expected: str
    setup: Callable[[Path], list[str]]
    code: int = 1
    words: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    after: Callable[[Path, str], str | None] | None = None
    cwd: str | None = None
    patch: Callable[[], contextlib.AbstractContextManager] | None = None
    subprocess: bool = False  # run `python -m tbmcal.cli` (the workers' stderr is the real one)
    slow: bool = False
    errors: int = 1


def _log_named(name: str, *extra: str):
    def setup(tmp):
        d = tmp / "DIR"
        (d / name).write_bytes(LOG.read_bytes())
        config(d, log=Path(name))
        return ["fit", "cfg.yaml", "--out", ".", "--quiet", *extra]

    return setup


def _foreign_out(tmp):
    out = tmp / "mine"
    out.mkdir()
    (out / "errors.md").write_text("# my notes on the errors\n")
    (out / "history.csv").write_text("date,event\n2026-01-01,installed\n")
    return ["fit", str(config(tmp)), "--out", str(out), "--quiet"]


def _fit_own_calibrated(tmp):
    quiet(["fit", str(config(tmp, put("name", "x"))), "--out", str(tmp / "reports" / "x")])
    return ["fit", "reports/x/calibrated.yaml", "--quiet"]


def _simulate_own_calibrated(tmp):
    quiet(["fit", str(config(tmp, put("name", "x"))), "--out", str(tmp / "reports" / "x")])
    return ["simulate", "reports/x/calibrated.yaml", "--quiet"]


def _simulated_beside(tmp, stdout):
    return None if (tmp / "reports" / "x" / "simulated.csv").exists() else "no simulated.csv"


def _stale_report(tmp):
    cfg, run = config(tmp), tmp / "run"
    quiet(["fit", str(cfg), "--out", str(run)])
    quiet(["report", str(run)])
    return ["fit", str(cfg), "--out", str(run), "--quiet"]


def _no_stale_report(tmp, stdout):
    left = [n for n in ("report.html", "report.md") if (tmp / "run" / n).exists()]
    return f"{', '.join(left)} of the earlier run left beside the new fit" if left else None


def _dir_for_history(tmp):
    cfg, run = config(tmp), tmp / "run"
    quiet(["fit", str(cfg), "--out", str(run)])
    (run / "history.csv").unlink()
    (run / "history.csv").mkdir()
    return ["fit", str(cfg), "--out", str(run), "--quiet"]


def _foreign_report_out(tmp):
    run = tmp / "run"
    quiet(["fit", str(config(tmp)), "--out", str(run)])
    mine = tmp / "mine"
    mine.mkdir()
    (mine / "report.html").write_text("<html>my own report</html>\n")
    return ["report", str(run), "--out", str(mine)]


def _foreign_simulate_out(tmp):
    mine = tmp / "results"
    mine.mkdir()
    (mine / "rms.csv").write_text("sensor,rms\nmine,1.0\n")
    return ["simulate", str(config(tmp)), "--out", str(mine)]


def _resume_failed(tmp):
    cfg, run = config(tmp), tmp / "run"
    quiet(["fit", str(cfg), "--out", str(run)])
    fit = json.loads((run / "fit.json").read_text())
    fit.update(status="failed", message="simulation failed: diverged", ok=False)
    (run / "fit.json").write_text(json.dumps(fit))
    return ["fit", str(cfg), "--out", str(run), "--resume", "--quiet"]


def _altered_row(tmp):
    cfg, run = config(tmp, put("calibrate", "optimizer", "max_evals", 30)), tmp / "run"
    quiet(["fit", str(cfg), "--out", str(run)])
    running_state(run)
    lines = (run / "history.csv").read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    row = lines[10].rstrip("\n").split(",")
    row[header.index("objective")] = "0.0001"
    lines[10] = ",".join(row) + "\n"
    (run / "history.csv").write_text("".join(lines[:20]))
    return ["fit", str(cfg), "--out", str(run), "--resume", "--quiet"]


def _cut_history(tmp):
    edit = put("calibrate", "optimizer", "max_evals", 30)
    cfg, run, ref = config(tmp, edit), tmp / "run", tmp / "ref"
    quiet(["fit", str(cfg), "--out", str(ref)])
    quiet(["fit", str(cfg), "--out", str(run)])
    running_state(run)
    text = (run / "history.csv").read_text()
    cut = text.index("\n", len(text) // 2) - 7  # mid-line, half way
    (run / "history.csv").write_text(text[:cut])
    return ["fit", str(cfg), "--out", str(run), "--resume", "--quiet"]


def _same_history(tmp, stdout):
    cols = ["index", "batch", "objective"]
    a = pd.read_csv(tmp / "run" / "history.csv")[cols]
    b = pd.read_csv(tmp / "ref" / "history.csv")[cols]
    if not a.equals(b):
        return "the resumed history.csv differs from the uninterrupted run's (index, batch)"
    return None


def _enospc():
    from tbmcal.calibration.evaluations import Evaluations

    def full(self, rows):
        if rows:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))

    return mock.patch.object(Evaluations, "_write", full)


def _not_running(tmp, stdout):
    fit = json.loads((tmp / "run" / "fit.json").read_text())
    return f"fit.json left {fit['status']!r}" if fit.get("status") == "running" else None


def _storage(url: str, prepare: Callable[[Path], None] | None = None):
    def setup(tmp):
        if prepare:
            prepare(tmp)
        cfg = config(tmp, put("calibrate", "optimizer", {"name": "optuna", "n_trials": 4}))
        return ["fit", str(cfg), "--out", str(tmp / "run"), "--storage", url.format(tmp=tmp)]

    return setup


def _dup_dt(tmp):
    cfg = config(tmp)
    text = cfg.read_text().replace("  dt: 0.001\n", "  dt: 0.001\n  dt: 0.01\n")
    cfg.write_text(text)
    return ["check", str(cfg)]


def _check(edit):
    return lambda tmp: ["check", str(config(tmp, edit))]


def _fit(edit=None, *extra):
    return lambda tmp: ["fit", str(config(tmp, edit)), "--out", str(tmp / "run"), *extra]


def _bad_params(tmp):
    p = tmp / "my_params.yaml"
    p.write_text("k_nope: 3.0e6\n")
    return ["simulate", str(config(tmp)), "--params", str(p), "--out", str(tmp / "sim")]


def _log_edit(edit, name="log.csv"):
    def setup(tmp):
        d = pd.read_csv(LOG)
        d = edit(d)
        log = tmp / name
        d.to_csv(log, index=False)
        return ["check", str(config(tmp, log=log))]

    return setup


def _ms(d):
    d["time_s"] = d["time_s"] * 1000.0
    return d


def _spike(d):
    d.loc[700, "A2"] = 1e160
    return d


def _special_log(kind: str):
    def setup(tmp):
        log = tmp / "log.csv"
        if kind == "zero":
            log.symlink_to("/dev/zero")
        else:
            os.mkfifo(log)
        return ["check", str(config(tmp, log=log))]

    return setup


def _nul_log(tmp):
    log = tmp / "log.csv"
    log.write_bytes(b"\0" * 4096)
    return ["check", str(config(tmp, log=log))]


def _huge_cell(tmp):
    text = LOG.read_text().splitlines(keepends=True)
    cols = text[100].split(",")
    cols[2] = "x" * 16000
    text[100] = ",".join(cols)
    log = tmp / "log.csv"
    log.write_text("".join(text))
    return ["check", str(config(tmp, log=log))]


def _batch_rerun_failed(tmp):
    data = demo_logs(tmp / "data", 1)
    (data / "2026-12-02T0800_broken.csv").write_text("time_s,F2_N\n0,1\n")
    cfg = batch_config(tmp)
    with contextlib.suppress(RuntimeError):
        quiet(["batch", str(cfg), str(data), "--out", str(tmp / "b"), "--no-report"])
    return ["batch", str(cfg), str(data), "--out", str(tmp / "b"), "--no-report", "--json"]


def _batch_counts(tmp, stdout):
    c = json.loads(stdout)["counts"]
    if (c["failed"], c["skipped"]) != (1, 1):
        return f"--json counts failed {c['failed']}, skipped {c['skipped']}; expected 1 and 1"
    return None


def _one_log(tmp, stdout):
    logs = [lg["file"] for lg in json.loads(stdout)["logs"]]
    return None if len(logs) == 1 else f"the rerun read {len(logs)} logs: {logs}"


def _nul_batch(tmp):
    data = tmp / "data"
    data.mkdir()
    (data / "2026-12-01T0800_nul.csv").write_bytes(b"\0" * 4096)
    return ["batch", str(batch_config(tmp)), str(data), "--out", str(tmp / "b"), "--no-report"]


def _short_reason(tmp, stdout):
    reason = str(pd.read_csv(tmp / "b" / "summary.csv")["reason"].iloc[0])
    return None if len(reason) <= 600 else f"summary.csv's reason is {len(reason)} characters"


def _batch_out_in_data(tmp):
    data = demo_logs(tmp / "data", 1)
    return ["batch", str(batch_config(tmp)), str(data), "--out", str(data), "--no-report"]


def _batch_out_below_data(tmp):
    data = demo_logs(tmp / "data", 1)
    cfg = batch_config(tmp)
    argv = ["batch", str(cfg), str(data), "--out", str(data / "out"), "--no-report",
            "--pattern", "**/*.csv"]  # fmt: skip
    quiet(argv)
    return [*argv, "--json"]


def _dangling(tmp):
    data = demo_logs(tmp / "data", 1)
    (data / "2026-12-03T0800_moved.csv").symlink_to(tmp / "gone.csv")
    return ["batch", str(batch_config(tmp)), str(data), "--out", str(tmp / "b"), "--no-report"]


def _out_symlink(tmp):
    (tmp / "elsewhere").mkdir()
    proj = tmp / "proj"
    proj.mkdir()
    (proj / "runs").symlink_to(tmp / "elsewhere")
    return ["simulate", str(config(proj, put("output", {"dir": "runs/a"})))]


def _journal_relative(tmp):
    edit = put("calibrate", "optimizer", {"name": "optuna", "n_trials": 3,
                                          "storage": "journal:study.log"})  # fmt: skip
    cfg = config(tmp / "proj", edit)
    return ["fit", str(cfg), "--out", str(tmp / "run"), "--quiet"]


def _journal_in_config_folder(tmp, stdout):
    if (tmp / "cwd" / "study.log").exists():
        return "the journal was written into the working directory"
    if not (tmp / "proj" / "study.log").exists():
        return "no journal in the config's folder"
    return None


def _worker_warning(tmp):
    data = demo_logs(tmp / "data", 2)
    cfg = batch_config(tmp)
    return ["batch", str(cfg), str(data), "--out", str(tmp / "b"), "--no-report",
            "--workers", "2", "--quiet"]  # fmt: skip


def _unstable(tmp):
    def edit(d):
        d["model"]["integrator"] = "newmark"
        d["model"]["newmark"] = {"beta": 0.0, "gamma": 0.5}  # central differences
        d["model"]["bodies"][3]["mass"] = 2.0  # a 254 Hz mode: omega * dt = 3.2 > 2
        d["model"]["dt"] = 0.002

    return ["check", str(config(tmp, edit))]


def _failing_fit(tmp):
    """Newmark stable at the config's values, unstable at the start point of the search (k4 at
    its initial value): every evaluation diverges, the fit fails."""

    def edit(d):
        d["model"]["integrator"] = "newmark"
        d["model"]["newmark"] = {"beta": 0.0, "gamma": 0.5}
        d["model"]["bodies"][3]["mass"] = 2.0
        d["calibrate"]["parameters"] = {"k4": {"bounds": [5.0e5, 4.0e7], "initial": 3.9e7}}
        d["calibrate"]["optimizer"]["max_evals"] = 1

    return ["fit", str(config(tmp, edit)), "--out", str(tmp / "run"), "--quiet"]


def _no_calibrated(tmp, stdout):
    fit = json.loads((tmp / "run" / "fit.json").read_text())
    if fit.get("status") != "failed":
        return f"fit.json says {fit.get('status')!r}, expected failed"
    wrote = (tmp / "run" / "calibrated.yaml").exists()
    return "a failed fit wrote calibrated.yaml" if wrote else None


CASES: list[Case] = [
    # -- wrong: data lost, or a failure reported as success
    Case("`cd DIR && fit cfg.yaml --out .`, the log is DIR/signals.csv",
         "exit 1 naming --out and the log; the log unchanged",
         _log_named("signals.csv"), words=("--out", "input", "signals.csv"), cwd="DIR"),
    Case("the same with the log named history.csv", "exit 1 naming --out and the log",
         _log_named("history.csv"), words=("--out", "history.csv"), cwd="DIR"),
    Case("the same with the log named log.csv", "exit 1: the folder of the inputs",
         _log_named("log.csv"), words=("--out", "folder of this run's inputs", "--overwrite"),
         cwd="DIR"),
    Case("the same with errors.csv and --overwrite", "exit 1: never over an input",
         _log_named("errors.csv", "--overwrite"), words=("--out", "errors.csv", "input"),
         cwd="DIR"),
    Case("--out into a folder of the user's (errors.md, history.csv)",
         "exit 1 naming --out and the files; nothing written",
         _foreign_out, words=("--out", "did not write", "errors.md", "--overwrite")),
    Case("fit reports/x/calibrated.yaml (the run directory holds the config)",
         "exit 1 naming the config's folder; the config unchanged",
         _fit_own_calibrated, words=("reports/x/calibrated.yaml", "name", "input"), slow=True),
    Case("simulate reports/x/calibrated.yaml (its own run directory)",
         "exit 0: simulated.csv beside it, the config unchanged", _simulate_own_calibrated,
         code=0, errors=0, after=_simulated_beside, slow=True),
    Case("a fresh fit into a run directory with another run's report.html",
         "exit 0; the earlier report removed", _stale_report, code=0, errors=0,
         outputs=("run",), after=_no_stale_report, slow=True),
    Case("a directory where the run directory's history.csv should be",
         "exit 1 naming history.csv", _dir_for_history, outputs=("run",),
         words=("history.csv", "expected a file, found a directory")),
    Case("report --out a folder holding the user's report.html", "exit 1 naming --out",
         _foreign_report_out, words=("--out", "did not write", "report.html")),
    Case("simulate --out a folder holding the user's rms.csv", "exit 1 naming --out",
         _foreign_simulate_out, words=("--out", "did not write", "rms.csv")),
    Case("--resume on a failed fit", "exit 3 saying the fit failed; nothing written",
         _resume_failed, code=3, words=("nothing to resume", "status failed", "diverged")),
    Case("--resume with a history.csv row whose objective was altered",
         "exit 1 naming history.csv, the line and both objectives",
         _altered_row, words=("history.csv", "line 11", "objective", "0.0001"), slow=True),
    Case("--resume with a history.csv cut mid-line", "exit 0; the same rows and batch numbers "
         "as the uninterrupted run", _cut_history, code=0, errors=0, outputs=("run",),
         after=_same_history, slow=True),
    # -- internal errors
    Case("disk full (ENOSPC) while history.csv grows", "exit 3 naming history.csv; fit.json "
         "not left running", _fit(), code=3, words=("history.csv", "No space left"),
         outputs=("run",), after=_not_running, patch=_enospc),
    Case("--out /sys/...", "exit 1 naming --out", lambda tmp: [
        "simulate", str(config(tmp)), "--out", "/sys/tbmcal_hostile"], words=("--out", "/sys")),
    Case("--storage journal:/dev/null", "exit 1 naming --storage",
         _storage("journal:/dev/null"), words=("--storage", "/dev/null", "regular file")),
    Case("--storage sqlite where nothing can be written (/proc)", "exit 1 naming --storage",
         _storage("sqlite:////proc/tbmcal_study.db"), words=("--storage", "/proc", "writable")),
    Case("--storage sqlite on a directory", "exit 1 naming --storage",
         _storage("sqlite:///{tmp}/adir", lambda tmp: (tmp / "adir").mkdir()),
         words=("--storage", "adir", "a directory")),
    # -- poor
    Case("duplicate YAML key (dt twice)", "exit 1 naming the file, model.dt and the lines",
         _dup_dt, words=("cfg.yaml", "model.dt", "twice", "line")),
    Case("mass: true", "exit 1 naming the key, expected a number",
         _check(put("model", "bodies", 0, "mass", True)),
         words=("cfg.yaml", "model.bodies[0].mass", "number", "True")),
    Case("k: true", "exit 1 naming the key, expected a number",
         _check(put("model", "springs", 1, "k", True)),
         words=("cfg.yaml", "model.springs[1].k", "number", "True")),
    Case("model.duration_s shorter than the segment", "exit 1 naming model.duration_s",
         _check(put("model", "duration_s", 1.0)), words=("cfg.yaml", "model.duration_s",
                                                          "segment")),
    Case("an optuna key under hooke-jeeves", "exit 1 saying it is an optuna setting",
         _check(put("calibrate", "optimizer", "n_trials", 5)),
         words=("cfg.yaml", "calibrate.optimizer", "n_trials", "optuna"),
         ),
    Case("--max-evals 0", "exit 1 naming --max-evals", _fit(None, "--max-evals", "0"),
         words=("--max-evals", "found 0")),
    Case("--optimizer NAME unknown", "exit 1 naming --optimizer",
         _fit(None, "--optimizer", "simplex"), words=("--optimizer", "simplex", "hooke-jeeves")),
    Case("--params with an unknown name", "exit 1 naming the params file",
         _bad_params, words=("my_params.yaml", "--params", "k_nope")),
    Case("a time column in ms named time_s", "exit 1 saying the times look like ms",
         _log_edit(_ms), words=("log.csv", "milliseconds", "time_scale: ms")),
    Case("one 1e160 spike", "exit 1 naming the sample, not 'at the rails'",
         _log_edit(_spike), words=("log.csv", "A2", "1e+160", "sample")),
    Case("the log is /dev/zero", "exit 1: not a regular file", _special_log("zero"),
         words=("log.csv", "not a regular file")),
    Case("the log is a FIFO", "exit 1: not a regular file", _special_log("fifo"),
         words=("log.csv", "not a regular file")),
    Case("a 4096-NUL-byte log", "exit 1 with a short reason", _nul_log,
         words=("log.csv", "binary", "NUL")),
    Case("a 16,000-character text cell in a log", "exit 1 quoting a short excerpt",
         _huge_cell, words=("log.csv", "characters")),
    Case("batch rerun with a failed log", "the failed log counted as failed, not skipped",
         _batch_rerun_failed, code=0, errors=0, outputs=("b",), after=_batch_counts, slow=True),
    Case("batch --out DATA_DIR", "exit 1 naming --out", _batch_out_in_data,
         words=("--out", "data folder")),
    Case("batch output inside the data folder, rerun", "the outputs not read back as logs",
         _batch_out_below_data, code=0, errors=0, outputs=("data/out",), after=_one_log,
         slow=True),
    Case("a dangling symlink among the logs", "reported, naming the link",
         _dangling, code=0, errors=0, words=("2026-12-03T0800_moved.csv", "missing file",
                                             "left out"), outputs=("b",), slow=True),
    Case("output.dir through a symlink out of the config's folder", "exit 1 naming output.dir",
         _out_symlink, words=("cfg.yaml", "output.dir", "symbolic link")),
    Case("a relative journal path in the config", "the journal in the config's folder",
         _journal_relative, code=0, errors=0, outputs=("run", "proj", "cwd"),
         after=_journal_in_config_folder, cwd="cwd", slow=True),
    Case("a newline in name", "exit 1 naming name", _check(put("name", "x\nwrote /etc/passwd")),
         words=("cfg.yaml", "name", "line break")),
    Case("a 4096-NUL-byte log in a batch", "the log failed with a short reason",
         _nul_batch, code=1, words=("NUL", "binary"), outputs=("b",), after=_short_reason),
    Case("worker warnings", "one tbmcal: warning: line each, no file:line",
         _worker_warning, code=0, errors=0, outputs=("b",), words=("tbmcal: warning:",),
         subprocess=True, slow=True),
    Case("an unstable Newmark configuration", "check exits 1 naming model.newmark",
         _unstable, words=("cfg.yaml", "model.newmark", "unstable", "dt <=")),
    Case("a fit whose every evaluation diverges", "exit 3; fit.json failed, no calibrated.yaml",
         _failing_fit, code=3, errors=0, outputs=("run",), after=_no_calibrated),
]  # fmt: skip


# -- running a case ----------------------------------------------------------------------------
@dataclass
class Seen:
    code: int
    err: str
    problems: list[str] = field(default_factory=list)

    def line(self, tmp: Path) -> str:
        """The first error line (else the first other ``tbmcal:`` line that is no warning:
        warnings of parallel workers come in any order), normalised so that the table does
        not change from run to run."""
        lines = [ln for ln in self.err.splitlines() if ln.startswith("tbmcal: error:")]
        lines = lines or [
            ln
            for ln in self.err.splitlines()
            if ln.startswith("tbmcal:") and not ln.startswith("tbmcal: warning:")
        ]
        text = lines[0] if lines else ""
        text = re.sub(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", "<time>", text)
        for p in sorted({str(tmp), os.path.realpath(tmp)}, key=len, reverse=True):
            text = text.replace(p, "<tmp>")
        return text if len(text) <= 200 else text[:197] + "..."


def _hashes(root: Path, skip: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if any(rel == s or rel.startswith(s.rstrip("/") + "/") for s in skip if s != "."):
            continue
        if p.is_file() and not p.is_symlink() and not p.is_fifo():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@contextlib.contextmanager
def _in(folder: Path) -> Iterator[None]:
    old = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(old)


def run_case(case: Case, tmp: Path) -> tuple[Seen, list[str]]:
    """Run the case in tmp; (what was seen, the problems against what was expected)."""
    from tbmcal.cli import main

    (tmp / (case.cwd or ".")).mkdir(parents=True, exist_ok=True)
    with _in(tmp / (case.cwd or ".")):
        argv = case.setup(tmp)
    before = _hashes(tmp, case.outputs)
    err, out = io.StringIO(), io.StringIO()
    patch = case.patch() if case.patch else contextlib.nullcontext()
    with _in(tmp / case.cwd if case.cwd else tmp), patch:
        if case.subprocess:
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *sys.path]))
            proc = subprocess.run([sys.executable, "-m", "tbmcal.cli", *argv], env=env,
                                  capture_output=True, text=True, timeout=900)  # fmt: skip
            code = proc.returncode
            err.write(proc.stderr)
            out.write(proc.stdout)
        else:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                try:
                    code = main(argv)
                except SystemExit as exc:
                    code = int(exc.code or 0)
    seen = Seen(code, err.getvalue())
    problems = []
    if code != case.code:
        problems.append(f"exit {code}, expected {case.code}")
    errors = [ln for ln in seen.err.splitlines() if ln.startswith("tbmcal: error:")]
    if len(errors) != case.errors:
        problems.append(f"{len(errors)} error lines, expected {case.errors}")
    if "Traceback" in seen.err or "internal error" in seen.err:
        problems.append("an internal error")
    for w in case.words:
        if w not in seen.err:
            problems.append(f"{w!r} not in the message")
    if any(len(ln) > 600 for ln in seen.err.splitlines()):
        problems.append("a line longer than 600 characters")
    if re.search(r"\.py:\d+: ", seen.err):
        problems.append("a raw file:line warning")
    after = _hashes(tmp, case.outputs)
    changed = [k for k, v in before.items() if after.get(k) != v]
    if changed:
        problems.append(f"changed: {', '.join(changed)}")
    if case.after:
        p = case.after(tmp, out.getvalue())
        if p:
            problems.append(p)
    seen.problems = problems
    if os.environ.get("HOSTILE_VERBOSE"):
        print(case.name, code, seen.err, out.getvalue()[-2000:], file=sys.stderr)
    return seen, problems


def table(results: list[tuple[Case, Seen, Path]]) -> str:
    rows = ["# Hostile cases (issue 21)", "",
            "Generated by `python docs/make_hostile_table.py` (tests/cli/test_hostile_cases.py "
            "runs every case; do not edit by hand). *Seen* is the exit code and the first "
            "`tbmcal:` line the command printed, paths below the case's temporary folder "
            "shown as `<tmp>`; every case also checks that no input file changed (sha256).", "",
            "| case | expected | seen |", "|---|---|---|"]  # fmt: skip
    for case, seen, tmp in results:
        verdict = (
            "as expected" if not seen.problems else "NOT as expected: " + "; ".join(seen.problems)
        )
        line = seen.line(tmp).replace("|", "\\|")
        shown = f"exit {seen.code}" + (f": `{line}`" if line else "")
        rows.append(f"| {case.name} | {case.expected} | {shown} ({verdict}) |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the committed table")
    ap.add_argument("-k", help="only cases whose name contains this")
    args = ap.parse_args(argv)
    results = []
    for case in CASES:
        if args.k and args.k not in case.name:
            continue
        tmp = Path(tempfile.mkdtemp(prefix="tbmcal_hostile_"))
        try:
            seen, problems = run_case(case, tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        results.append((case, seen, tmp))
        print(f"{'ok ' if not problems else 'BAD'} {case.name}: {problems or ''}", file=sys.stderr)
    text = table(results)
    if args.k:
        print(text)
        return 0
    if args.check:
        same = TABLE.exists() and TABLE.read_text() == text
        print("table is current" if same else f"{TABLE} differs from the cases' results")
        return 0 if same else 1
    TABLE.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
