"""What the multi-start searches record of each run: its own end point (the rival check of
calibration.basins reads them), and the staged strategy's candidates spread over the basins of
the parameters a stand-in depends on."""

from __future__ import annotations

import numpy as np

from tbmcal.calibration.optimizers import GlobalRefine
from tbmcal.calibration.optimizers.base import FunctionProblem, Tracker
from tbmcal.calibration.optimizers.hooke_jeeves import HookeJeeves
from tbmcal.calibration.optimizers.least_squares import LeastSquares
from tbmcal.calibration.optimizers.staged import Staged


def _two_wells(X):
    """Residuals of two wells in x0 (0.2: depth 0, 0.8: the floor 0.1 higher), one in x1."""
    X = np.atleast_2d(X)
    a = np.minimum((X[:, 0] - 0.2) ** 2, (X[:, 0] - 0.8) ** 2 + 0.01)
    return np.stack([np.sqrt(a), X[:, 1] - 0.5], axis=1)


def test_a_run_on_a_shared_tracker_reports_its_own_end_point():
    problem = FunctionProblem(None, 2, residuals=_two_wells, vectorized=True)
    for opt in (HookeJeeves(step=0.05), LeastSquares()):
        tr = Tracker(problem, 2000)
        tr.evaluate(np.array([[0.2, 0.5]]))  # the global best, evaluated first
        r = opt.run(tr, np.array([0.85, 0.4]))  # a start in the other well
        assert abs(r.x[0] - 0.8) < 0.02 and r.fun > 0.009, (opt.name, r.x, r.fun)
        assert tr.best_f == 0.0  # the tracker still knows the best of all


def test_auto_phases_record_distinct_basins():
    problem = FunctionProblem(None, 2, residuals=_two_wells, vectorized=True)
    r = GlobalRefine(max_evals=600, n_starts=4).minimize(problem, seed=2)
    ends = {round(p["x"][0], 1) for p in r.info["phases"] if p["phase"].startswith("hooke")
            and "x" in p}  # fmt: skip
    assert abs(r.x[0] - 0.2) < 1e-3
    assert {0.2, 0.8} <= ends, r.info["phases"]


def test_staged_candidates_ignore_what_the_stand_in_does_not_depend_on():
    """The stand-in depends on x0 only (two basins); x1 (a damping ratio, say) is flat: the
    candidates are not three copies of one basin at several x1, and take the start's x1."""

    def smooth_res(X):
        X = np.atleast_2d(X)
        return np.sqrt(np.minimum((X[:, :1] - 0.2) ** 2, (X[:, :1] - 0.8) ** 2 + 1e-4))

    target = FunctionProblem(None, 2, residuals=_two_wells, vectorized=True)
    smooth = {"modal": FunctionProblem(None, 2, residuals=smooth_res, vectorized=True)}
    x0 = np.array([0.5, 0.3])
    r = Staged(GlobalRefine(max_evals=300, smooth_evals=600), smooth, n_candidates=3).minimize(
        target, x0=x0, seed=1
    )
    cands = next(p for p in r.info["phases"] if p["phase"] == "candidates")["candidates"]
    xs = np.array([c["x"] for c in cands])
    assert np.allclose(xs[:, 1], x0[1])  # the flat parameter keeps the start's value
    assert np.any(np.abs(xs[:, 0] - 0.2) < 0.05) and np.any(np.abs(xs[:, 0] - 0.8) < 0.05), xs
