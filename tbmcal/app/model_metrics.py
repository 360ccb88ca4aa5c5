"""The logs seen as a linear system: measured FRFs and modes, and the objectives built on them.

Used by a fit for a model metric (``targets.metric: frf | modal``), for the smooth first stage of
``auto`` and for the verdict's mode check. Every measured signal here is what the fit compares:
sensors in SI with sign and alignment, the configured filter applied, cut to the segment.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..calibration.comparison import LogComparison
from ..calibration.metric_kinds import METRICS, MeasuredIO, Targets
from ..calibration.metric_kinds.modal import condition_modes
from ..calibration.objective import Condition
from ..exceptions import ConfigError
from .scenario import Scenario

if TYPE_CHECKING:
    from ..calibration.verdict import Verdict
    from ..model import Model


def measured_io(sc: Scenario, band_hz: tuple[float, float] | None = None) -> MeasuredIO:
    """The compared sensors and the measured excitation of a scenario on its segment, filtered
    as the fit compares them (calibration.comparison.LogComparison)."""
    m = sc.measurement
    if m is None:
        raise ConfigError("needs a measurement log", key="measurement")
    names, y = sc.measured_sensors()
    if not names:
        raise ConfigError("no sensor has a 'channel' to compare with the log", key="sensors")
    loads, u = sc.measured_inputs()
    by_name = {s.name: s for s in sc.sensors}
    return LogComparison(m).io([by_name[n] for n in names], y, loads, u, band_hz)


def model_objective(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> Any:
    """The objective of a model metric (``targets.kind.build``) on each scenario's logs."""
    kind = targets.kind
    if not kind.model:
        raise ValueError(f"metric {targets.metric} is not a model metric")
    return kind.build(conditions, [measured_io(sc, targets.band_hz) for sc in scenarios], targets)


def smooth_objectives(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> list[Any]:
    """The smooth stand-ins for a waveform or PSD target that ``auto`` searches globally first:
    the FRF distance when every condition measures its excitation, and the identified modes
    when any can be identified. Their optima can disagree where the model's form cannot fit
    the data (the shake table's FRF antiresonances): the target decides among the candidates
    of both. None for published values."""
    names = targets.kind.smooth_stand_ins()
    if not names or any(sc.measurement is None for sc in scenarios):
        return []
    out = []
    if "frf" in names and all(sc.measured_inputs()[0] for sc in scenarios):
        out.append(model_objective(scenarios, conditions, _stand_in("frf", targets)))
    modal = modal_stand_in(scenarios, conditions, targets)
    return out + ([modal] if modal is not None else [])


def _stand_in(name: str, targets: Targets) -> Targets:
    return METRICS[name].targets(metric=name, error="relative_rms", weights=targets.weights)


def modal_stand_in(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> Any:
    """The identified modes as an objective for a waveform or PSD target (None when no mode
    can be identified, or for published values)."""
    no_log = any(sc.measurement is None for sc in scenarios)
    if "modal" not in targets.kind.smooth_stand_ins() or no_log:
        return None
    try:
        return model_objective(scenarios, conditions, _stand_in("modal", targets))
    except (ConfigError, ValueError):
        return None


def noise_floor(
    scenarios: Sequence[Scenario], residuals: Sequence[np.ndarray], targets: Targets
) -> float | None:
    """The waveform objective the logs' noise alone would leave, from the fit's residuals
    (measured − simulated, per condition (n_sensors, n)): the part of each residual that the
    measured excitation does not explain linearly (1 − γ² of residual vs excitation, Ljung's
    residual-input test in the frequency domain) is noise; the rest is model error. None when
    some condition's excitation is not measured."""
    from ..calibration.frf import estimate_frf
    from ..calibration.frf_objective import default_nperseg
    from ..calibration.objective import combine_errors

    floors, weights = [], []
    for sc, r in zip(scenarios, residuals, strict=True):
        io = measured_io(sc) if sc.measurement is not None else None
        if io is None or not io.inputs:
            return None
        est = estimate_frf(r, io.u, io.fs, nperseg=default_nperseg(r.shape[1], io.fs))
        explained = np.sum(est.coherence * est.Syy, axis=0) / np.sum(est.Syy, axis=0)
        nrmse = np.sqrt(np.mean(r**2, axis=1) / np.mean(io.y**2, axis=1))
        floors.append(nrmse * np.sqrt(1.0 - explained))
        weights += [targets.weights.get(s.name, 1.0) for s in io.sensors]
    return combine_errors(np.concatenate(floors), np.array(weights), targets.error)


def judge_fit(
    scenarios: Sequence[Scenario],
    targets: Targets,
    model: Model,
    objective: float,
    at_bound: Sequence[str],
    ok: bool,
    floor: float | None = None,
    simulated: Mapping[str, np.ndarray] | None = None,
    basins: Sequence[str] = (),
) -> Verdict:
    """The verdict of a fit whose best model is ``model`` (modes: the first condition's);
    ``floor``: the waveform's noise floor (:func:`noise_floor`), None where not known;
    ``simulated``: the first condition's compared simulated signal per sensor name at the best
    point (what the model predicts visible); ``basins``: reasons of calibration.basins."""
    from ..calibration.modal_objective import model_modes_at
    from ..calibration.mode_power import mode_shares
    from ..calibration.verdict import ModeEvidence, judge

    evidence = None
    sc = scenarios[0]
    if sc.measurement is not None and sc.measured_sensors()[0]:
        io = measured_io(sc, targets.band_hz)
        freqs, shapes = model_modes_at(model, io.sensors)
        try:
            measured = condition_modes(io, output_only=targets.output_only)
        except (ValueError, np.linalg.LinAlgError):
            measured = None
        if measured is not None:
            names = [s.name for s in io.sensors]
            meas_share = mode_shares(io.y, io.fs, measured.frequency_hz, measured.shapes,
                                     io.band_hz)  # fmt: skip
            model_share = None
            if simulated is not None and all(n in simulated for n in names):
                y_sim = np.vstack([simulated[n] for n in names])
                model_share = mode_shares(y_sim, io.fs, freqs, shapes, io.band_hz)
            evidence = ModeEvidence(measured, freqs, shapes, meas_share, model_share,
                                    io.band_hz)  # fmt: skip
    return judge(objective=objective, waveform=targets.kind.has_noise_floor(), at_bound=at_bound,
                 noise_floor=floor, modes=evidence, ok=ok, basins=basins)  # fmt: skip
