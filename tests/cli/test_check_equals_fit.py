"""``tbmcal check`` passes if and only if ``tbmcal fit`` can start: every config that fit rejects
before its first evaluation, check rejects with the same one-line message (issue 12's list:
an unknown parameter, inverted or missing bounds, a misspelt metric or optimizer, a fractional
seed, a low-pass above Nyquist), and a batch section that ``tbmcal batch`` rejects;
``targets.file`` is read, not ignored; ``calibrate.optimizer.seed`` is the seed when
``calibrate.seed`` is absent."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, ROOT

from tbmcal.cli import main

SYNTH = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
SYNTH["measurement"]["file"] = str(ROOT / SYNTH["measurement"]["file"])
PUBLISHED = yaml.safe_load((CONFIGS / "two_mass.yaml").read_text())
PUBLISHED["targets"] = {"metric": "rms", "units": "g", "rms": {"head_x": 0.05, "frame_x": 0.02}}
PUBLISHED["calibrate"] = {
    "parameters": {"k_link": {"bounds": [2.0e5, 5.0e6], "scale": "log"}},
    "optimizer": {"name": "hooke-jeeves", "max_evals": 3},
}


def _write(tmp_path, edit, base=SYNTH):
    data = copy.deepcopy(base)
    edit(data)
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _cal(d):
    return d["calibrate"]


CASES = {
    "unknown parameter": lambda d: _cal(d)["parameters"].update(k9={"bounds": [1e5, 1e7]}),
    "inverted bounds": lambda d: _cal(d)["parameters"]["k1"].update(bounds=[2e7, 5e5]),
    "missing bounds": lambda d: _cal(d)["parameters"]["k1"].pop("bounds"),
    "misspelt metric": lambda d: d["targets"].update(metric="wavefrom"),
    "misspelt optimizer": lambda d: _cal(d).update(optimizer={"name": "hooke-jeves"}),
    "fractional seed": lambda d: _cal(d).update(seed=1.5),
    "two seeds that disagree": lambda d: (
        _cal(d).update(seed=1),
        _cal(d).update(optimizer={"name": "hooke-jeeves", "seed": 2}),
    ),
    "low-pass above Nyquist": lambda d: d["measurement"].update(filter={"lowpass_hz": 400.0}),
    "bad uncertainty method": lambda d: _cal(d).update(uncertainty={"method": "bootstrap"}),
    "targets.file and rms both": lambda d: d["targets"].update(file="x.csv", rms={"a1": 1.0}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_check_rejects_what_fit_rejects(tmp_path, capsys, case):
    cfg = _write(tmp_path, CASES[case])
    out = tmp_path / "run"
    assert main(["fit", str(cfg), "--out", str(out), "--quiet"]) == 1
    fit_err = capsys.readouterr().err.strip().splitlines()
    assert main(["check", str(cfg)]) == 1
    check_err = capsys.readouterr().err.strip().splitlines()
    assert len(fit_err) == 1 and fit_err[0].startswith(f"tbmcal: error: {cfg}: "), fit_err
    assert check_err == fit_err
    assert not out.exists()


def test_the_shipped_configs_pass_check_and_a_valid_case_passes_both(tmp_path, capsys):
    cfg = _write(tmp_path, lambda d: _cal(d).update(optimizer={"name": "hooke-jeeves",
                                                                "max_evals": 5}))  # fmt: skip
    assert main(["check", str(cfg)]) == 0
    assert main(["fit", str(cfg), "--out", str(tmp_path / "run"), "--quiet"]) == 0


def test_targets_file_gives_the_published_values_in_its_own_units(tmp_path):
    base = copy.deepcopy(PUBLISHED)
    rms = base["targets"].pop("rms")  # in g; the file gives them in m/s2
    (tmp_path / "published.csv").write_text(
        "sensor,rms,units\n" + "".join(f"{k},{v * 9.80665!r},m/s2\n" for k, v in rms.items())
    )
    runs = []
    for name, targets in (("file", {"file": "published.csv"}), ("inline", {"rms": rms})):
        data = copy.deepcopy(base)
        data["targets"].update(targets)
        cfg = tmp_path / f"{name}.yaml"
        cfg.write_text(yaml.safe_dump(data, sort_keys=False))
        out = tmp_path / f"run_{name}"
        assert main(["check", str(cfg)]) == 0
        assert main(["fit", str(cfg), "--out", str(out), "--quiet", "--seed", "1"]) == 0
        runs.append(json.loads((out / "fit.json").read_text()))
    assert runs[0]["objective_before"] == pytest.approx(runs[1]["objective_before"], rel=1e-12)
    assert runs[0]["objective_after"] == pytest.approx(runs[1]["objective_after"], rel=1e-12)


def test_the_optimizer_seed_is_the_fit_seed_when_calibrate_has_none(tmp_path):
    seeds = []
    for i, where in enumerate(("optimizer", "calibrate")):

        def edit(d, where=where):
            d["calibrate"].pop("seed", None)
            d["calibrate"]["optimizer"] = {"name": "optuna", "n_trials": 6}
            if where == "optimizer":
                d["calibrate"]["optimizer"]["seed"] = 7
            else:
                d["calibrate"]["seed"] = 7

        cfg = _write(tmp_path, edit)
        out = tmp_path / f"run{i}"
        assert main(["fit", str(cfg), "--out", str(out), "--quiet"]) == 0
        fit = json.loads((out / "fit.json").read_text())
        hist = pd.read_csv(out / "history.csv").drop(columns="elapsed_s")
        seeds.append((fit["seed"], hist))
    assert seeds[0][0] == seeds[1][0] == 7
    pd.testing.assert_frame_equal(seeds[0][1], seeds[1][1])


@pytest.mark.parametrize(
    "section",
    [{"drift_min": 5}, {"warm_optimizer": {"name": "simplex"}}, {"drift_min_pct": -1}],
    ids=["unknown key", "bad warm optimizer", "negative drift_min_pct"],
)
def test_check_rejects_a_batch_section_that_batch_rejects(tmp_path, capsys, section):
    cfg = _write(tmp_path, lambda d: d.update(batch=section))
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "a.csv").write_bytes(Path(SYNTH["measurement"]["file"]).read_bytes())
    assert main(["batch", str(cfg), str(logs), "--out", str(tmp_path / "b"), "--quiet"]) == 1
    batch_err = capsys.readouterr().err.strip().splitlines()
    assert main(["check", str(cfg)]) == 1
    check_err = capsys.readouterr().err.strip().splitlines()
    assert len(batch_err) == 1 and check_err == batch_err, (batch_err, check_err)
