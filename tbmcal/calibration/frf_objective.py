"""The ``frf`` metric: model FRF against the measured one (needs a measured excitation).

Per condition the H1 estimate from the log's excitation channels (forces, or a base
acceleration: then it is a transmissibility) to each sensor is computed once; an evaluation
only needs the model's linear FRF (no time integration), so it is smooth in the parameters and
cheap. The distance per sensor is the coherence-weighted RMS over the band's bins (and inputs)
of ln(|H_model| / |H_measured|): weights γ²/(1 − γ²), the inverse variance of the H1 magnitude
estimate (Bendat & Piersol, *Random Data*, §9.2.4), capped at 100, and zero where γ² < 1/2
(there noise dominates and log|H1| is biased). It reads as a relative
magnitude error. The combined objective follows ``targets.error`` like every metric.

errors.csv for ``frf``: ``measured`` / ``simulated_*`` hold the band RMS of |H| (SI: (m/s²)/N,
or dimensionless for a transmissibility), ``error_*_pct`` 100 × the weighted RMS log ratio.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model import Model
from ..simulation import Load, Sensor, load_matrix
from ..simulation.sensors import output_matrices
from .condition import Condition
from .frf import MeasuredFRF, estimate_frf, model_frf
from .objective import PENALTY, Evaluation, combine_errors
from .targets import Targets

WEIGHT_CAP = 100.0
MIN_COHERENCE = 0.5


@dataclass(frozen=True)
class FrfData:
    """What one condition contributes: the measured FRF on the band and its weights."""

    frf: MeasuredFRF  # restricted to the band
    weights: np.ndarray  # (nf, n_out)
    inputs: tuple[Load, ...]
    sensors: tuple[Sensor, ...]


def default_nperseg(n: int, fs: float) -> int:
    """Welch segment for an FRF: a power of two with at least ~8 averages (50 % overlap),
    at most 32 s."""
    return int(2 ** np.floor(np.log2(max(min(n / 4.5, 32 * fs), 16))))


def measured_frf(
    outputs: np.ndarray,
    inputs: np.ndarray,
    fs: float,
    band: tuple[float, float],
    *,
    nperseg: int | None = None,
) -> tuple[MeasuredFRF, np.ndarray]:
    """The H1 estimate restricted to band (Hz) and its bin weights (nf, n_out)."""
    nper = nperseg or default_nperseg(outputs.shape[-1], fs)
    est = estimate_frf(outputs, inputs, fs, nperseg=nper)
    sel = (est.f >= band[0]) & (est.f <= band[1]) & (est.f > 0)
    est = MeasuredFRF(est.f[sel], est.H[sel], est.coherence[sel], est.Syy[sel])
    g = est.coherence
    w = np.minimum(g / np.maximum(1.0 - g, 1.0 / WEIGHT_CAP), WEIGHT_CAP)
    # below γ² = 1/2 noise dominates: log|H1| is biased there and the error formula fails
    w = np.where(g >= MIN_COHERENCE, w, 0.0)
    used = np.any(w > 0, axis=1)  # bins no sensor can use cost evaluations and add nothing
    est = MeasuredFRF(est.f[used], est.H[used], est.coherence[used], est.Syy[used])
    return est, w[used]


class FrfObjective:
    """Scores parameter sets by FRF distance over one or more conditions."""

    def __init__(
        self,
        conditions: Sequence[Condition],
        data: Sequence[FrfData],
        targets: Targets,
    ):
        self.conditions = list(conditions)
        self.data = list(data)
        self.targets = targets
        labels, weights, measured = [], [], []
        for c, d in zip(self.conditions, self.data, strict=True):
            rms = np.sqrt(np.mean(np.abs(d.frf.H) ** 2, axis=(0, 2)))
            for i, s in enumerate(c.sensors):
                labels.append(f"{c.label}:{s}" if len(self.conditions) > 1 else s)
                weights.append(targets.weights.get(s, 1.0))
                measured.append(rms[i])
        self.labels = labels
        self.weights = np.array(weights)
        self.measured = np.array(measured)

    @property
    def n_residuals(self) -> int:
        return sum(d.frf.H.size for d in self.data)

    def combine(self, errors: np.ndarray) -> float:
        return combine_errors(errors, self.weights, self.targets.error)

    def model_frf(self, c: Condition, d: FrfData, model: Model, load_scale: float) -> np.ndarray:
        """The model's FRF (nf, n_sensors, n_inputs) on the condition's band."""
        M, C, K = model.matrices()
        B = load_matrix(model, d.inputs, load_scale)
        S, kind, D = output_matrices(model, d.sensors, d.inputs)
        return model_frf(M, C, K, B, S, kind, D, d.frf.f)

    def evaluate(self, values: Sequence[Mapping[str, float]]) -> list[Evaluation]:
        out = []
        for v in values:
            errs, sims, res = [], [], []
            try:
                for c, d in zip(self.conditions, self.data, strict=True):
                    model, scale = c.make_model(v)
                    H = self.model_frf(c, d, model, scale)
                    tiny = np.finfo(float).tiny
                    r = np.log(np.maximum(np.abs(H), tiny) / np.maximum(np.abs(d.frf.H), tiny))
                    w = d.weights[:, :, None] * np.ones(r.shape)
                    e = np.sqrt(np.sum(w * r**2, axis=(0, 2)) / np.sum(w, axis=(0, 2)))
                    sw = np.array([self.targets.weights.get(s, 1.0) for s in c.sensors])
                    scale_r = np.sqrt(sw / np.sum(w, axis=(0, 2)))
                    res.append((np.sqrt(w) * r * scale_r[None, :, None]).ravel())
                    errs.append(e)
                    sims.append(np.sqrt(np.mean(np.abs(H) ** 2, axis=(0, 2))))
            except (ValueError, np.linalg.LinAlgError) as exc:
                out.append(_failed(self, f"model FRF: {exc}"))
                continue
            e = np.concatenate(errs)
            r = np.concatenate(res)
            if not np.all(np.isfinite(r)):
                out.append(_failed(self, "non-finite model FRF"))
                continue
            out.append(Evaluation(self.combine(e), r, e, np.concatenate(sims)))
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])


def _failed(obj: Any, message: str) -> Evaluation:
    """A failed evaluation of an objective with ``labels`` and ``n_residuals``."""
    n = len(obj.labels)
    return Evaluation(
        PENALTY,
        np.full(obj.n_residuals, np.sqrt(PENALTY)),
        np.full(n, np.nan),
        np.full(n, np.nan),
        False,
        message,
    )
