"""A fit's auto intervals: mcmc only when the cost model's prediction fits the budget (10 s plus
10 % of the fit), laplace with the reason and the figures otherwise."""

from __future__ import annotations

import pytest
import yaml
from _helpers import CONFIGS

from tbmcal.app.fitting import fit
from tbmcal.config.schema import Config


def _at_a_bound(tmp_path, uncertainty: dict) -> Config:
    """synthetic_recovery with k1's upper bound below its truth (4e6) and a short Hooke-Jeeves
    search (the fit is not the subject): parameters end at or near a bound, so auto considers
    mcmc."""
    path = CONFIGS / "synthetic_recovery.yaml"
    data = yaml.safe_load(path.read_text())
    data["measurement"]["file"] = str(CONFIGS.parent / data["measurement"]["file"])
    data["calibrate"]["parameters"]["k1"]["bounds"] = [5.0e5, 1.0e6]
    data["calibrate"]["optimizer"] = {"name": "hooke-jeeves", "max_evals": 30}
    data["calibrate"]["uncertainty"] = uncertainty
    return Config(data, str(tmp_path / "c.yaml"), "x")


@pytest.mark.parametrize(
    ("uncertainty", "method"),
    [({"method": "auto"}, "laplace"),  # 16 x 1000 steps: over the budget
     ({"method": "auto", "n_walkers": 8, "n_steps": 10}, "mcmc")],  # within it
)  # fmt: skip
def test_auto_samples_only_within_the_budget(tmp_path, uncertainty, method):
    r = fit(_at_a_bound(tmp_path, uncertainty), out=tmp_path / "run", progress=False, seed=1)
    u = r.summary["uncertainty"]
    cost = u["mcmc_cost"]
    assert u["method"] == method, u["reason"]
    assert "is at or near a bound" in u["reason"]
    assert (cost["predicted_s"] <= cost["budget_s"]) == (method == "mcmc")
    assert cost["walkers"] == uncertainty.get("n_walkers", 16)
    assert cost["steps"] == uncertainty.get("n_steps", 1000)
    if method == "laplace":
        assert "over the" in u["reason"] and f"{cost['budget_s']:.3g} s budget" in u["reason"]
