"""Is the fit probably right? A verdict from checks that need no knowledge of the truth.

``suspect`` when at least one of these holds, each giving a reason:

- a clear measured mode (identification quality ≥ ``CLEAR_QUALITY``) has no model mode within
  ``FREQ_TOL`` in frequency (pairing by MAC and frequency, see modal_objective), or its paired
  shape has MAC < ``MAC_MIN``;
- a model mode that the sensors see (its largest sensor amplitude ≥ 20 % of the largest of any
  mode) lies between two clear measured modes with no measured mode within ``FREQ_TOL``;
- the objective is far above what the data's noise allows: ``objective > FAR × floor +
  FLOOR_MARGIN`` (waveform only), the floor being the part of the fit's residual that the
  measured excitation does not explain linearly (a right model leaves only noise there; a
  wrong one leaves a residual the excitation explains: 75–96 % of its power on chain fits in
  wrong basins, 8–21 % on right ones and on the shake-table fit);
- a parameter sits at a bound while the objective is above ``AT_BOUND_FAR`` × the floor (or
  the floor is unknown).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .modal_objective import pair_modes

if TYPE_CHECKING:
    from ..data.modes import MeasuredModes

FREQ_TOL = 0.03
MAC_MIN = 0.6
CLEAR_QUALITY = 0.5
FAR = 1.5
FLOOR_MARGIN = 0.01
AT_BOUND_FAR = 1.25


@dataclass(frozen=True)
class Verdict:
    """``status`` good | suspect, the ``reasons``, the noise floor and the mode pairing."""

    status: str
    reasons: tuple[str, ...]
    noise_floor: float | None = None
    modes: tuple[dict[str, Any], ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "reasons": list(self.reasons),
            "noise_floor": self.noise_floor,
            "modes": [dict(m) for m in self.modes],
        }


def mode_table(
    measured: MeasuredModes, model_freq_hz: np.ndarray, model_shapes: np.ndarray
) -> list[dict[str, Any]]:
    """One row per measured mode: its frequency, the paired model mode, error %, MAC."""
    p = pair_modes(measured, model_freq_hz, model_shapes)
    rows = []
    for j, f in enumerate(measured.frequency_hz):
        fm = float(p.model_frequency_hz[j])
        rows.append({
            "measured_hz": float(f),
            "damping_ratio": float(measured.damping_ratio[j]),
            "quality": float(measured.quality[j]),
            "model_mode": int(p.model_index[j]) + 1,  # 0: unpaired
            "model_hz": fm,
            "error_pct": 100.0 * (fm / float(f) - 1.0),
            "mac": float(p.mac[j]),
        })  # fmt: skip
    return rows


def judge(
    *,
    objective: float,
    waveform: bool,
    at_bound: Sequence[str],
    noise_floor: float | None,
    measured: MeasuredModes | None,
    model_freq_hz: np.ndarray | None,
    model_shapes: np.ndarray | None,
    ok: bool = True,
) -> Verdict:
    """The verdict of a finished fit (see the module docstring); ``waveform``: the metric
    compares waveforms (the only objective the noise floor bounds)."""
    reasons: list[str] = []
    if not ok:
        reasons.append("the fit did not finish with a valid simulation")
    rows: list[dict[str, Any]] = []
    if measured is not None and measured.frequency_hz.size and model_freq_hz is not None:
        rows = mode_table(measured, model_freq_hz, model_shapes)
        seen: list[float] = []  # clear modes judged so far, best quality first
        for j in sorted(range(len(rows)), key=lambda i: -rows[i]["quality"]):
            r = rows[j]
            if r["quality"] < CLEAR_QUALITY or any(
                abs(r["measured_hz"] / f - 1.0) <= FREQ_TOL for f in seen
            ):
                continue  # unclear, or a near-duplicate of a clearer measured mode
            seen.append(r["measured_hz"])
            if r["model_mode"] < 1:
                reasons.append(
                    f"measured mode {j + 1} at {r['measured_hz']:.4g} Hz has no model mode "
                    "near it (the model has fewer modes than the logs show)"
                )
            elif abs(r["error_pct"]) > 100 * FREQ_TOL:
                reasons.append(
                    f"measured mode {j + 1} at {r['measured_hz']:.4g} Hz has no model mode "
                    f"near it (nearest paired: {r['model_hz']:.4g} Hz, {r['error_pct']:+.1f} %)"
                )
            elif r["mac"] < MAC_MIN:
                reasons.append(
                    f"measured mode {j + 1} at {r['measured_hz']:.4g} Hz pairs with model mode "
                    f"{r['model_mode']} ({r['model_hz']:.4g} Hz) but their shapes differ "
                    f"(MAC {r['mac']:.2f} < {MAC_MIN})"
                )
        reasons += _unmatched_model_modes(measured, model_freq_hz, model_shapes)
    floor = noise_floor
    if floor is not None and waveform and objective > FAR * floor + FLOOR_MARGIN:
        reasons.append(
            f"the objective {objective:.4g} is far above the {floor:.4g} that the data's noise "
            "allows (the share of each sensor's power its measured excitation does not explain)"
        )
    if at_bound and (floor is None or not waveform or objective > AT_BOUND_FAR * floor):
        for name in at_bound:
            reasons.append(
                f"parameter {name} sits at a bound of its range and the objective "
                f"{objective:.4g} is above the noise floor: the truth may lie outside the bounds"
            )
    return Verdict("suspect" if reasons else "good", tuple(reasons), floor, tuple(rows))


def _unmatched_model_modes(
    measured: MeasuredModes, model_freq_hz: np.ndarray, model_shapes: np.ndarray
) -> list[str]:
    """Model modes well inside the identified range that no measured mode is near."""
    clear = measured.frequency_hz[measured.quality >= CLEAR_QUALITY]
    if clear.size < 2:
        return []
    lo, hi = float(clear.min()), float(clear.max())
    out = []
    amp = np.max(np.abs(model_shapes), axis=1)
    ref = float(np.max(amp)) if amp.size else 0.0
    for i, f in enumerate(model_freq_hz):
        if not lo < f < hi or amp[i] < 0.2 * ref:
            continue
        if np.min(np.abs(measured.frequency_hz / f - 1.0)) > FREQ_TOL:
            out.append(
                f"model mode {i + 1} at {f:.4g} Hz lies between identified modes but none "
                "was measured near it"
            )
    return out
