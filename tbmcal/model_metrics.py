"""The logs seen as a linear system: measured FRFs and modes, and the objectives built on them.

Used by a fit for ``targets.metric: frf | modal``, for the smooth first stage of ``auto`` and for
the verdict's mode check. Every measured signal here is what the fit compares: sensors in SI with
sign and alignment, the configured filter applied, cut to the segment.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from .calibration.frf_objective import FrfData, FrfObjective, measured_frf
from .calibration.objective import Condition, Targets
from .config import Scenario
from .exceptions import ConfigError
from .simulation import Load, Sensor

if TYPE_CHECKING:
    from .calibration.modal_objective import ModalObjective
    from .calibration.verdict import Verdict
    from .data.modes import MeasuredModes
    from .model import Model


@dataclass(frozen=True)
class MeasuredIO:
    """Sensor signals y (n_sensors, n) and measured excitation u (n_inputs, n) at fs Hz."""

    sensors: tuple[Sensor, ...]
    y: np.ndarray
    inputs: tuple[Load, ...]
    u: np.ndarray
    fs: float
    band_hz: tuple[float, float]


def measured_io(sc: Scenario, band_hz: tuple[float, float] | None = None) -> MeasuredIO:
    """The compared sensors and the measured excitation of a scenario on its segment."""
    m = sc.measurement
    if m is None:
        raise ConfigError("needs a measurement log", key="measurement")
    names, y = sc.measured_sensors()
    if not names:
        raise ConfigError("no sensor has a 'channel' to compare with the log", key="sensors")
    loads, u = sc.measured_inputs()
    seg = slice(m.segment.start - m.simulation.start, m.segment.stop - m.simulation.start)
    y = m.bandpass(y, m.fs)[:, seg]
    u = m.bandpass(u, m.fs)[:, seg] if loads else np.zeros((0, y.shape[1]))
    by_name = {s.name: s for s in sc.sensors}
    flt = m.spec.filter
    band = band_hz or (flt.highpass_hz or 0.0, flt.lowpass_hz or 0.8 * 0.5 * m.fs)
    return MeasuredIO(tuple(by_name[n] for n in names), y, tuple(loads), u, m.fs, band)


def condition_modes(io: MeasuredIO, *, output_only: bool = False) -> MeasuredModes:
    """The modes identified in a condition's logs (input-output when the excitation is
    measured, unless output_only)."""
    from .data.modes import identify_modes

    use_inputs = io.u.shape[0] > 0 and not output_only
    return identify_modes(
        io.y,
        io.fs,
        sensors=[s.name for s in io.sensors],
        inputs=io.u if use_inputs else None,
        fmin=io.band_hz[0],
        fmax=io.band_hz[1],
    )


def frf_objective(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> FrfObjective:
    """The ``frf`` objective; a ConfigError names targets.metric when nothing measures the
    excitation."""
    data = []
    for sc in scenarios:
        io = measured_io(sc, targets.band_hz)
        if not io.inputs:
            raise ConfigError(
                "metric frf needs a measured excitation: an excitation entry with a log "
                "'channel' (a force, or a base acceleration)",
                key="targets.metric",
            )
        est, w = measured_frf(io.y, io.u, io.fs, io.band_hz, nperseg=targets.nperseg)
        if est.f.size < 4:
            raise ConfigError(f"the band {io.band_hz[0]:g}-{io.band_hz[1]:g} Hz holds "
                              f"{est.f.size} FRF bins", key="targets.frf.band_hz")  # fmt: skip
        data.append(FrfData(est, w, io.inputs, io.sensors))
    return FrfObjective(conditions, data, targets)


def modal_objective(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> ModalObjective:
    """The ``modal`` objective on the modes identified in each condition's logs."""
    from .calibration.modal_objective import ModalObjective

    ios = [measured_io(sc, targets.band_hz) for sc in scenarios]
    modes = [condition_modes(io, output_only=targets.output_only) for io in ios]
    return ModalObjective(conditions, modes, [io.sensors for io in ios], targets)


def smooth_objectives(
    scenarios: Sequence[Scenario], conditions: Sequence[Condition], targets: Targets
) -> list[FrfObjective | ModalObjective]:
    """The smooth stand-ins for a waveform or PSD target that ``auto`` searches globally first:
    the FRF distance when every condition measures its excitation, and the identified modes
    when any can be identified. Their optima can disagree where the model's form cannot fit
    the data (the shake table's FRF antiresonances): the target decides among the candidates
    of both. None for published values."""
    if targets.metric not in ("waveform", "psd_bands") or any(
        sc.measurement is None for sc in scenarios
    ):
        return []
    smooth = replace(targets, error="relative_rms", weights=targets.weights)
    out: list[FrfObjective | ModalObjective] = []
    if all(sc.measured_inputs()[0] for sc in scenarios):
        out.append(frf_objective(scenarios, conditions, replace(smooth, metric="frf")))
    try:
        out.append(modal_objective(scenarios, conditions, replace(smooth, metric="modal")))
    except (ConfigError, ValueError):
        pass
    return out


def noise_floor(
    scenarios: Sequence[Scenario], residuals: Sequence[np.ndarray], targets: Targets
) -> float | None:
    """The waveform objective the logs' noise alone would leave, from the fit's residuals
    (measured − simulated, per condition (n_sensors, n)): the part of each residual that the
    measured excitation does not explain linearly (1 − γ² of residual vs excitation, Ljung's
    residual-input test in the frequency domain) is noise; the rest is model error. None when
    some condition's excitation is not measured."""
    from .calibration.frf import estimate_frf
    from .calibration.frf_objective import default_nperseg
    from .calibration.objective import combine_errors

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
    residuals: Sequence[np.ndarray] | None = None,
) -> Verdict:
    """The verdict of a fit whose best model is ``model`` (modes: the first condition's);
    ``residuals``: measured − simulated per condition, for the waveform noise floor."""
    from .calibration.modal_objective import model_modes_at
    from .calibration.verdict import judge

    measured = freqs = shapes = None
    floor = None
    sc = scenarios[0]
    if sc.measurement is not None and sc.measured_sensors()[0]:
        io = measured_io(sc, targets.band_hz)
        try:
            measured = condition_modes(io, output_only=targets.output_only)
        except (ValueError, np.linalg.LinAlgError):
            measured = None
        freqs, shapes = model_modes_at(model, io.sensors)
        if targets.metric == "waveform" and residuals is not None:
            floor = noise_floor(scenarios, residuals, targets)
    return judge(objective=objective, metric=targets.metric, at_bound=at_bound,
                 noise_floor=floor, measured=measured, model_freq_hz=freqs,
                 model_shapes=shapes, ok=ok)  # fmt: skip
