"""The staged strategy's budgets: max_evals bounds the target's evaluations, each stand-in
spends at most smooth_evals and at most 10 × max_evals; every count is reported."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.optimizers import GlobalRefine
from tbmcal.calibration.optimizers.base import FunctionProblem
from tbmcal.calibration.optimizers.staged import STAND_IN_FACTOR, Staged, stand_in_budget

TRUTH = np.array([0.3, 0.7])


class _Counted(FunctionProblem):
    def __init__(self, residuals):
        super().__init__(None, 2, residuals=residuals, vectorized=True)
        self.count = 0

    def evaluate_batch(self, X):
        self.count += len(np.atleast_2d(X))
        return super().evaluate_batch(X)


def _problems():
    target = _Counted(lambda X: np.hstack([np.sin(30 * (X - TRUTH)), X - TRUTH]))
    smooth = {name: _Counted(lambda X, c=c: X - c)
              for name, c in (("frf", TRUTH + 0.01), ("modal", TRUTH - 0.01))}  # fmt: skip
    return target, smooth


@pytest.mark.parametrize("budget", [8, 20, 150, 1000])
def test_every_stage_is_bounded_and_counted(budget):
    target, smooth = _problems()
    r = Staged(GlobalRefine(max_evals=budget, smooth_evals=300), smooth).minimize(target, seed=1)
    spent = {name: p.count for name, p in smooth.items()}
    assert r.info["smooth_nfev"] == spent  # what each stand-in really evaluated
    assert r.nfev == target.count <= budget
    assert r.info["nfev_total"] == target.count + sum(spent.values())
    assert all(0 < n <= min(300, STAND_IN_FACTOR * budget) for n in spent.values())


def test_a_stand_in_budget_is_smooth_evals_at_most_ten_times_max_evals():
    assert stand_in_budget(2000, 3000) == 3000
    assert stand_in_budget(300, 3000) == 3000  # the shipped configs' budgets keep 3000
    assert stand_in_budget(20, 3000) == 200  # a tiny fit stays tiny
    assert stand_in_budget(1, 5) == 5


def test_fit_json_and_summary_count_every_stage(tmp_path, capsys):
    import json

    from _helpers import CONFIGS

    from tbmcal.cli import main

    out = tmp_path / "run"
    args = ["fit", str(CONFIGS / "synthetic_recovery.yaml"), "--out", str(out), "--max-evals",
            "20", "--seed", "1"]  # fmt: skip
    assert main(args) == 0
    fit = json.loads((out / "fit.json").read_text())
    stand_ins = fit["nfev_stand_ins"]
    assert set(stand_ins) == {"frf", "modal"} and all(n > 0 for n in stand_ins.values())
    assert fit["nfev"] <= 20 and all(n <= 200 for n in stand_ins.values())
    assert fit["nfev_total"] == fit["nfev"] + sum(stand_ins.values())
    line = capsys.readouterr().out.splitlines()[0]
    parts = ", ".join(f"{k} {v}" for k, v in stand_ins.items())
    assert f"in {fit['nfev_total']} evaluations ({parts}, target {fit['nfev']})" in line
    # history.csv: one row per evaluation of every stage, each with its stage
    from tbmcal.calibration.evaluations import load_history
    from tbmcal.rundir_schema import stage_group

    hist = load_history(out / "history.csv")
    assert len(hist) == fit["nfev_total"]
    assert hist["index"].tolist() == list(range(len(hist)))
    groups = hist["stage"].map(stage_group).value_counts().to_dict()
    assert groups == {**stand_ins, "target": fit["nfev"]}
    assert {"frf:screen", "modal:screen", "candidates"} <= set(hist["stage"])


def test_a_resumed_staged_log_hands_the_stand_ins_rows_back(tmp_path):
    """The stand-ins' rows in history.csv come back to their logs on resume: a replay evaluates
    and writes nothing again, and the target's cache holds only the target's rows."""
    from tbmcal.calibration.evaluations import Evaluations, load_history
    from tbmcal.calibration.space import ParameterSpace

    space = ParameterSpace.from_config({"a": {"bounds": [0.0, 1.0]}, "b": {"bounds": [0.0, 1.0]}})
    calls = {"target": 0, "frf": 0}

    def fn(name, shift):
        def batch(values):
            calls[name] += len(values)
            X = np.array([[v["a"], v["b"]] for v in values])
            R = np.hstack([np.sin(30 * (X - TRUTH)), X - TRUTH]) if name == "target" else X - shift
            return (R**2).sum(axis=1), R

        return batch

    def run(resume):
        path = tmp_path / "history.csv"
        target = Evaluations(space, fn("target", 0), path=path, resume=resume, residuals=True)
        frf = Evaluations(space, fn("frf", TRUTH + 0.01), residuals=True)
        frf.attach(target, "frf")
        r = Staged(GlobalRefine(max_evals=20, smooth_evals=100), {"frf": frf}).minimize(
            target, seed=4
        )
        return r, target, frf

    first, target, frf = run(False)
    hist = load_history(tmp_path / "history.csv")
    assert len(hist) == first.info["nfev_total"] == target.count + frf.count
    assert set(hist["stage"].str.startswith("frf:")) == {True, False}
    n_calls = dict(calls)
    again, target2, frf2 = run(True)
    assert calls == n_calls  # nothing evaluated again
    assert len(load_history(tmp_path / "history.csv")) == len(hist)  # nor written twice
    assert frf2.n_loaded == frf.count and target2.n_loaded == target.count
    np.testing.assert_allclose(again.x, first.x)


def test_history_without_a_stage_column_resumes_as_the_targets(tmp_path):
    """A history.csv written before the stage column reads back (its rows: the target's)."""
    from tbmcal.calibration.evaluations import Evaluations, load_history
    from tbmcal.calibration.space import ParameterSpace

    space = ParameterSpace.from_config({"a": {"bounds": [0.0, 1.0]}})
    path = tmp_path / "history.csv"
    log = Evaluations(space, lambda v: [x["a"] ** 2 for x in v], path=path)
    log.evaluate_batch(np.array([[0.2], [0.6]]))
    rows = path.read_text().splitlines()
    old = [",".join(r.split(",")[:2] + r.split(",")[3:]) for r in rows]  # drop `stage`
    path.write_text("\n".join(old) + "\n")
    back = Evaluations(space, lambda v: [x["a"] ** 2 for x in v], path=path, resume=True)
    assert back.count == 2 and back.lookup([0.6]) == pytest.approx(0.36)
    assert load_history(path)["stage"].isna().all()
