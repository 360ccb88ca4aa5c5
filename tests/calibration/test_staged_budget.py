"""max_evals bounds the staged strategy's whole search: its stand-ins' evaluations and the
target's together; each stand-in at most smooth_evals; every count reported."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.optimizers import GlobalRefine
from tbmcal.calibration.optimizers.base import FunctionProblem
from tbmcal.calibration.optimizers.staged import TARGET_SHARE, Staged, stand_in_budget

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
def test_max_evals_bounds_every_stage(budget):
    target, smooth = _problems()
    r = Staged(GlobalRefine(max_evals=budget, smooth_evals=300), smooth).minimize(target, seed=1)
    spent = {name: p.count for name, p in smooth.items()}
    assert r.info["smooth_nfev"] == spent  # what each stand-in really evaluated
    assert r.nfev == target.count
    assert r.info["nfev_total"] == target.count + sum(spent.values()) <= budget
    assert all(n <= 300 for n in spent.values())
    assert sum(spent.values()) <= budget - int(budget * TARGET_SHARE)


def test_a_large_budget_leaves_each_stand_in_its_smooth_evals():
    assert stand_in_budget(8000, 3000, 0, 2) == 3000
    assert stand_in_budget(8000, 3000, 1890, 1) == 3000
    assert stand_in_budget(2000, 3000, 0, 2) == 750  # 3/4 of 2000, shared
    assert stand_in_budget(2000, 3000, 400, 1) == 1100  # what the first left passes on
    assert stand_in_budget(8, 3000, 0, 2) == 3  # 6 of 8 shared, 2 for the target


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
    assert fit["nfev_total"] == fit["nfev"] + sum(stand_ins.values()) <= 20
    line = capsys.readouterr().out.splitlines()[0]
    parts = ", ".join(f"{k} {v}" for k, v in stand_ins.items())
    assert f"in {fit['nfev_total']} evaluations ({parts}, target {fit['nfev']})" in line


def test_without_a_given_budget_the_stand_ins_keep_their_smooth_evals():
    """No max_evals anywhere: the default 2000 for the target plus smooth_evals per stand-in
    (the search as before max_evals bounded the stages); a given max_evals bounds them all."""
    import yaml
    from _helpers import CONFIGS

    from tbmcal.app.fit_problem import build_problem, staged
    from tbmcal.config.schema import Config

    data = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    data["measurement"]["file"] = str(CONFIGS.parent / data["measurement"]["file"])
    del data["calibrate"]["optimizer"]
    problem = build_problem(Config(data, str(CONFIGS / "x.yaml"), "x"))
    default = staged(problem, GlobalRefine(), budget_given=False)
    assert isinstance(default, Staged) and default.max_evals == 2000 + 2 * 3000
    assert staged(problem, GlobalRefine(max_evals=500), budget_given=True).max_evals == 500
