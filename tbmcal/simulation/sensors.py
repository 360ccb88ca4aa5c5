"""Sensor outputs: acceleration (or velocity, displacement) along a DOF or a gauge."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.model import Model
from .excitation import Load, base_influence

QUANTITIES = ("acceleration", "velocity", "displacement")
KIND = {"acceleration": 0, "velocity": 1, "displacement": 2}


#: SI unit per quantity: (translation, rotation)
SI_UNITS = {
    "acceleration": ("m/s2", "rad/s2"),
    "velocity": ("m/s", "rad/s"),
    "displacement": ("m", "rad"),
}


@dataclass(frozen=True)
class Sensor:
    """A sensor reading Σ coefficient × DOF (m/s², m/s or m).

    With base excitation the model's DOFs are relative to the support; an acceleration sensor
    reports the absolute acceleration (relative + base) unless ``relative``. Velocity and
    displacement are always relative to the support.
    """

    name: str
    gauge: Mapping[str, float]
    quantity: str = "acceleration"
    relative: bool = False

    @property
    def unit(self) -> str:
        """SI unit of the reading: m/s2, m/s or m; rad/s2, rad/s or rad when every DOF of the
        gauge is a rotation (``.rx``, ``.ry``, ``.rz``)."""
        rot = bool(self.gauge) and all(str(d).endswith((".rx", ".ry", ".rz")) for d in self.gauge)
        return SI_UNITS[self.quantity][rot]


def output_matrices(
    model: Model, sensors: Sequence[Sensor], loads: Sequence[Load]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S (n_out, n_dofs), kind (n_out,) and feedthrough D (n_out, n_loads) for the kernels."""
    S = np.array([model.gauge_vector(s.gauge) for s in sensors]).reshape(len(sensors), -1)
    kind = np.array([KIND[s.quantity] for s in sensors], dtype=np.int64)
    D = np.zeros((len(sensors), len(loads)))
    for l, ld in enumerate(loads):
        if ld.is_base:
            r = base_influence(model, ld.base)
            for i, s in enumerate(sensors):
                if s.quantity == "acceleration" and not s.relative:
                    D[i, l] = S[i] @ r
    return S, kind, D
