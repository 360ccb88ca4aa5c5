"""The benchmarks run against the package as it is and their correctness figures hold.

Each script runs in a subprocess in its quickest mode; the test checks that it finishes, that
its JSON carries the figures README quotes, and the figures that are not timings (agreement
with the baselines, the converged template's accuracy, the recovered parameters). Timings are
not asserted: the benchmarks compare ratios on a shared machine.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = pytest.mark.bench  # `pytest -m bench` (CI runs it; the default tier does not)


def _run(script: str, *args: str) -> dict:
    cmd = [sys.executable, os.path.join(ROOT, "benchmarks", script), "--json", *args]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{script} failed:\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout)


def _positive(d: dict, *keys: str) -> None:
    for k in keys:
        assert isinstance(d[k], float) and math.isfinite(d[k]) and d[k] > 0, (k, d[k])


def test_bench_core():
    d = _run("bench_core.py", "--repeat", "5")
    _positive(d, "tbmcal_linear_ms", "numpy_loop_ms", "scipy_lsim_ms", "template_converged_ms",
              "template_converged_newmark_ms", "template_nonlinear_converged_ms")  # fmt: skip
    assert d["max_rel_diff_numpy"] < 1e-9 and d["template_max_rel_diff_numpy"] < 1e-9
    assert d["batch_all_ok"] and d["max_rel_diff_batch_vs_single"] < 1e-12
    assert d["template_converged_integrator"] == "exact"
    # converged: every sensor RMS within 3 % of dt/8 (Newmark at the same step is not)
    assert d["template_converged_rms_err_pct"] < 3.0
    assert d["template_nonlinear_converged_rms_err_pct"] < 3.0
    assert d["template_converged_newmark_rms_err_pct"] > 3.0


def test_bench_fit_quick():
    d = _run("bench_fit.py", "--quick")
    for name, r in d["results"].items():
        assert r["tbmcal"]["status"] == "ok", name
        assert r["tbmcal"]["evaluations"] > 0 and r["baseline"]["evaluations"] > 0, name
        tb = r["tbmcal"]  # every stage counted, max_evals bounding them all
        assert tb["nfev_total"] == tb["nfev"] + sum(tb["nfev_stand_ins"].values()), name
        # the baseline's objective is tbmcal's (up to Newmark against the exact integrator)
        check = r["objective_check"]
        assert abs(check["baseline_at_x0"] / check["tbmcal_at_x0"] - 1) < 0.02, (name, check)
    assert d["clock_drift"]["variants"]["drifting"]["max_rel_objective_diff"] < 1e-9
    for c in d["identification"]["chain"]:
        assert c["verdict"] == "good" and c["worst_error_pct"] < 5.0, c
    assert d["uncertainty"]["mcmc"]["evaluations"] > 0


def test_bench_batch_quick():
    d = _run("bench_batch.py", "--quick")
    assert d["same_results_all_modes"]  # one worker, two, Dask: the same calibrations
    for mode, r in d["runs"].items():
        assert r["ok"] == r["logs"] == d["logs"] and not r["failed"], (mode, r)


def test_bench_data():
    d = _run("bench_data.py", "--runs", "1")
    assert d["rows"] > 0 and d["max_abs_difference_vs_baseline"] < 1e-9
    _positive(d, "csv_read_s", "preprocess_s", "baseline_read_s")


def test_bench_uncertainty_small():
    d = _run("bench_uncertainty.py", "--steps", "40", "--budget-s", "10")
    assert d["mcmc"]["evaluations"] > 0 and d["laplace_s"] > 0


def test_bench_field_quick():
    d = _run("bench_field.py", "--quick")
    assert d["status"] == "ok" and d["nfev"] > 0, d
    assert d["phases"] and all(p["evaluations"] > 0 for p in d["phases"]), d["phases"]
    assert {"identify", "fit", "report"} <= set(d["steps_s"]), d["steps_s"]
    assert "report.html" in d["report_files"] and d["identified_modes_hz"], d
    assert set(d["parameters"]) == {"k_adl1", "k_hdl1", "k_al1l2", "k_vdl1"}
