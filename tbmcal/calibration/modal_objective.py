"""The ``modal`` metric: model modes against the modes identified in the logs.

Measured and model modes are paired one to one where they belong together, and the rest stay
unpaired (**partial pairing**): the pairing minimises Σ_j q_j e_j² over the measured modes, the
error of a measured mode j paired with model mode i being
e_ij = sqrt(ln(f_i / f_j)² + MAC_WEIGHT² (1 − MAC_ij)) (MAC of the shapes at the sensors,
Allemang & Brown 1982) and q_j = max(quality_j, 0.1); a measured mode may instead stay
unpaired at a fixed error u_j (a linear assignment with one dummy column per measured mode,
Kuhn-Munkres via scipy's linear_sum_assignment). So a measured mode the model does not have
(torsion, an out-of-plane or a sensor-mount mode in a planar model) costs a bounded, constant
amount and never makes an evaluation fail, and a model mode the logs do not show costs
nothing. Every e_j is at most u_j, and the objective, a minimum over pairings of continuous
terms, stays continuous where the pairing changes.

u_j = ``UNPAIRED`` × sqrt(p_j), p_j the mode's share of the measured power (mode_power) over
the strongest mode's, at least ``MIN_PRESENCE``: leaving out a mode that carries the response
costs more than leaving out a weak one. Without it a model with as many modes as parameters
can trade which measured mode stays unpaired: a weak torsion mode paired in place of a sway
mode costs the same as the truth.

Residuals per measured mode: sqrt(q_j) × (ln(f_i/f_j), MAC_WEIGHT sqrt(1 − MAC)) when paired,
sqrt(q_j) × (u_j, 0) when not (constant: no parameter moves it, so it adds nothing to the
Jacobian; the intervals leave such residuals out of the noise estimate). Only the linearised
model's eigen problem is solved per evaluation: cheap.

errors.csv for ``modal``: one row per measured mode (``sensor`` = ``mode N``): ``measured`` /
``simulated_*`` the frequencies (Hz; empty for an unpaired mode), ``error_*_pct`` the relative
frequency error, and ``mac_before`` / ``mac_after`` the MAC of the paired shapes (0 unpaired).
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
from .condition import Condition
from .frf_objective import _failed
from .objective import Evaluation, combine_errors
from .targets import Targets

if TYPE_CHECKING:
    from ..data.modes import MeasuredModes


#: scale of the shape residual: 1 − MAC = 0.01 weighs like a 1 % frequency error (identified
#: frequencies are far more precise than identified shapes: 0.01 % against MAC 0.95–0.999 on
#: the chain logs, where weight 1 let shape noise outweigh a 5 % frequency error)
MAC_WEIGHT = 0.1
#: the error of a measured mode left unpaired: ln 2, a factor 2 in frequency. Large enough that
#: a start from defaults a factor 2–4 off in stiffness still pairs and feels a gradient, and
#: bounded, so an unmodelled mode costs the same wherever the model's modes are
UNPAIRED = float(np.log(2.0))
#: the least presence (share over the strongest mode's) an unpaired measured mode costs
MIN_PRESENCE = 0.25


def unpaired_errors(shares: np.ndarray | None, n: int) -> np.ndarray:
    """u_j (n,) for measured modes with power ``shares`` (None: UNPAIRED each)."""
    if shares is None or np.size(shares) != n or not np.max(shares, initial=0.0) > 0:
        return np.full(n, UNPAIRED)
    p = np.asarray(shares, dtype=float) / float(np.max(shares))
    return UNPAIRED * np.sqrt(np.clip(p, MIN_PRESENCE, 1.0))


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the rows of a (m, s) and b (k, s): (m, k) in [0, 1]."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    num = np.abs(a.conj() @ b.T) ** 2
    den = np.sum(np.abs(a) ** 2, axis=1)[:, None] * np.sum(np.abs(b) ** 2, axis=1)[None, :]
    return num / np.maximum(den, np.finfo(float).tiny)


@dataclass(frozen=True)
class Pairing:
    """Measured mode j paired with model mode ``model_index[j]`` (−1: unpaired), its frequency
    (NaN unpaired), MAC (0 unpaired) and error e_j (UNPAIRED unpaired)."""

    model_index: np.ndarray  # (m,)
    model_frequency_hz: np.ndarray  # (m,)
    mac: np.ndarray  # (m,)
    error: np.ndarray  # (m,)

    @property
    def paired(self) -> np.ndarray:
        return self.model_index >= 0

    def unpaired_model_modes(self, n_model: int) -> np.ndarray:
        """Indices of the model modes no measured mode is paired with."""
        return np.setdiff1d(np.arange(n_model), self.model_index[self.paired])


def pair_modes(
    measured: MeasuredModes,
    model_freq_hz: np.ndarray,
    model_shapes: np.ndarray,
    unpaired: np.ndarray | None = None,
) -> Pairing:
    """Partial one-to-one pairing of measured and model modes (model_shapes: (k, n_sensors));
    unpaired: u_j (default UNPAIRED each); see the module docstring."""
    f_meas = np.asarray(measured.frequency_hz, dtype=float)
    m, k = f_meas.size, int(np.size(model_freq_hz))
    u = np.full(m, UNPAIRED) if unpaired is None else np.asarray(unpaired, dtype=float)
    if k == 0:
        return Pairing(np.full(m, -1), np.full(m, np.nan), np.zeros(m), u.copy())
    M = mac(measured.shapes, model_shapes)
    with np.errstate(divide="ignore"):
        df = np.log(np.maximum(model_freq_hz[None, :], 1e-12) / f_meas[:, None])
    e2 = df**2 + MAC_WEIGHT**2 * np.maximum(1.0 - M, 0.0)
    idx = assign(e2, np.asarray(measured.quality, dtype=float), u)
    j = np.arange(m)
    paired = idx >= 0
    i = np.maximum(idx, 0)
    f = np.where(paired, model_freq_hz[i], np.nan)
    mm = np.where(paired, M[j, i], 0.0)
    err = np.where(paired, np.sqrt(e2[j, i]), u)
    return Pairing(idx, f, mm, err)


def assign(e2: np.ndarray, quality: np.ndarray, unpaired: np.ndarray) -> np.ndarray:
    """The partial one-to-one pairing: for squared errors e2 (m, k) of measured mode j against
    model mode i, qualities (m,) and unpaired errors u (m,), the model index of each measured
    mode (−1: unpaired) minimising Σ_j q_j e_j² (one dummy column per measured mode)."""
    m, k = e2.shape
    q = np.maximum(np.asarray(quality, dtype=float), 0.1)[:, None]
    big = 1e6 * (1.0 + float(np.max(e2[np.isfinite(e2)], initial=1.0)))
    dummy = np.full((m, m), big)
    np.fill_diagonal(dummy, np.asarray(unpaired, dtype=float) ** 2)  # j alone: its own column
    cost = np.hstack([np.where(np.isfinite(e2), e2, big), dummy]) * q
    rows, cols = linear_sum_assignment(cost)
    idx = np.full(m, -1)
    real = cols < k
    idx[rows[real]] = cols[real]
    return idx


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
        shares: Sequence[np.ndarray] | None = None,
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
        shares = shares if shares is not None else [None] * len(self.modes)
        self.unpaired = [unpaired_errors(s, len(m)) for s, m in zip(shares, self.modes,
                                                                     strict=True)]  # fmt: skip
        self.measured = np.array(measured)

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
            out.append(pair_modes(mm, f, shapes, self.unpaired[len(out)]))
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
            paired = np.concatenate([p.paired for p in ps])
            with np.errstate(invalid="ignore"):
                u = np.concatenate(self.unpaired)
                rel = np.where(paired, np.log(f_model / self.measured), u)
            shape = np.where(paired, MAC_WEIGHT * np.sqrt(np.maximum(1.0 - macs, 0.0)), 0.0)
            e = np.sqrt(rel**2 + shape**2)  # one error per mode: frequency and shape
            sw = np.sqrt(self.weights)
            r = np.concatenate([sw * rel, sw * shape])
            errors = np.where(paired, np.expm1(rel), np.nan)
            out.append(Evaluation(self.combine(e), r, errors, f_model, mac=macs))
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])
