"""The post-fit pipeline simulates the best point once: a fit costs its search, the Jacobian's
points and two simulations (the config's values and the best point, one batch)."""

from __future__ import annotations

import warnings

import pandas as pd
from _helpers import CONFIGS

from tbmcal.app import fit_post
from tbmcal.app.fitting import fit
from tbmcal.exceptions import FitWarning
from tbmcal.simulation.solver import Solver


def test_a_hooke_jeeves_fit_simulates_search_jacobian_and_two(tmp_path, monkeypatch):
    simulated = [0]
    jacobian_points = [0]
    run_batch = Solver.run_batch

    def counting_run_batch(self, models, **kw):
        simulated[0] += len(models)
        return run_batch(self, models, **kw)

    jacobian = fit_post.jacobian

    def counting_jacobian(residuals_batch, x, *args, **kw):
        def counted(X):
            jacobian_points[0] += len(X)
            return residuals_batch(X)

        return jacobian(counted, x, *args, **kw)

    monkeypatch.setattr(Solver, "run_batch", counting_run_batch)
    monkeypatch.setattr(fit_post, "jacobian", counting_jacobian)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)  # a 6-evaluation fit: its verdict warns
        r = fit(CONFIGS / "synthetic_recovery.yaml", out=tmp_path / "run", max_evals=6,
                optimizer="hooke-jeeves", seed=1, progress=False)  # fmt: skip
    assert r.summary["nfev"] == 6
    dim = len(r.summary["parameters"])
    assert jacobian_points[0] == 2 * dim  # central differences, one batch
    assert simulated[0] <= 6 + jacobian_points[0] + 2, simulated[0]
    # what the outputs write is that one simulation: signals.csv has the best point's signals
    signals = pd.read_csv(tmp_path / "run" / "signals.csv")
    after = [c for c in signals.columns if c.endswith(".after")]
    assert after and signals[after].notna().all().all()
    assert r.summary["verdict"]["noise_floor"] is not None  # the floor from those residuals
