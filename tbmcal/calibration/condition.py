"""One operating condition of an objective, as data, made from a log or published values.

A leaf of the objectives: the objectives and the metric modules import it, it imports
neither (only how the two sides are compared, :mod:`tbmcal.calibration.comparison`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ConfigError
from ..model import Model
from ..model.values import ModelFamily
from ..simulation import Solver
from .comparison import Comparison, LogComparison, Window

if TYPE_CHECKING:
    from .._spec import Segment
    from ..data.measurement import Measurement
    from .targets import Targets


@dataclass
class Condition:
    """One operating condition (one measurement and its excitation), as data.

    ``family`` gives the model for calibrated values (:meth:`make_model`); ``comparison``
    turns the solver's outputs (n_out, n_steps) into the compared signals (n_sensors, n) at
    ``fs`` Hz (:meth:`to_signals`: resampled to the log's rate, filtered, cut to the segment;
    a :class:`~.comparison.Window` for published values); ``measured`` holds the measured
    signals (or None for published values) and ``measured_features`` (n_sensors,
    n_features); ``time`` the compared window (s).
    """

    label: str
    solver: Solver
    family: ModelFamily
    sensors: list[str]
    comparison: Comparison | Window
    fs: float
    measured: np.ndarray | None
    measured_features: np.ndarray
    time: np.ndarray | None = None  # (n,) s, the compared window

    def make_model(self, values: Mapping[str, float]) -> tuple[Model, float | dict[str, float]]:
        """The model for calibrated ``values`` and what the solver scales the loads by."""
        return self.family.model_for(values)

    def to_signals(self, y: np.ndarray) -> np.ndarray:
        """The compared signals of the simulated sensor outputs ``y`` (n_sensors, n_steps)."""
        return self.comparison.apply(y)

    @classmethod
    def from_log(
        cls,
        label: str,
        solver: Solver,
        family: ModelFamily,
        sensors: list[str],
        measured: np.ndarray,
        measurement: Measurement,
        targets: Targets,
    ) -> Condition:
        """A condition compared with a log: the compared sensors' ``measured`` signals (SI, on
        the measurement's simulation window at its rate) and the simulated ones through the
        same filter and segment (:class:`~.comparison.LogComparison`), resampled once per
        evaluation (DataError, key model.dt, when the simulation is shorter than the
        window)."""
        log = LogComparison(measurement)
        y = log.measured(measured)
        # resampling to the log's rate, the window, the filter and the segment: built once,
        # applied per evaluation
        comparison = log.simulated(solver.t.size, 1.0 / solver.model.dt)
        return cls(label, solver, family, sensors, comparison, log.fs, y,
                   targets.features(y, log.fs), log.time)  # fmt: skip

    @classmethod
    def from_published(
        cls,
        label: str,
        solver: Solver,
        family: ModelFamily,
        sensors: list[str],
        published: Mapping[str, float],
        segment: Segment,
    ) -> Condition:
        """A condition compared with published values (sensor -> value, SI; NaN where only a
        ratio or mode names the sensor) on the simulation's ``segment`` (s from its start);
        ConfigError (key targets.segment) when the segment leaves fewer than 2 samples."""
        dt, t = solver.model.dt, solver.t
        start, dur = segment.start_s, segment.duration_s
        i0 = int(round(start / dt))
        i1 = t.size if dur is None else min(t.size, i0 + int(round(dur / dt)) + 1)
        if i1 - i0 < 2:
            raise ConfigError(
                f"targets.segment {start:g} s (+{dur}) leaves no samples of the "
                f"{t[-1]:.6g} s simulation",
                key="targets.segment",
            )
        meas = np.array([[published.get(n, np.nan)] for n in sensors]).reshape(len(sensors), 1)
        return cls(label, solver, family, sensors, Window(i0, i1), 1.0 / dt, None, meas,
                   t[i0:i1])  # fmt: skip
