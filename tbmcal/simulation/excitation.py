"""Excitation assembly: load entries (forces on DOFs or gauges, base accelerations) → B, p(t).

Each entry is one column of the load matrix B (n_dofs × n_loads) with its time series p_l(t):
a force (N, or N·m on a rotation) along a gauge has the column gᵀ; a base (support)
acceleration a_g (m/s²) along a direction has the column −M r (r = 1 on every translational DOF
in that direction), so the model's DOFs are then relative to the moving support.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.model import TRANSLATIONS, Model


@dataclass(frozen=True)
class Load:
    """One load column: a force on a gauge, or a base acceleration along a direction.

    ``times`` (s) and ``values`` (N, N·m or m/s²) are the series as given; it is interpolated
    linearly onto the model's time grid (and is zero outside its span only when
    ``pad_zero``; otherwise a model grid outside it is an error raised by the caller).
    ``scaled`` loads are multiplied by the calibratable ``load_scale``. ``level`` (name,
    value): the series is generated at ``value`` of the calibratable level ``name`` (an
    actuator's peak force); a calibration setting ``name`` multiplies it by its value / value.
    """

    label: str
    times: np.ndarray
    values: np.ndarray
    gauge: Mapping[str, float] | None = None
    base: str | None = None
    scaled: bool = True
    level: tuple[str, float] | None = None

    @property
    def is_base(self) -> bool:
        return self.base is not None


def base_influence(model: Model, direction: str) -> np.ndarray:
    """r (n,): 1 on the DOFs translating along ``direction`` (x, y or z), else 0."""
    if direction not in TRANSLATIONS:
        raise ValueError(f"base direction must be one of {TRANSLATIONS}, found {direction!r}")
    return np.array([1.0 if n.endswith("." + direction) else 0.0 for n in model.dof_names])


def load_matrix(
    model: Model, loads: Sequence[Load], load_scale: float | Mapping[str, float] = 1.0
) -> np.ndarray:
    """B (n_dofs, n_loads) for a model (depends on M for base excitation). ``load_scale``: the
    calibratable load scale, or a mapping of ``load_scale`` and the loads' levels by name."""
    levels = load_scale if isinstance(load_scale, Mapping) else {"load_scale": load_scale}
    scale = float(levels.get("load_scale", 1.0))
    B = np.zeros((model.n_dofs, len(loads)))
    m = model.mass_diagonal()
    for l, ld in enumerate(loads):
        if ld.is_base:
            B[:, l] = -m * base_influence(model, ld.base)
            continue
        factor = scale if ld.scaled else 1.0
        if ld.level is not None and ld.level[0] in levels:
            factor *= float(levels[ld.level[0]]) / ld.level[1]
        B[:, l] = model.gauge_vector(ld.gauge) * factor
    return B


def load_series(loads: Sequence[Load], t: np.ndarray) -> np.ndarray:
    """p (n_steps, n_loads): every load interpolated linearly onto the model grid t (s)."""
    p = np.zeros((t.size, len(loads)))
    for l, ld in enumerate(loads):
        p[:, l] = np.interp(t, ld.times, ld.values)
    return p


def time_grid(dt: float, duration: float, t0: float = 0.0) -> np.ndarray:
    """The model grid t0, t0 + dt, … covering ``duration`` (s), both ends included."""
    n = int(np.floor(duration / dt + 1e-9)) + 1
    return t0 + dt * np.arange(n)


def span(loads: Sequence[Load]) -> tuple[float, float]:
    """The time span (s) every load covers."""
    if not loads:
        raise ValueError("no loads")
    return max(float(ld.times[0]) for ld in loads), min(float(ld.times[-1]) for ld in loads)


def sine_load(label: str, gauge: Mapping[str, float], amplitude: float, frequency_hz: float,
              t: np.ndarray, phase_deg: float = 0.0) -> Load:  # fmt: skip
    """A harmonic force A·sin(2π f t + phase) sampled on t."""
    values = amplitude * np.sin(2 * np.pi * frequency_hz * t + np.radians(phase_deg))
    return Load(label, t, values, gauge=dict(gauge))
