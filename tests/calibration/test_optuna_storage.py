"""optuna: persistent studies (SQLite, journal file), resume counts finished trials."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration.optimizers import FunctionProblem, OptunaSearch, get_optimizer
from tbmcal.exceptions import ConfigError


def bowl(x):
    return float(np.sum((x - 0.3) ** 2))


@pytest.mark.parametrize("kind", [pytest.param("sqlite", marks=pytest.mark.slow), "journal"])
def test_resume_from_storage(tmp_path, kind):
    url = f"sqlite:///{tmp_path}/s/study.db" if kind == "sqlite" else f"journal:{tmp_path}/j.log"
    opt = get_optimizer({"name": "optuna", "storage": url, "n_trials": 30, "batch_size": 5})
    p1 = FunctionProblem(bowl, 2)
    first = opt.minimize(p1, seed=1, max_evals=12)
    assert first.nfev == 12 and p1.calls == 12
    p2 = FunctionProblem(bowl, 2)
    second = opt.minimize(p2, seed=1)
    assert p2.calls == 30 - 12  # finished trials count toward max_evals
    assert second.nfev == 30
    assert second.info["resumed_trials"] == 12
    assert second.fun <= first.fun  # the best covers the earlier trials
    p3 = FunctionProblem(bowl, 2)
    third = opt.minimize(p3, seed=1)
    assert p3.calls == 0 and third.fun == second.fun


def test_first_trial_is_x0_and_failures_are_fail_trials(tmp_path):
    import optuna

    url = f"sqlite:///{tmp_path}/study.db"
    p = FunctionProblem(lambda x: np.inf if x[0] > 0.5 else bowl(x), 2)
    res = OptunaSearch(storage=url, max_evals=20, batch_size=4).minimize(
        p, x0=np.array([0.1, 0.2]), seed=0
    )
    study = optuna.load_study(study_name="tbmcal", storage=url)
    trials = study.get_trials()
    assert trials[0].params == {"x0": 0.1, "x1": 0.2}
    states = {t.state for t in trials}
    assert optuna.trial.TrialState.FAIL in states
    assert np.isfinite(res.fun) and res.nfev == 20


def test_sampler_names_and_errors():
    for name in ["tpe", "random", "qmc", "nsgaii"]:
        res = get_optimizer({"name": "optuna", "sampler": name, "n_trials": 8}).minimize(
            FunctionProblem(bowl, 2), seed=2
        )
        assert res.nfev == 8
    with pytest.raises(ConfigError, match="sampler.*did you mean 'tpe'"):
        get_optimizer({"name": "optuna", "sampler": "tpee"})
