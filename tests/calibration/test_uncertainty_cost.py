"""auto's choice between laplace and mcmc by a deterministic cost model: the predicted cost
grows with what an evaluation computes; mcmc only within 10 s plus 10 % of the fit."""

from __future__ import annotations

import pytest

from tbmcal.calibration import uncertainty as uq

SMALL = uq.ConditionShape(steps=5001, dofs=2, sensors=2)


def test_the_cost_grows_with_what_an_evaluation_computes():
    base = uq.evaluation_cost_s([SMALL])
    grown = [
        uq.ConditionShape(steps=10001, dofs=2, sensors=2),
        uq.ConditionShape(steps=5001, dofs=20, sensors=2),
        uq.ConditionShape(steps=5001, dofs=2, sensors=9),
        uq.ConditionShape(steps=5001, dofs=2, sensors=2, nonlinear=4),
        uq.ConditionShape(steps=5001, dofs=2, sensors=2, resampled=True),
    ]
    for shape in grown:
        assert uq.evaluation_cost_s([shape]) > base, shape
    assert uq.evaluation_cost_s([SMALL, SMALL]) == pytest.approx(2 * base)
    # a model metric runs no time integration: its steps cost nothing
    frf = uq.ConditionShape(steps=10**6, dofs=2, sensors=2, simulated=False)
    assert uq.evaluation_cost_s([frf]) < base


def test_mcmc_cost_is_walkers_times_steps_evaluations():
    one = uq.evaluation_cost_s([SMALL])
    assert uq.mcmc_cost_s([SMALL], 16, 1000) == pytest.approx(16000 * one)


def test_the_budget_is_10_s_plus_10_percent_of_the_fit():
    one = uq.evaluation_cost_s([SMALL])
    assert uq.interval_budget_s([SMALL], 0) == pytest.approx(uq.INTERVAL_BASE_S)
    assert uq.interval_budget_s([SMALL], 5000) == pytest.approx(10.0 + 0.1 * 5000 * one)


def test_the_two_mass_case_of_issue_22_is_laplace_at_the_defaults():
    """two_mass (2 DOFs, 5001 steps) after a 2000-evaluation fit: 16 walkers x 1000 steps took
    67 s, over 10 s + 10 % of the fit; the model must say so (it said 0.16 budgets)."""
    assert uq.mcmc_cost_s([SMALL], 16, 1000) > uq.interval_budget_s([SMALL], 2000)
    # a short chain fits the budget
    assert uq.mcmc_cost_s([SMALL], 16, 50) < uq.interval_budget_s([SMALL], 2000)
