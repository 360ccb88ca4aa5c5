"""Layer 4: excitation assembly, the Newmark driver, sensor outputs, batch evaluation."""

from .excitation import Load, base_influence, load_matrix, load_series, sine_load, time_grid
from .newmark_args import stability_limit
from .sensors import QUANTITIES, Sensor
from .solver import SimulationResult, Solver, check_time_step

__all__ = [
    "QUANTITIES",
    "Load",
    "Sensor",
    "SimulationResult",
    "Solver",
    "base_influence",
    "check_time_step",
    "load_matrix",
    "load_series",
    "sine_load",
    "stability_limit",
    "time_grid",
]
