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
