"""Published targets beside (or instead of) a log, metric ``rms``: RMS values, RMS ratios between
two sensors and a table of natural frequencies, scored together.

Items, in this order (errors.csv: one row each, ``units`` saying which):

- **RMS** of a sensor against a log's RMS or a published value (``targets.rms`` / ``file``):
  e = (sim − target)/target, as metric ``rms``;
- **ratio** RMS(sensor) / RMS(reference) against a published ratio (``targets.ratios``, a
  transmission): e = (sim − target)/target, both RMS from the same simulation (so a ratio does
  not depend on the load level);
- **mode**: a published natural frequency f_j (``targets.modes``) paired with a model mode by
  the partial pairing of metric ``modal`` (:func:`~.modal_objective.assign`): the squared
  error against model mode i is ln(f_i/f_j)² + MAC_WEIGHT²·(1 − MAC_ij), the MAC taken over the
  sensors the published shape names (no shape: frequency only); a published table has no power
  shares, so every mode counts p = 1 and q = 1: an unpaired published mode costs ln 2 (a factor
  2 in frequency), a model mode with no published partner costs nothing. e_j = sqrt(ln² +
  shape²) enters the objective, errors.csv reports the relative frequency error.

Residuals: sqrt(w)·e for RMS and ratios; sqrt(w)·ln(f_i/f_j) per mode and
sqrt(w)·MAC_WEIGHT·sqrt(1 − MAC) per mode with a shape (unpaired: sqrt(w)·ln 2, constant).
Weights (``targets.weights``) name a sensor, a ratio's or a mode's label; default 1. The modes
need only the linear model's eigenproblem; a simulation runs only when an RMS or ratio is
compared.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..model import Model
from .modal_objective import MAC_WEIGHT, UNPAIRED, assign, model_modes_at
from .objective import PENALTY, Condition, Evaluation, Objective, combine_errors
from .targets import Targets

#: item kinds, in errors.csv's ``units`` column: RMS in the config's unit, ratios, modes (Hz)
RMS, RATIO, MODE = "rms", "ratio", "mode"


def partial_mac(shapes: np.ndarray, given: np.ndarray, model_shapes: np.ndarray) -> np.ndarray:
    """MAC (m, k) of published shapes (m, s) against model shapes (k, s), each published mode
    over the sensors it names (``given`` (m, s) bool); 1 for a mode without a shape."""
    a = np.where(given, shapes, 0.0)
    b = np.asarray(model_shapes, dtype=float)
    num = (a @ b.T) ** 2
    den = np.sum(a**2, axis=1)[:, None] * (given.astype(float) @ (b**2).T)
    out = num / np.maximum(den, np.finfo(float).tiny)
    shaped = np.asarray(given.any(axis=1), dtype=bool)
    return np.where(shaped[:, None], np.clip(out, 0.0, 1.0), 1.0)


class PublishedObjective:
    """Scores parameter sets on RMS values, RMS ratios and published modes (one condition)."""

    def __init__(self, condition: Condition, targets: Targets):
        self.targets = targets
        self.conditions = [condition]
        c = condition
        ratios = targets.ratios or ()
        modes = targets.published_modes
        has_target = ~np.isnan(c.measured_features[:, 0]) if c.sensors else np.zeros(0, bool)
        self._rms = [s for s, t in zip(c.sensors, has_target, strict=True) if t]
        self._rms_target = np.array([c.measured_features[i, 0] for i, t in
                                     enumerate(has_target) if t])  # fmt: skip
        needed = self._rms + [n for r in ratios for n in (r.sensor, r.reference)]
        self._simulated = list(dict.fromkeys(needed))
        self._ratios = list(ratios)
        self._modes = list(modes)
        sensors = list(c.solver.sensors)
        self._mode_sensors = sensors
        names = [s.name for s in sensors]
        self._shapes = np.zeros((len(modes), len(names)))
        self._given = np.zeros((len(modes), len(names)), dtype=bool)
        for j, m in enumerate(modes):
            for s, v in m.shape.items():
                self._shapes[j, names.index(s)] = v
                self._given[j, names.index(s)] = True
        self._shaped: np.ndarray = np.asarray(self._given.any(axis=1), dtype=bool)
        self.labels = self._rms + [r.label for r in ratios] + [m.label for m in modes]
        self.kinds = [RMS] * len(self._rms) + [RATIO] * len(ratios) + [MODE] * len(modes)
        w = targets.weights
        self.weights = np.array([float(w.get(lab, 1.0)) for lab in self.labels])
        self.measured = np.concatenate([self._rms_target, [r.value for r in ratios],
                                        [m.frequency_hz for m in modes]]).astype(float)  # fmt: skip
        if np.any(self.measured <= 0):
            from ..exceptions import ConfigError

            bad = [lab for lab, v in zip(self.labels, self.measured, strict=True) if v <= 0]
            raise ConfigError(f"target value is zero for {', '.join(bad)}: a relative error "
                              "needs a non-zero reference", key="targets")  # fmt: skip
        self.unpaired = np.full(len(modes), UNPAIRED)  # p = 1 for every published mode

    @property
    def residual_labels(self) -> list[str]:
        """What each residual measures (the identifiability's ``informed_by``)."""
        shaped = [f"{m.label} (shape)" for m, s in zip(self._modes, self._shaped, strict=True)
                  if s]  # fmt: skip
        return self.labels + shaped

    @property
    def identifiability_notes(self) -> list[str]:
        """What published targets cannot tell, whatever the fit (fit.json identifiability)."""
        notes = []
        plain = [m.label for m, s in zip(self._modes, self._shaped, strict=True) if not s]
        if plain:
            notes.append(f"published modes without a shape ({', '.join(plain)}) are paired by "
                         "frequency alone: which model mode each one is, the data cannot say "
                         "(errors.csv and fit.json name the model mode paired)")  # fmt: skip
        if self._ratios and not self._rms:
            notes.append("RMS ratios and modes do not depend on the load level: the absolute "
                         "RMS is not determined (no RMS value among the targets)")  # fmt: skip
        return notes

    @property
    def n_residuals(self) -> int:
        return len(self.labels) + int(self._shaped.sum())

    def combine(self, errors: np.ndarray) -> float:
        return combine_errors(errors, self.weights, self.targets.error)

    def _features(self, values: Sequence[Mapping[str, float]],
                  built: Sequence[tuple[Model, Any]] | None = None
                  ) -> list[np.ndarray | str]:  # fmt: skip
        """The simulated RMS (SI) of the needed sensors per parameter set (or the failure);
        built: each set's model and load scales, when built already."""
        if not self._simulated:
            return [np.zeros(0) for _ in values]
        c = replace(self.conditions[0], sensors=self._simulated)
        out: list[np.ndarray | str] = []
        for x in Objective.signals(c, values, built):
            out.append(x if isinstance(x, str) else self.targets.features(x, c.fs)[:, 0])
        return out

    def mode_pairing(self, values: Mapping[str, float], model: Model | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """(model frequency (Hz, NaN unpaired), MAC (0 unpaired), model mode index (−1)) of
        each published mode at ``values`` (``model``: the model there, when built already)."""
        m = len(self._modes)
        if not m:
            return np.zeros(0), np.zeros(0), np.zeros(0, int)
        if model is None:
            model, _ = self.conditions[0].make_model(values)
        f, shapes = model_modes_at(model, self._mode_sensors)
        if f.size == 0:
            return np.full(m, np.nan), np.zeros(m), np.full(m, -1)
        f_pub = np.array([p.frequency_hz for p in self._modes])
        M = partial_mac(self._shapes, self._given, shapes)
        df = np.log(np.maximum(f[None, :], 1e-12) / f_pub[:, None])
        e2 = df**2 + MAC_WEIGHT**2 * np.maximum(1.0 - M, 0.0)
        idx = assign(e2, np.ones(m), self.unpaired)
        paired = idx >= 0
        i = np.maximum(idx, 0)
        j = np.arange(m)
        return (np.where(paired, f[i], np.nan), np.where(paired, M[j, i], 0.0), idx)

    def paired_table(self, values: Mapping[str, float]) -> list[dict[str, object]]:
        """Each published mode and the model mode paired with it at ``values``: label,
        frequency_hz, model_frequency_hz (None unpaired), mac, dominant_dof (of the model
        mode, from its kinetic energy)."""
        from ..model import modal_analysis

        f_model, macs, _ = self.mode_pairing(values)
        ma = modal_analysis(self.conditions[0].make_model(values)[0])
        rows: list[dict[str, object]] = []
        for m, f, mac in zip(self._modes, f_model, macs, strict=True):
            dof = None
            if np.isfinite(f):
                dof = ma.dominant_dof[int(np.argmin(np.abs(ma.frequencies_hz - f)))]
            rows.append({"label": m.label, "frequency_hz": m.frequency_hz,
                         "model_frequency_hz": float(f) if np.isfinite(f) else None,
                         "mac": float(mac) if m.shape else None, "dominant_dof": dof})  # fmt: skip
        return rows

    def evaluate(self, values: Sequence[Mapping[str, float]]) -> list[Evaluation]:
        built = [self.conditions[0].make_model(v) for v in values]  # once: modes and RMS
        feats = self._features(values, built)
        n_rms, n_rat = len(self._rms), len(self._ratios)
        sw = np.sqrt(self.weights)
        out = []
        for v, x, (model, _) in zip(values, feats, built, strict=True):
            try:
                f_model, macs, _ = self.mode_pairing(v, model)
            except (ValueError, np.linalg.LinAlgError) as exc:
                x = f"model modes: {exc}"
            if isinstance(x, str):
                out.append(Evaluation(PENALTY, np.full(self.n_residuals, np.sqrt(PENALTY)),
                                      np.full(len(self.labels), np.nan),
                                      np.full(len(self.labels), np.nan), False, x))  # fmt: skip
                continue
            rms = dict(zip(self._simulated, x, strict=True))
            sim_rms = np.array([rms[s] for s in self._rms])
            sim_rat = np.array([rms[r.sensor] / max(rms[r.reference], 1e-300)
                                for r in self._ratios])  # fmt: skip
            e_rms = sim_rms / self._rms_target - 1.0 if n_rms else np.zeros(0)
            e_rat = sim_rat / self.measured[n_rms : n_rms + n_rat] - 1.0 if n_rat else np.zeros(0)
            paired = np.isfinite(f_model)
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = np.where(paired, np.log(f_model / self.measured[n_rms + n_rat :]),
                               self.unpaired)  # fmt: skip
            shape = np.where(paired, MAC_WEIGHT * np.sqrt(np.maximum(1.0 - macs, 0.0)), 0.0)
            e_mode = np.sqrt(rel**2 + shape**2)
            combined = np.concatenate([e_rms, e_rat, e_mode])
            smode = sw[n_rms + n_rat :]
            r = np.concatenate([sw[: n_rms + n_rat] * np.concatenate([e_rms, e_rat]),
                                smode * rel, (smode * shape)[self._shaped]])  # fmt: skip
            errors = np.concatenate([e_rms, e_rat, np.where(paired, np.expm1(rel), np.nan)])
            simulated = np.concatenate([sim_rms, sim_rat, f_model])
            mac = np.concatenate([np.full(n_rms + n_rat, np.nan),
                                  np.where(self._shaped, macs, np.nan)])  # fmt: skip
            out.append(Evaluation(self.combine(combined), r, errors, simulated, mac=mac))
        return out

    def batch_fn(self, values: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        ev = self.evaluate(values)
        return np.array([e.objective for e in ev]), np.stack([e.residuals for e in ev])
