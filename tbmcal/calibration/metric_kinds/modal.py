"""Metric ``modal``: the modes identified in the logs against the model's (see
:mod:`tbmcal.calibration.modal_objective`); needs no excitation.

``targets.modal``: ``band_hz`` [lo, hi] (default: the filter's band, else 0 .. 0.8 × Nyquist)
and ``output_only`` (identify without the measured excitation; default false).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..._spec import Kind, option
from ...exceptions import FitWarning
from ..targets import Band, MeasuredIO, ModelMetric, Targets, band

if TYPE_CHECKING:
    from ...data.modes import MeasuredModes
    from ..condition import Condition
    from ..modal_objective import ModalObjective


@dataclass(frozen=True, kw_only=True)
class ModalOptions:
    """``targets.modal``: the identification band (Hz) and whether to ignore the excitation."""

    band_hz: Band | None = option(None, band)
    output_only: bool = option(False, Kind.BOOL)


@dataclass(frozen=True, kw_only=True)
class ModalTargets(Targets):
    """``targets:`` of metric modal."""

    modal: ModalOptions = option(kind=ModalOptions, factory=ModalOptions)

    @property
    def band_hz(self) -> Band | None:
        return self.modal.band_hz

    @property
    def output_only(self) -> bool:
        return self.modal.output_only


def condition_modes(io: MeasuredIO, *, output_only: bool = False) -> MeasuredModes:
    """The modes identified in a condition's logs within its band (input-output when the
    excitation is measured, unless output_only). Forced lines are not among them (the measured
    excitation tells them even output-only); what the identification warns of (channels not
    aligned, close pairs, the forced lines left out) is a FitWarning."""
    from ...data.modes import identify_modes

    excitation = io.u if io.u.shape[0] > 0 else None
    modes = identify_modes(
        io.y,
        io.fs,
        sensors=[s.name for s in io.sensors],
        inputs=None if output_only else excitation,
        excitation=excitation,
        fmin=io.band_hz[0],
        fmax=io.band_hz[1],
    )
    notes = list(modes.warnings)
    if modes.forced:
        notes.append(forced_note(modes))
    for note in notes:  # one place: the same note from the objective and the verdict shows once
        warnings.warn(f"measured modes: {note}", FitWarning, stacklevel=1)
    return modes


def forced_note(modes: MeasuredModes) -> str:
    """One line naming the forced lines that are not modes."""
    lines = "; ".join(f"{f['frequency_hz']:.4g} Hz ({f['reason']})" for f in modes.forced)
    return f"forced lines, not modes: {lines}"


class ModalMetric(ModelMetric):
    """The identified modes against the model's, scored on the linear model."""

    def wants_excitation(self) -> bool:
        return False  # the logs' modes alone: nothing is simulated

    def jackknife_intervals(self) -> bool:
        return True

    def build(
        self, conditions: Sequence[Condition], ios: Sequence[MeasuredIO], targets: Targets
    ) -> ModalObjective:
        return build(conditions, ios, targets)


def build(
    conditions: Sequence[Condition], ios: Sequence[MeasuredIO], targets: Targets
) -> ModalObjective:
    """The modal objective on the modes identified in each condition's logs."""
    modes = [condition_modes(io, output_only=targets.output_only) for io in ios]
    return objective_on(conditions, ios, modes, targets)


def objective_on(
    conditions: Sequence[Condition],
    ios: Sequence[MeasuredIO],
    modes: Sequence[MeasuredModes],
    targets: Targets,
) -> ModalObjective:
    """The modal objective on given measured modes of each condition's logs (their power
    shares of the logs set what leaving one unpaired costs)."""
    from ..modal_objective import ModalObjective
    from ..mode_power import mode_shares

    shares = [mode_shares(io.y, io.fs, m.frequency_hz, m.shapes, io.band_hz)
              for io, m in zip(ios, modes, strict=True)]  # fmt: skip
    return ModalObjective(conditions, modes, [io.sensors for io in ios], targets, shares)


METRIC = ModalMetric(name="modal", targets=ModalTargets)
