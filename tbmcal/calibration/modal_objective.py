"""The ``modal`` metric: model modes against the modes identified in the logs.

Each measured mode (``tbmcal identify``) is paired with one model mode by an assignment that
minimises (1 − MAC) + |ln(f_model / f_measured)| (MAC of the shapes at the sensors, Allemang &
Brown 1982); residuals per measured mode are the relative frequency error ln(f_model/f_meas)
and ``MAC_WEIGHT`` × sqrt(1 − MAC), each times sqrt(quality) of the measured mode. Only the
linearised model's eigen problem is solved per evaluation: the objective is smooth between
pairing changes and cheap.

errors.csv for ``modal``: one row per measured mode (``sensor`` = ``mode N``): ``measured`` /
``simulated_*`` the frequencies (Hz), ``error_*_pct`` the relative frequency error, and
``mac_before`` / ``mac_after`` the MAC of the paired shapes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..model import Model
from ..model.modal import undamped_modes
from ..simulation import Sensor
from ..simulation.sensors import output_matrices
from .frf_objective import _failed
from .metric_kinds import Targets
from .objective import Condition, Evaluation, combine_errors

if TYPE_CHECKING:
    from ..data.modes import MeasuredModes


#: scale of the shape residual: 1 − MAC = 0.01 weighs like a 1 % frequency error (identified
#: frequencies are far more precise than identified shapes: 0.01 % against MAC 0.95–0.999 on
#: the chain logs, where weight 1 let shape noise outweigh a 5 % frequency error)
MAC_WEIGHT = 0.1


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the rows of a (m, s) and b (k, s): (m, k) in [0, 1]."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    num = np.abs(a.conj() @ b.T) ** 2
    den = np.sum(np.abs(a) ** 2, axis=1)[:, None] * np.sum(np.abs(b) ** 2, axis=1)[None, :]
    return num / np.maximum(den, np.finfo(float).tiny)


@dataclass(frozen=True)
class Pairing:
    """Measured mode j paired with model mode ``model_index[j]``: its frequency and MAC."""

    model_index: np.ndarray  # (m,)
    model_frequency_hz: np.ndarray  # (m,)
    mac: np.ndarray  # (m,)


def pair_modes(
    measured: MeasuredModes, model_freq_hz: np.ndarray, model_shapes: np.ndarray
) -> Pairing:
    """Pair each measured mode with a distinct model mode (model_shapes: (k, n_sensors))."""
    f_meas = measured.frequency_hz
    M = mac(measured.shapes, model_shapes)
    with np.errstate(divide="ignore"):
        df = np.abs(np.log(np.maximum(model_freq_hz[None, :], 1e-12) / f_meas[:, None]))
    cost = (1.0 - M) + df
    rows, cols = linear_sum_assignment(cost)
    idx = np.full(f_meas.size, -1)
    idx[rows] = cols
    f = np.where(idx >= 0, model_freq_hz[np.maximum(idx, 0)], np.nan)
    m = np.where(idx >= 0, M[np.arange(f_meas.size), np.maximum(idx, 0)], 0.0)
    return Pairing(idx, f, m)


def model_modes_at(model: Model, sensors: Sequence[Sensor]) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz) of the model's flexible modes and their shapes at the sensors
    (k, n_sensors)."""
    M, _, K = model.matrices()
    w, phi = undamped_modes(M, K)
    S, _, _ = output_matrices(model, sensors, [])
    keep = w > 1e-6 * max(float(w.max()), 1.0)
    return w[keep] / (2 * np.pi), (S @ phi[:, keep]).T


class ModalObjective:
    """Scores parameter sets by paired frequency errors and 1 − MAC over the conditions."""

    def __init__(
        self,
        conditions: Sequence[Condition],
        modes: Sequence[MeasuredModes],
        sensors: Sequence[Sequence[Sensor]],
        targets: Targets,
    ):
        if any(m.frequency_hz.size == 0 for m in modes):
            from ..exceptions import DataError

            raise DataError("no mode could be identified in the log: metric modal has nothing "
                            "to compare", key="targets.metric")  # fmt: skip
        self.conditions = list(conditions)
        self.modes = list(modes)
        self.sensors = [list(s) for s in sensors]
        self.targets = targets
        labels, measured = [], []
        for c, mm in zip(self.conditions, self.modes, strict=True):
            for j, f in enumerate(mm.frequency_hz):
                labels.append(f"{c.label}:mode {j + 1}" if len(self.conditions) > 1 else
                              f"mode {j + 1}")  # fmt: skip
                measured.append(f)
        self.labels = labels
        self.weights = np.concatenate([np.maximum(m.quality, 0.1) for m in self.modes])
        self.measured = np.array(measured)
        self.last_mac: list[np.ndarray] = []

    @property
    def n_residuals(self) -> int:
        return 2 * len(self.labels)

    def combine(self, errors: np.ndarray) -> float:
        return combine_errors(errors, self.weights, self.targets.error)

    def pairings(self, values: Mapping[str, float]) -> list[Pairing]:
        out = []
        for c, mm, sens in zip(self.conditions, self.modes, self.sensors, strict=True):
            model, _ = c.make_model(values)
            f, shapes = model_modes_at(model, sens)
            out.append(pair_modes(mm, f, shapes))
        return out

    def evaluate(self, values: Sequence[Mapping[str, float]]) -> list[Evaluation]:
        out = []
        for v in values:
            try:
                ps = self.pairings(v)
            except (ValueError, np.linalg.LinAlgError) as exc:
                out.append(_failed(self, f"model modes: {exc}"))
                continue
            f_model = np.concatenate([p.model_frequency_hz for p in ps])
            macs = np.concatenate([p.mac for p in ps])
            if not np.all(np.isfinite(f_model)):
                out.append(_failed(self, "fewer model modes than measured modes"))
                continue
            rel = np.log(f_model / self.measured)
            shape = MAC_WEIGHT * np.sqrt(np.maximum(1.0 - macs, 0.0))
            e = np.sqrt(rel**2 + shape**2)  # one error per mode: frequency and shape
            sw = np.sqrt(self.weights)
            r = np.concatenate([sw * rel, sw * shape])
            out.append(Evaluation(self.combine(e), r, np.expm1(rel), f_model, mac=macs))
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])
