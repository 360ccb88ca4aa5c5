"""Objectives: simulated vs measured sensors → per-sensor errors → one number (and residuals).

``targets:`` chooses what is compared (``metric``, one module each in
:mod:`tbmcal.calibration.metric_kinds`: ``rms``, ``waveform``, ``psd_bands``, ``rainflow`` here,
the model metrics ``frf`` and ``modal`` in their own objectives) and how the per-item errors
combine (``error``, with ``weights``): a feature's error is (sim − meas)/meas, a waveform's the
NRMSE RMS(sim − meas)/RMS(meas), sample by sample.

``relative_abs_sum`` is Σ wᵢ|eᵢ| ([A] eq. 8), ``relative_rms`` sqrt(Σ wᵢ eᵢ² / Σ wᵢ),
``max_relative`` max wᵢ|eᵢ|. The residual vector handed to least squares is sqrt(wᵢ)·eᵢ, or for
``waveform`` the weighted sample residuals scaled so that their sum of squares is Σ wᵢ NRMSEᵢ².
Several conditions (measurements) add up. A failed simulation scores ``PENALTY``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from .condition import Condition
from .targets import Targets

__all__ = ["PENALTY", "Condition", "Evaluation", "Objective", "combine_errors"]

PENALTY = 1.0e6


def combine_errors(errors: np.ndarray, weights: np.ndarray, kind: str) -> float:
    """One number from per-item errors: relative_abs_sum, relative_rms or max_relative."""
    w = weights
    if kind == "relative_abs_sum":
        return float(np.sum(w * np.abs(errors)))
    if kind == "relative_rms":
        return float(np.sqrt(np.sum(w * errors**2) / max(np.sum(w), 1e-300)))
    return float(np.max(w * np.abs(errors)))


@dataclass(frozen=True)
class Evaluation:
    """One parameter set scored: objective, residuals, per-item errors and features."""

    objective: float
    residuals: np.ndarray
    errors: np.ndarray  # (n_items,) signed relative errors (NRMSE for waveform)
    simulated: np.ndarray  # (n_items,) simulated features
    ok: bool = True
    message: str = ""
    mac: np.ndarray | None = None  # metric modal: (n_items,) MAC of each paired mode


class Objective:
    """Scores parameter sets over one or more conditions with one batch kernel call each."""

    def __init__(self, conditions: Sequence[Condition], targets: Targets):
        self.kind = targets.kind
        self.kind.check_conditions(conditions, targets)
        self.conditions = list(conditions)
        self.targets = targets
        labels, weights, measured = [], [], []
        for c in self.conditions:
            for i, s in enumerate(c.sensors):
                for j, f in enumerate(targets.feature_labels()):
                    prefix = f"{c.label}:" if len(self.conditions) > 1 else ""
                    labels.append(f"{prefix}{s}" + (f"[{f}]" if f else ""))
                    weights.append(targets.weights.get(s, 1.0))
                    measured.append(c.measured_features[i, j])
        self.labels = labels
        self.weights = np.array(weights)
        self.measured = np.array(measured)
        if np.any(self.measured <= 0):
            bad = [lab for lab, m in zip(labels, self.measured, strict=True) if m <= 0]
            raise ConfigError(
                f"measured value is zero for {', '.join(bad)}: a relative error "
                "needs a non-zero reference",
                key="targets",
            )

    @property
    def n_residuals(self) -> int:
        return sum(self.kind.residual_count(c) for c in self.conditions)

    def combine(self, errors: np.ndarray) -> float:
        """The objective from per-item errors (see the module docstring)."""
        return combine_errors(errors, self.weights, self.targets.error)

    def evaluate(self, values: Sequence[Mapping[str, float]]) -> list[Evaluation]:
        """Score each parameter set (values: calibrated model name → value, SI)."""
        return self.score([self.signals(c, values) for c in self.conditions])

    def score(self, signals: Sequence[Sequence[np.ndarray | str]]) -> list[Evaluation]:
        """Score simulated signals: ``signals[i][k]`` is condition i's compared signals
        (n_sensors, n) of parameter set k (:meth:`signals`), or its failure message."""
        k = len(signals[0]) if signals else 0
        errors = np.zeros((k, len(self.labels)))
        sim = np.zeros((k, len(self.labels)))
        residuals = [[] for _ in range(k)]
        failed: dict[int, str] = {}
        col = 0
        for c, sig in zip(self.conditions, signals, strict=True):
            nf = c.measured_features.shape[1]
            width = len(c.sensors) * nf
            for i, x in enumerate(sig):
                if isinstance(x, str):
                    failed.setdefault(i, f"{c.label}: {x}")
                    continue
                feats = self.targets.features(x, c.fs)
                sim[i, col : col + width] = feats.ravel()
                e, r = self.kind.compare(self.targets, c, x, feats)
                residuals[i].append(r)
                errors[i, col : col + width] = e
            col += width
        out = []
        for i in range(k):
            if i in failed:
                out.append(
                    Evaluation(
                        PENALTY,
                        np.full(self.n_residuals, np.sqrt(PENALTY)),
                        np.full(len(self.labels), np.nan),
                        np.full(len(self.labels), np.nan),
                        False,
                        failed[i],
                    )
                )
                continue
            r = np.concatenate(residuals[i])  # the metric's blocks, condition by condition
            out.append(Evaluation(self.combine(errors[i]), r, errors[i], sim[i]))
        return out

    @staticmethod
    def signals(
        c: Condition,
        values: Sequence[Mapping[str, float]],
        built: Sequence[tuple[Any, Any]] | None = None,
    ) -> list[np.ndarray | str]:
        """The compared simulated signals (n_sensors, n) of each parameter set under condition
        c, or the failure message of its simulation; ``built``: c.make_model of each set, when
        the caller has it already."""
        built = [c.make_model(v) for v in values] if built is None else built
        results = c.solver.run_batch([m for m, _ in built], load_scales=[s for _, s in built])
        names = list(results[0].names)
        idx = [names.index(s) for s in c.sensors]
        out: list[np.ndarray | str] = []
        for r in results:
            if not r.ok:
                out.append(r.message)
                continue
            x = c.to_signals(r.outputs[idx])
            out.append(x if np.all(np.isfinite(x)) else "non-finite simulated signal")
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        """For :class:`~tbmcal.calibration.evaluations.Evaluations`: objectives and residuals."""
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])
