"""``tbmcal fit --resume`` where the user meets it: what it refuses (other data, another seed, a
damaged history.csv: exit 1, one line naming the file), what it does not do (a finished fit is
left as it is) and what it says (no earlier run: a fresh fit)."""

from __future__ import annotations

import json
import shutil

import pytest
import yaml
from _helpers import CONFIGS, ROOT, run_cli

FAST = ["--optimizer", "hooke-jeeves", "--max-evals", "6", "--quiet"]


@pytest.fixture
def own_data(tmp_path):
    """synthetic_recovery.yaml with its own copy of the log (which a test may change)."""
    data = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    log = tmp_path / "log.csv"
    shutil.copyfile(ROOT / data["measurement"]["file"], log)
    data["measurement"]["file"] = str(log)
    data["measurement"]["segment"] = {"start_s": 2.0, "duration_s": 4.0}  # a quick fit
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    return cfg, log


def _snapshot(folder):
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def _interrupted(run):
    """Make the finished run in run look like one killed mid-fit (fit.json says running)."""
    state = json.loads((run / "fit.json").read_text())
    keep = ("config_sha256", "seed", "started_utc", "tbmcal_version")
    state = {k: state[k] for k in keep} | {
        "status": "running",
        "measurement_sha256": [m["sha256"] for m in state["measurement"]],
    }
    (run / "fit.json").write_text(json.dumps(state))


def _one_line_error(proc):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("tbmcal: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_resume_refuses_changed_data(tmp_path, own_data):
    cfg, log = own_data
    run = tmp_path / "run"
    assert run_cli("fit", cfg, *FAST, "--out", run).returncode == 0
    _interrupted(run)
    before = _snapshot(run)
    text = log.read_text().splitlines()
    text[5] += "1"  # one sample of the log differs (one more digit)
    log.write_text("\n".join(text) + "\n")
    line = _one_line_error(run_cli("fit", cfg, *FAST, "--out", run, "--resume"))
    assert str(log) in line and "data changed" in line and "sha256" in line
    assert _snapshot(run) == before  # nothing written


def test_resume_refuses_another_seed(tmp_path, own_data):
    cfg, _ = own_data
    run = tmp_path / "run"
    assert run_cli("fit", cfg, *FAST, "--out", run, "--seed", "3").returncode == 0
    _interrupted(run)
    before = _snapshot(run)
    line = _one_line_error(run_cli("fit", cfg, *FAST, "--out", run, "--resume", "--seed", "4"))
    assert str(run / "fit.json") in line and "seed 4" in line and "seed 3" in line
    assert _snapshot(run) == before
    # without --seed the run's own seed (3, not the config's 1) continues it
    proc = run_cli("fit", cfg, *FAST, "--out", run, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((run / "fit.json").read_text())["seed"] == 3


def test_resume_of_a_finished_fit_does_nothing(tmp_path, own_data):
    cfg, _ = own_data
    run = tmp_path / "run"
    assert run_cli("fit", cfg, *FAST, "--out", run).returncode == 0
    before = _snapshot(run)
    proc = run_cli("fit", cfg, *FAST[:-1], "--out", run, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("nothing to resume: the fit in")
    assert "finished (status ok, 6 evaluations" in proc.stdout
    assert _snapshot(run) == before  # not one evaluation appended, no file touched


def test_resume_without_an_earlier_run_says_it_starts_fresh(tmp_path, own_data):
    cfg, _ = own_data
    run = tmp_path / "new"
    proc = run_cli("fit", cfg, *FAST, "--out", run, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"--resume: no earlier run in {run}" in proc.stderr
    assert "starting a fresh fit" in proc.stderr
    fit = json.loads((run / "fit.json").read_text())
    assert fit["status"] == "ok" and fit["nfev"] == 6


def test_a_garbage_row_in_history_is_an_error_naming_the_line(tmp_path, own_data):
    cfg, _ = own_data
    run = tmp_path / "run"
    assert run_cli("fit", cfg, *FAST, "--out", run).returncode == 0
    _interrupted(run)
    hist = run / "history.csv"
    lines = hist.read_text().splitlines()
    lines[3] = lines[3].replace(",ok,", ",0k,") if ",ok," in lines[3] else "3,1,garbage"
    hist.write_text("\n".join(lines) + "\n")
    line = _one_line_error(run_cli("fit", cfg, *FAST, "--out", run, "--resume"))
    assert f"{hist}: line 4: " in line and "not a row tbmcal wrote" in line
    lines[3] = "3,1,garbage"
    hist.write_text("\n".join(lines) + "\n")
    line = _one_line_error(run_cli("fit", cfg, *FAST, "--out", run, "--resume"))
    assert f"{hist}: line 4: expected " in line and "fields, found 3 fields" in line
    # a torn last line (a hard kill mid-write) is not garbage: it is dropped
    hist.write_text("\n".join(lines[:3]) + "\n" + lines[4][:9])
    proc = run_cli("fit", cfg, *FAST, "--out", run, "--resume")
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_a_fresh_optuna_fit_starts_a_new_study_and_resume_replays_it(tmp_path, own_data):
    import optuna

    from tbmcal.app.fitting import fit
    from tbmcal.exceptions import TbmcalWarning

    cfg, _ = own_data
    url = f"journal:{tmp_path / 'journal.log'}"
    kw = {"optimizer": "optuna", "storage": url, "progress": False}
    whole = fit(cfg, out=tmp_path / "whole", max_evals=20, **kw)
    fit(cfg, out=tmp_path / "run", max_evals=8, **{**kw, "storage": f"{url}2"})
    _interrupted(tmp_path / "run")  # as if killed after 8 trials
    resumed = fit(cfg, out=tmp_path / "run", max_evals=20, resume=True,
                  **{**kw, "storage": f"{url}2"})  # fmt: skip
    assert resumed.summary["objective_after"] == whole.summary["objective_after"]
    assert resumed.summary["evaluations_this_run"] == 12
    with pytest.warns(TbmcalWarning, match=r"replaced study 'tbmcal' \(20 trials\)"):
        again = fit(cfg, out=tmp_path / "whole", max_evals=20, **kw)  # not a continuation
    assert again.summary["objective_after"] == whole.summary["objective_after"]
    study = optuna.load_study(study_name="tbmcal", storage=optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(tmp_path / "journal.log"))))  # fmt: skip
    assert len(study.trials) == 20
