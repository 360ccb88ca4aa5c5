"""The notebook API: tbmcal.fit returns a typed FitResult; Config.from_dict; write=False."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from _helpers import CONFIGS, ROOT

import tbmcal
from tbmcal.calibration.result import OptimizeResult
from tbmcal.rundir_schema import ERRORS_COLUMNS, FIT_KEYS, RUN_FILES, history_columns

pytestmark = pytest.mark.filterwarnings("ignore::tbmcal.exceptions.FitWarning")  # short fits

CONFIG = CONFIGS / "synthetic_recovery.yaml"
NAMES = ["k1", "k2", "k3", "k4"]


@pytest.fixture(scope="module")
def result(synthetic_fit):
    return synthetic_fit  # tests/conftest.py: one fit for the whole run


def test_fit_returns_a_frozen_fit_result_with_one_estimate_per_parameter(result):
    r = result
    assert isinstance(r, tbmcal.FitResult)
    assert list(r.parameters) == NAMES
    for name, e in r.parameters.items():
        assert isinstance(e, tbmcal.Estimate)
        assert e.bounds == (5.0e5, 2.0e7)
        assert e.bounds[0] <= e.value <= e.bounds[1]
        assert isinstance(e.at_bound, bool) and isinstance(e.determined, bool)
        assert e.interval is not None and e.interval[0] <= e.value <= e.interval[1], name
        assert e.scale == "log" and not e.fixed
    assert r.values == {n: e.value for n, e in r.parameters.items()}
    assert r.objective_after <= r.objective_before
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.objective_after = 0.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.parameters["k1"].value = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        r.parameters["k1"] = r.parameters["k2"]  # type: ignore[index]


def test_the_result_is_what_the_run_directory_holds(result):
    r = result
    assert r.run_dir is not None and all((r.run_dir / f).is_file() for f in RUN_FILES)
    fit_json = json.loads((r.run_dir / "fit.json").read_text())
    assert tuple(fit_json) == FIT_KEYS
    assert r.summary == fit_json | {"errors": r.summary["errors"]}  # (errors: JSON floats)
    for name, e in r.parameters.items():
        p = fit_json["parameters"][name]
        assert (e.value, list(e.bounds)) == (p["value"], p["bounds"])
        assert (e.at_bound, e.determined) == (p["at_bound"], p["determined"])
        assert list(e.interval) == p["interval_95"] and e.std == p["std"]
    assert (r.objective_before, r.objective_after) == (
        fit_json["objective_before"],
        fit_json["objective_after"],
    )
    assert list(r.errors.columns) == list(ERRORS_COLUMNS)
    pd.testing.assert_frame_equal(r.errors, pd.read_csv(r.run_dir / "errors.csv"), rtol=1e-5)
    header = (r.run_dir / "history.csv").read_text().splitlines()[0].split(",")
    assert header == history_columns(NAMES, NAMES)


def test_the_optimize_result_is_kept_with_its_parameters_filled(result):
    opt = result.optimize
    assert isinstance(opt, OptimizeResult)
    assert dict(opt.parameters) == pytest.approx(result.values, rel=1e-12)
    assert opt.fun == pytest.approx(result.objective_after, rel=1e-9)
    assert opt.nfev == result.summary["nfev"]


def test_resume_on_a_finished_fit_returns_it_as_on_disk(result):
    again = tbmcal.fit(CONFIG, out=result.run_dir, resume=True, progress=False)
    assert again.note.startswith("nothing to resume") and again.optimize is None
    assert again.parameters == result.parameters and again.run_dir == result.run_dir


def test_config_from_dict_with_an_optimizer_instance_and_write_false(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # reports/<name>/ would be made here
    data = yaml.safe_load(CONFIG.read_text())
    cfg = tbmcal.Config.from_dict(data, base_dir=ROOT)  # the log's path is relative to ROOT
    opt = tbmcal.optimizers.HookeJeeves(max_evals=30)
    r = tbmcal.fit(cfg, optimizer=opt, out=tmp_path / "ignored", write=False, progress=False)
    assert r.run_dir is None
    assert list(tmp_path.iterdir()) == []  # nothing written, out ignored
    assert r.summary["optimizer"]["name"] == "hooke-jeeves"
    assert r.optimize is not None and r.optimize.optimizer == "hooke-jeeves"
    assert 0 < r.optimize.nfev <= 30
    assert list(r.parameters) == NAMES and r.objective_after <= r.objective_before


def test_an_optimizer_instance_takes_the_overrides_and_gives_its_seed():
    opt = tbmcal.optimizers.HookeJeeves(max_evals=30, seed=5)
    r = tbmcal.fit(CONFIG, optimizer=opt, max_evals=6, write=False, progress=False)
    assert r.summary["optimizer"]["max_evals"] == 6 and r.optimize.nfev <= 6
    assert r.summary["seed"] == 5  # the optimizer's seed stands for the config's (1)
    r = tbmcal.fit(CONFIG, optimizer=opt, max_evals=6, seed=2, write=False, progress=False)
    assert r.summary["seed"] == 2  # an explicit seed wins


def test_resume_needs_a_run_directory():
    with pytest.raises(ValueError, match="write=True"):
        tbmcal.fit(CONFIG, resume=True, write=False)


def test_import_tbmcal_is_light_and_exports_the_api():
    code = (
        "import sys, tbmcal\n"
        "assert 'numba' not in sys.modules and 'matplotlib' not in sys.modules\n"
        "import tbmcal.calibration.optimizers as o\n"
        "assert tbmcal.optimizers is o\n"
        "from tbmcal.app.sweep import sweep_csv\n"
        "assert callable(tbmcal.sweep) and tbmcal.sweep.__module__ == 'tbmcal.app.sweep'\n"
        "assert tbmcal.Config is tbmcal.config.Config\n"
        "assert {'fit', 'FitResult', 'Estimate', 'sweep', 'optimizers'} <= set(tbmcal.__all__)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
