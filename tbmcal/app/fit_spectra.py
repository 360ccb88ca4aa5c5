"""What the report's modal figures draw, computed where the problem is at hand: frf.csv (the
measured H1 against the model's FRF before and after the fit) and mac.csv (the MAC of every
measured mode against every model mode of the calibrated model).

frf.csv: ``f_hz, sensor, input, measured_abs, before_abs, after_abs, coherence`` (long form,
|H| in the sensor's SI unit per the input's; on the FRF band where the coherence is usable);
written when every excitation of the first condition is measured. mac.csv: ``measured_mode,
measured_hz, model_mode, model_hz, mac``; written when the logs yield modes. Neither is
needed to judge a fit: a condition that cannot give them writes none (the report then leaves
the figure out).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .._io import atomic_write_text
from ..exceptions import ConfigError, DataError
from ..rundir_schema import FRF_CSV, MAC_CSV
from .fit_problem import Problem

if TYPE_CHECKING:
    from ..model import Model

__all__ = ["frf_frame", "mac_frame", "write_spectra"]


def frf_frame(problem: Problem, best: Mapping[str, float]) -> pd.DataFrame | None:
    """The first condition's measured FRF and the model's before (the config's values) and
    after (``best``: targets by model name), or None without a measured excitation."""
    from .model_metrics import _stand_in, model_objective

    sc, obj = problem.scenarios[0], problem.objective
    if sc.measurement is None or not sc.measured_inputs()[0]:
        return None
    frf = model_objective([sc], obj.conditions[:1], _stand_in("frf", obj.targets))
    c, d = frf.conditions[0], frf.data[0]
    H = {}
    for name, values in (("before", {}), ("after", dict(best))):
        model, scale = c.make_model(values)
        H[name] = np.abs(frf.model_frf(c, d, model, scale))
    rows = []
    for i, s in enumerate(d.sensors):
        for j, u in enumerate(d.inputs):
            rows.append(pd.DataFrame({
                "f_hz": d.frf.f, "sensor": s.name, "input": u.label,
                "measured_abs": np.abs(d.frf.H[:, i, j]), "before_abs": H["before"][:, i, j],
                "after_abs": H["after"][:, i, j], "coherence": d.frf.coherence[:, i],
            }))  # fmt: skip
    return pd.concat(rows, ignore_index=True) if rows else None


def mac_frame(
    problem: Problem, best: Mapping[str, float], model: Model | None = None
) -> pd.DataFrame | None:
    """MAC of each mode identified in the first condition's logs against each flexible mode
    of the calibrated model (``model``, else built from ``best``) at the same sensors, or None
    when the logs yield no mode."""
    from ..calibration.metric_kinds.modal import condition_modes
    from ..calibration.modal_objective import mac, model_modes_at
    from .model_metrics import measured_io

    sc, targets = problem.scenarios[0], problem.objective.targets
    if sc.measurement is None or not sc.measured_sensors()[0]:
        return None
    io = measured_io(sc, targets.band_hz)
    with warnings.catch_warnings():  # the verdict has said what the identification warns of
        warnings.simplefilter("ignore")
        measured = condition_modes(io, output_only=targets.output_only)
    if not len(measured.frequency_hz):
        return None
    model = model if model is not None else sc.model_for(dict(best))[0]
    freqs, shapes = model_modes_at(model, io.sensors)
    m = mac(measured.shapes, shapes)
    fmeas = measured.frequency_hz
    rows = [(i + 1, float(fi), k + 1, float(fk), float(m[i, k]))
            for i, fi in enumerate(fmeas) for k, fk in enumerate(freqs)]  # fmt: skip
    return pd.DataFrame(rows, columns=["measured_mode", "measured_hz", "model_mode", "model_hz",
                                       "mac"])  # fmt: skip


def write_spectra(
    problem: Problem, run_dir: Path, best: Mapping[str, float], model: Model | None = None
) -> list[str]:
    """Write frf.csv and mac.csv where the logs give them (``model``: the calibrated model of
    the first scenario, if built already); the names written."""
    written = []
    for name in (FRF_CSV, MAC_CSV):
        (run_dir / name).unlink(missing_ok=True)
        try:
            frame = frf_frame(problem, best) if name == FRF_CSV else mac_frame(problem, best, model)
        except (ConfigError, DataError, ValueError, np.linalg.LinAlgError):
            frame = None  # a figure's data: never the reason a fit fails
        if frame is not None and len(frame):
            atomic_write_text(run_dir / name, frame.to_csv(index=False, float_format="%.6g"))
            written.append(name)
    return written
