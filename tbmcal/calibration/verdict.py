"""Is the fit probably right? A verdict from checks that need no knowledge of the truth.

Modes: measured and model modes are paired as the ``modal`` metric pairs them (partial pairing,
see modal_objective); a pair *matches* when its frequencies agree within ``FREQ_TOL`` and its
shapes with MAC ≥ ``MAC_MIN``. What the sensors can see decides what an unmatched mode means
(mode_power: a mode's share of a set of signals, the power projected on its shape near its
frequency):

- a model mode is *predicted visible* when it carries at least ``VISIBLE_SHARE`` of the model's
  own simulated response at the sensors under the fit's excitation (without a simulation:
  when its largest sensor amplitude is at least 20 % of the largest of any mode);
- a clear measured mode (quality ≥ ``CLEAR_QUALITY``) without a match is *unmodelled* (torsion,
  out-of-plane, a sensor's mount: a mode the model does not have). It makes the fit suspect
  when it carries at least ``UNMODELLED_SHARE`` of the measured power, or when a predicted
  visible model mode in the band is unmatched too (a misplaced mode); otherwise it is listed;
- a predicted visible model mode inside the identification band that no measured mode matches
  makes the fit suspect; an invisible one is listed as not measured; a model mode just outside
  the band (within a factor ``NEAR_BAND``) beside an unmatched measured mode is a misplaced
  mode too;
- a measured mode that no single model mode matches but whose shape lies in the plane of a
  close pair of model modes (two or more within ``FREQ_TOL``) matches that pair: one pole of
  an x / y pair the record cannot split;
- a model mode in the band lies on a forced line (a harmonic of a sine drive, data.modes): the
  record drives it there and does not show its own frequency.

Further reasons for ``suspect``:

- another basin fits about as well (calibration.basins: parameters not determined);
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

from .modal_objective import pair_modes, unpaired_errors

if TYPE_CHECKING:
    from ..data.modes import MeasuredModes

FREQ_TOL = 0.03
MAC_MIN = 0.6
CLEAR_QUALITY = 0.5
#: share of the model's simulated response above which a model mode counts as visible
VISIBLE_SHARE = 0.02
#: share of the measured power above which an unmodelled measured mode makes the fit suspect
UNMODELLED_SHARE = 0.25
#: a model mode this factor outside the band may be a measured mode pushed out of it
NEAR_BAND = 1.5
FAR = 1.5
FLOOR_MARGIN = 0.01
AT_BOUND_FAR = 1.25


@dataclass(frozen=True)
class Verdict:
    """``status`` good | suspect, the ``reasons``, the ``notes`` (what was checked and found
    harmless: unmodelled and invisible modes), the noise floor and the mode rows."""

    status: str
    reasons: tuple[str, ...]
    noise_floor: float | None = None
    modes: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "reasons": list(self.reasons),
            "notes": list(self.notes),
            "noise_floor": self.noise_floor,
            "modes": [dict(m) for m in self.modes],
        }


@dataclass(frozen=True)
class ModeEvidence:
    """What the verdict compares: the measured modes and their shares of the measured power,
    the model's modes at the sensors (frequencies Hz, shapes (k, n_sensors)) and their shares
    of the simulated response (None: no simulation), and the identification band (Hz)."""

    measured: MeasuredModes
    model_freq_hz: np.ndarray
    model_shapes: np.ndarray
    measured_share: np.ndarray | None = None
    model_share: np.ndarray | None = None
    band_hz: tuple[float, float] | None = None


def _num(v: float) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def mode_table(ev: ModeEvidence) -> list[dict[str, Any]]:
    """The mode rows: one per measured mode (``pairing`` ``paired`` when it matches, else
    ``unmodelled``) with its paired model mode (0: none), error %, MAC and power share; then
    one per model mode in the band that matches no measured mode (``not measured``, with
    ``visible`` and ``predicted_share``)."""
    m = ev.measured
    u = unpaired_errors(ev.measured_share, len(m))
    p = pair_modes(m, ev.model_freq_hz, ev.model_shapes, u)
    visible = _visible(ev)
    rows: list[dict[str, Any]] = []
    matched_model: set[int] = set()
    for j, f in enumerate(m.frequency_hz):
        i = int(p.model_index[j])
        fm = float(p.model_frequency_hz[j])
        err = 100.0 * (fm / float(f) - 1.0) if i >= 0 else float("nan")
        match = i >= 0 and abs(err) <= 100 * FREQ_TOL and p.mac[j] >= MAC_MIN
        pair = _close_pair(ev, j)  # one pole for a close pair: its shape in their plane
        if pair and not match:
            match, i = True, pair[0][0]
            fm, err = float(ev.model_freq_hz[i]), 100.0 * (ev.model_freq_hz[i] / float(f) - 1.0)
        if match:
            matched_model.update([i] + [k for k, _ in pair])
        rows.append({
            "pairing": "paired" if match else "unmodelled",
            "measured_hz": float(f),
            "damping_ratio": float(m.damping_ratio[j]),
            "quality": float(m.quality[j]),
            "power_share": None if ev.measured_share is None else float(ev.measured_share[j]),
            "model_mode": i + 1,  # 0: unpaired
            "model_hz": _num(fm),
            "error_pct": _num(err),
            "mac": max(float(pair[0][1]), float(p.mac[j])) if pair else float(p.mac[j]),
            **({"close_pair": [k + 1 for k, _ in pair]} if pair else {}),
        })  # fmt: skip
    lo, hi = _band(ev)
    for i, f in enumerate(ev.model_freq_hz):
        if i in matched_model or not lo / NEAR_BAND < f < hi * NEAR_BAND:
            continue
        rows.append({
            "pairing": "not measured",
            "measured_hz": None,
            "model_mode": i + 1,
            "model_hz": float(f),
            "visible": bool(visible[i]) and lo < f < hi,
            "in_band": bool(lo < f < hi),
            "predicted_share": None if ev.model_share is None else float(ev.model_share[i]),
        })  # fmt: skip
    return rows


def _close_pair(ev: ModeEvidence, j: int) -> list[tuple[int, float]]:
    """The model modes (index, MAC of their plane) that measured mode j matches as a close
    pair: k ≥ 2 within FREQ_TOL of it whose shapes at the n > k sensors span a plane holding
    its shape (‖Q^T φ‖² / ‖φ‖² ≥ 1 − (1 − MAC_MIN)(n − k)/(n − 1), Q an orthonormal basis of
    their shapes), nearest first; [] otherwise. A symmetric structure's x / y pair, 0.1-1 % apart,
    shows in a record shorter than 1 / Δf as one pole whose shape mixes the two; either model
    shape alone then matches it poorly (Allemang, "The modal assurance criterion - twenty
    years of use and abuse", Sound and Vibration 37(8), 2003)."""
    f = float(ev.measured.frequency_hz[j])
    near = [i for i, fm in enumerate(ev.model_freq_hz) if abs(fm / f - 1.0) <= FREQ_TOL]
    if len(near) < 2:
        return []
    phi = np.asarray(ev.measured.shapes[j], dtype=float)
    A = np.asarray(ev.model_shapes, dtype=float)[near].T  # (n_sensors, len(near))
    n, k = A.shape
    if n <= k:
        return []  # as many modes as sensors: any shape lies in their span
    Q, _ = np.linalg.qr(A)
    share = float(np.sum((Q.T @ phi) ** 2) / max(float(phi @ phi), 1e-300))
    # a k-dimensional span holds k / n of a random shape: the share left outside it may be
    # only the (n - k) / (n - 1) part of what MAC_MIN leaves a single mode (k = 1: MAC_MIN)
    if share < 1.0 - (1.0 - MAC_MIN) * (n - k) / (n - 1):
        return []
    near.sort(key=lambda i: abs(np.log(ev.model_freq_hz[i] / f)))
    return [(i, share) for i in near]


def _band(ev: ModeEvidence) -> tuple[float, float]:
    """Where a visible model mode should have been identified: the band, FREQ_TOL inside its
    edges (the filter's roll-off); without a band, the range of the clear measured modes."""
    if ev.band_hz is not None:
        return ev.band_hz[0] * (1 + FREQ_TOL), ev.band_hz[1] * (1 - FREQ_TOL)
    clear = ev.measured.frequency_hz[ev.measured.quality >= CLEAR_QUALITY]
    return (float(clear.min()), float(clear.max())) if clear.size >= 2 else (np.inf, -np.inf)


def _visible(ev: ModeEvidence) -> np.ndarray:
    if ev.model_share is not None:
        return np.asarray(ev.model_share) >= VISIBLE_SHARE
    amp = np.max(np.abs(ev.model_shapes), axis=1) if np.size(ev.model_shapes) else np.zeros(0)
    return amp >= 0.2 * (float(np.max(amp)) if amp.size else 0.0)


def _pct(share: float | None) -> str:
    return "" if share is None else f", {100 * share:.3g} % of the measured power"


def mode_checks(ev: ModeEvidence) -> tuple[list[dict[str, Any]], list[str], list[str]]:
    """The mode rows, the reasons for suspect and the notes (see the module docstring)."""
    rows = mode_table(ev)
    reasons: list[str] = []
    notes: list[str] = []
    unseen = [r for r in rows if r["pairing"] == "not measured"]
    # what an unmatched measured mode may have been: a visible model mode in the band, or one
    # pushed just outside it (the sensors would have seen it in the band)
    visible_unseen = [r for r in unseen if r["visible"] or not r["in_band"]]
    seen: list[float] = []  # clear measured modes judged so far, best quality first
    cited: set[int] = set()  # model modes a reason names already
    measured = [(j, r) for j, r in enumerate(rows) if r["pairing"] != "not measured"]
    for j, r in sorted(measured, key=lambda jr: -jr[1]["quality"]):
        if r["quality"] < CLEAR_QUALITY or any(
            abs(r["measured_hz"] / f - 1.0) <= FREQ_TOL for f in seen
        ):
            continue  # unclear, or a near-duplicate of a clearer measured mode
        seen.append(r["measured_hz"])
        if r["pairing"] == "paired":
            continue
        what = f"measured mode {j + 1} at {r['measured_hz']:.4g} Hz"
        if r["model_mode"] >= 1:
            near = (f"nearest model mode {r['model_mode']} at {r['model_hz']:.4g} Hz, "
                    f"{r['error_pct']:+.1f} %, MAC {r['mac']:.2f}")  # fmt: skip
        else:
            near = "no model mode paired"
        share = r["power_share"]
        if share is not None and share >= UNMODELLED_SHARE:
            reasons.append(f"{what} has no partner in the model ({near}{_pct(share)}): the model "
                           "misses a mode that carries much of the response")  # fmt: skip
        elif visible_unseen:
            o = min(visible_unseen, key=lambda u: abs(np.log(u["model_hz"] / r["measured_hz"])))
            cited.add(o["model_mode"])
            where = "predicted visible" if o["in_band"] else "just outside the band"
            reasons.append(f"{what} has no partner in the model ({near}) while model mode "
                           f"{o['model_mode']} at {o['model_hz']:.4g} Hz, {where}, was "
                           "not measured: a mode is probably misplaced")  # fmt: skip
        else:
            notes.append(f"{what} is unmodelled: no model mode matches it ({near}"
                         f"{_pct(share)}); the model has no such mode (torsion, out-of-plane, "
                         "a sensor's mount?)")  # fmt: skip
    for o in unseen:
        if not o["in_band"]:
            continue  # named above if a measured mode lacks it; otherwise beyond the logs
        share = o["predicted_share"]
        amount = "" if share is None else f" ({100 * share:.3g} % of the simulated response)"
        if o["visible"] and o["model_mode"] not in cited:
            reasons.append(f"model mode {o['model_mode']} at {o['model_hz']:.4g} Hz is predicted "
                           f"visible at these sensors{amount} but was not measured")  # fmt: skip
        elif not o["visible"]:
            notes.append(f"model mode {o['model_mode']} at {o['model_hz']:.4g} Hz was not "
                         f"measured; the model predicts it invisible here{amount}")  # fmt: skip
    return rows, reasons, notes


def forced_on_modes(ev: ModeEvidence) -> list[str]:
    """A model mode in the band within FREQ_TOL of a forced line (a harmonic of a sine drive):
    the record drives the structure at the line there, so its response near the mode says
    little of the mode's own frequency, and a fit to it is pulled to the line."""
    out = []
    lo, hi = _band(ev)
    for line in getattr(ev.measured, "forced", ()) or ():
        fl = float(line["frequency_hz"])
        for i, f in enumerate(ev.model_freq_hz):
            if lo < f < hi and abs(f / fl - 1.0) <= FREQ_TOL:
                out.append(f"model mode {i + 1} at {f:.4g} Hz lies on the forced line at "
                           f"{fl:.4g} Hz ({line.get('reason', 'forced')}): the record drives it "
                           "there, so it does not show the mode's own frequency")  # fmt: skip
    return out


def judge(
    *,
    objective: float,
    waveform: bool,
    at_bound: Sequence[str],
    noise_floor: float | None,
    modes: ModeEvidence | None,
    ok: bool = True,
    basins: Sequence[str] = (),
) -> Verdict:
    """The verdict of a finished fit (see the module docstring); ``waveform``: the metric
    compares waveforms (the only objective the noise floor bounds); ``basins``: the reasons
    of calibration.basins (another basin fits as well)."""
    reasons: list[str] = []
    if not ok:
        reasons.append("the fit did not finish with a valid simulation")
    rows: list[dict[str, Any]] = []
    notes: list[str] = []
    if modes is not None and modes.measured.frequency_hz.size:
        rows, why, notes = mode_checks(modes)
        reasons += why
    if modes is not None:
        reasons += forced_on_modes(modes)
    reasons += list(basins)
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
    return Verdict("suspect" if reasons else "good", tuple(reasons), floor, tuple(rows),
                   tuple(notes))  # fmt: skip
