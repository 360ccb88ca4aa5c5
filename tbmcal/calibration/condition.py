"""One operating condition of an objective, as data: a leaf of the calibration package (the
objectives and the metric modules import it; it imports neither)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..model.values import ModelFamily
from ..simulation import Solver
from .comparison import Comparison, Window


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
