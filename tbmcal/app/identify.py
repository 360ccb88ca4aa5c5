"""``tbmcal identify``: the modes the measured logs contain (frequencies, damping, shapes).

The measured sensor signals are taken as the fit takes them (the measurement's simulation
window, the configured filter, then the segment). With an excitation read from the log (a
force or base-acceleration channel) and not ``output_only`` the identification is input-output
(PO-MOESP), else output-only (SSI-cov); see :mod:`tbmcal.data.modes`. A config whose
``measurement`` is a list identifies one condition (``condition``, 1-based, default 1).
A measured excitation also serves an output-only identification: it tells forced lines (the
drive's line and its harmonics, listed apart from the modes) and channel lags; see
:func:`tbmcal.data.modes.identify_modes` for these rules and the warnings.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import atomic_write_text
from ..calibration.comparison import LogComparison
from ..config import Config, load_config
from ..data.modes import MeasuredModes, identify_modes
from ..exceptions import ConfigError, DataError
from . import commands
from .scenario import build_scenario


def identify(
    config: str | Path | Config,
    *,
    out: str | Path | None = None,
    output_only: bool = False,
    fmin: float | None = None,
    fmax: float | None = None,
    write: bool = True,
    condition: int | None = None,
) -> MeasuredModes:
    """Identify the measured modes; writes ``measured_modes.csv`` in the run directory.

    fmin/fmax (Hz): the band of modes reported; default the measurement filter's band
    (``measurement.filter``) where set, else 0 .. 0.8 × Nyquist.
    """
    cfg = config if isinstance(config, Config) else load_config(config)
    c = commands.condition(cfg, condition)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the model's time step does not matter here
        sc = build_scenario(c)
    m = sc.measurement
    if m is None:
        raise ConfigError("identify needs a measurement (a log)", key="measurement", file=c.file)
    try:
        names, y = sc.measured_sensors()
        if not names:
            raise ConfigError("no sensor has a 'channel' to read from the log", key="sensors")
        loads, u = sc.measured_inputs()
    except (ConfigError, DataError) as exc:
        raise exc.located(file=c.file) from None
    fs = float(m.fs)
    flt = m.spec.filter
    lo = float(fmin) if fmin is not None else float(flt.highpass_hz or 0.0)
    hi = float(fmax) if fmax is not None else float(flt.lowpass_hz or 0.4 * fs)
    if not 0 <= lo < hi:
        key = "--fmin" if fmin is not None or fmax is not None else "measurement.filter"
        raise ConfigError(f"the band needs 0 <= fmin < fmax, got {lo:g} .. {hi:g} Hz", key=key,
                          file=c.file)  # fmt: skip
    if hi > 0.5 * fs:
        raise ConfigError(
            f"fmax {hi:g} Hz is above the log's Nyquist frequency {0.5 * fs:g} Hz",
            key="--fmax",
            file=c.file,
        )
    log = LogComparison(m)  # filtered and cut to the segment as a fit compares them
    y = log.measured(y)
    # the same filter keeps the input-output relation; output-only, the measured excitation
    # still tells forced lines and channel lags
    excitation = log.measured(u) if u.size else None
    inputs = None if output_only else excitation
    try:
        modes = identify_modes(
            y, fs, sensors=names, inputs=inputs, excitation=excitation, fmin=lo, fmax=hi
        )
    except DataError as exc:
        raise exc.located(file=c.file) from None
    if write:
        run_dir = cfg.run_dir(str(out) if out else None)
        buf = io.StringIO()
        measured_modes_frame(modes).to_csv(buf, index=False, float_format="%.9g")
        atomic_write_text(run_dir / "measured_modes.csv", buf.getvalue())
    return modes


def measured_modes_frame(modes: MeasuredModes) -> pd.DataFrame:
    """index, kind, frequency_hz, damping_ratio, quality, method, then shape_<sensor> per
    sensor: one row per mode (kind ``mode``, index 1 … m) and per forced line (kind
    ``forced``, no index, no shape), ascending in frequency."""
    n, nf = len(modes), len(modes.forced)
    cols: dict[str, Any] = {
        "index": pd.array([*range(1, n + 1), *[None] * nf], dtype="Int64"),
        "kind": ["mode"] * n + ["forced"] * nf,
        "frequency_hz": [*modes.frequency_hz, *(f["frequency_hz"] for f in modes.forced)],
        "damping_ratio": [*modes.damping_ratio, *(f["damping_ratio"] for f in modes.forced)],
        "quality": [*modes.quality, *(f["quality"] for f in modes.forced)],
        "method": [modes.method] * (n + nf),
    }
    for j, s in enumerate(modes.sensors):
        cols[f"shape_{s}"] = [*modes.shapes[:, j], *[np.nan] * nf]
    frame = pd.DataFrame(cols)
    return frame.sort_values("frequency_hz", kind="stable").reset_index(drop=True)
