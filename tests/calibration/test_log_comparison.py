"""Both sides of a log compared the same way: LogComparison filters and cuts the measured
signals exactly as the Comparison it builds treats simulated ones, and the fit's conditions
and the model metrics' measured I/O are made from it."""

from __future__ import annotations

import numpy as np
from _helpers import CONFIGS

from tbmcal.app.fit_problem import build_problem
from tbmcal.app.model_metrics import measured_io
from tbmcal.calibration.comparison import LogComparison
from tbmcal.config import load_config


def _problem():
    return build_problem(load_config(CONFIGS / "synthetic_recovery.yaml"))


def test_a_simulated_signal_equal_to_the_log_compares_equal():
    problem = _problem()
    m = problem.scenarios[0].measurement
    log = LogComparison(m)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, log.n_sim))  # log-rate signals on the simulation window
    same_rate = log.simulated(log.n_sim, log.fs)  # a simulation on the log's own grid
    np.testing.assert_allclose(same_rate.apply(x), log.measured(x), rtol=1e-12, atol=1e-12)
    assert log.measured(x).shape == (2, log.segment.stop - log.segment.start)
    assert log.time.shape == (log.segment.stop - log.segment.start,)


def test_the_conditions_and_the_measured_io_use_the_same_sides():
    problem = _problem()
    sc, c = problem.scenarios[0], problem.objective.conditions[0]
    log = LogComparison(sc.measurement)
    names, y = sc.measured_sensors()
    np.testing.assert_array_equal(c.measured, log.measured(y))
    np.testing.assert_array_equal(c.time, log.time)
    io = measured_io(sc)
    np.testing.assert_array_equal(io.y, c.measured)
    assert [s.name for s in io.sensors] == names and io.band_hz == log.band_hz()
