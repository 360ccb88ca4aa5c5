"""drift_frame on hand-made fit summaries: the z-score, log space, the fallbacks, drift_min_pct."""

from __future__ import annotations

import math

import numpy as np
import pytest
from batch_logs import day_log

from tbmcal.app.batch_tables import Z_95, drift_frame, parameter_sigma, plot_drift
from tbmcal.config import Config
from tbmcal.exceptions import ConfigError

BOUNDS = [1e8, 1e10]


def _param(value, *, std=None, interval=None, scale="log", one_sided=None, fixed=False):
    p = {"value": value, "bounds": BOUNDS, "scale": scale, "fixed": fixed}
    if std is not None:
        p["std"] = std
    if interval is not None:
        p["interval_95"] = list(interval)
    if one_sided is not None:
        p["one_sided"] = one_sided
    return p


def _log(day: int, params: dict, unit_std: dict | None = None, result: str = "ok"):
    summary: dict = {"parameters": params}
    if unit_std is not None:
        summary["identifiability"] = {"unit_std": unit_std}
    return day_log(day, summary, result, result)


def _row(df, log_day: int, name: str):
    r = df[(df["log"] == f"2026-12-{log_day:02d}T0800_log.csv") & (df["parameter"] == name)]
    assert len(r) == 1
    return r.iloc[0]


def test_z_in_log_space_from_std():
    # 1 % std on both, a 5 % drop: z = ln(0.95) / hypot(0.01, 0.01)
    logs = [
        _log(1, {"k": _param(1e9, std=1e7)}),
        _log(2, {"k": _param(0.95e9, std=0.95e7)}),
        _log(3, {"k": _param(1.01e9, std=1.01e7)}),
    ]
    df = drift_frame(logs, logs[0].name)
    for col in ("z", "lower", "upper", "reference_lower", "reference_upper", "interval_source"):
        assert col in df.columns
    ref = _row(df, 1, "k")
    assert math.isnan(ref["z"]) and not ref["flagged"]
    r = _row(df, 2, "k")
    assert r["z"] == pytest.approx(math.log(0.95) / math.hypot(0.01, 0.01))
    assert r["flagged"] and r["change_pct"] == pytest.approx(-5.0)
    assert r["interval_source"] == "std"
    assert r["lower"] == pytest.approx(0.95e9 * math.exp(-Z_95 * 0.01))
    assert r["upper"] == pytest.approx(0.95e9 * math.exp(Z_95 * 0.01))
    assert r["reference_lower"] == pytest.approx(1e9 * math.exp(-Z_95 * 0.01))
    small = _row(df, 3, "k")  # +1 %: z ≈ 0.70, inside the combined interval
    assert small["z"] == pytest.approx(math.log(1.01) / math.hypot(0.01, 0.01))
    assert not small["flagged"]


def test_interval_95_log_width_and_linear_half_width():
    # log scale: sigma from the log width of the interval; linear: from the half-width
    lo, hi = 1e9 * math.exp(-Z_95 * 0.02), 1e9 * math.exp(Z_95 * 0.02)
    p = _param(1e9, interval=(lo, hi))
    assert parameter_sigma(p) == pytest.approx((lo, hi, 0.02, "interval_95"))
    q = _param(2.0, interval=(1.9, 2.1), scale="linear")
    lower, upper, sigma, src = parameter_sigma(q)
    assert (lower, upper, src) == (1.9, 2.1, "interval_95")
    assert sigma == pytest.approx(0.1 / Z_95)
    # std wins over the interval on a linear scale; a given interval is kept as the columns
    lower, upper, sigma, src = parameter_sigma(_param(2.0, std=0.2, interval=(1.9, 2.1),
                                                      scale="linear"))  # fmt: skip
    assert (lower, upper, sigma, src) == (1.9, 2.1, 0.2, "std")
    # a one-sided interval (at a bound) is not used for a log-width sigma when std is known
    lower, upper, sigma, src = parameter_sigma(
        _param(1e8, std=2e6, interval=(1e8, 1.1e8), one_sided=True)
    )
    assert src == "std" and sigma == pytest.approx(0.02) and (lower, upper) == (1e8, 1.1e8)


def test_linear_parameter_z_in_si():
    logs = [
        _log(1, {"c": _param(2.0, std=0.03, scale="linear")}),
        _log(2, {"c": _param(2.1, std=0.04, scale="linear")}),
    ]
    r = _row(drift_frame(logs, logs[0].name), 2, "c")
    assert r["z"] == pytest.approx(0.1 / 0.05)
    assert not r["flagged"]  # z = 2: beyond the combined 95 % intervals, within drift_z = 3
    assert _row(drift_frame(logs, logs[0].name, drift_z=1.96), 2, "c")["flagged"]


def test_fallback_to_the_identifiability_band():
    # an old run directory: no std, no interval; unit_std mapped through the bounds
    u = 0.01
    sigma = u * math.log(BOUNDS[1] / BOUNDS[0])
    logs = [
        _log(1, {"k": _param(1e9)}, unit_std={"k": u}),
        _log(2, {"k": _param(1.1e9)}, unit_std={"k": u}),
    ]
    df = drift_frame(logs, logs[0].name)
    r = _row(df, 2, "k")
    assert r["interval_source"] == "identifiability"
    assert r["z"] == pytest.approx(math.log(1.1) / (math.sqrt(2) * sigma))
    assert r["lower"] == pytest.approx(1.1e9 * math.exp(-Z_95 * sigma))
    assert r["flagged"] == (abs(r["z"]) > 3.0)


def test_no_interval_flags_only_on_drift_min_pct():
    logs = [_log(1, {"k": _param(1e9)}), _log(2, {"k": _param(0.8e9)})]
    r = _row(drift_frame(logs, logs[0].name), 2, "k")
    assert math.isnan(r["z"]) and math.isnan(r["lower"]) and not r["flagged"]
    assert r["interval_source"] == ""
    assert _row(drift_frame(logs, logs[0].name, 10.0), 2, "k")["flagged"]
    assert not _row(drift_frame(logs, logs[0].name, 25.0), 2, "k")["flagged"]


def test_drift_min_pct_gates_a_significant_change():
    # a 3 % change with 0.5 % stds: z ≈ -4.3, flagged unless the minimum is above 3 %
    logs = [
        _log(1, {"k": _param(1e9, std=5e6), "m": _param(1e9, std=5e6)}),
        _log(2, {"k": _param(0.97e9, std=4.85e6), "m": _param(1.0e9, std=5e6)}),
    ]
    df = drift_frame(logs, logs[0].name)
    assert _row(df, 2, "k")["z"] < -Z_95 and _row(df, 2, "k")["flagged"]
    assert not _row(df, 2, "m")["flagged"]  # the other parameter, unchanged
    assert drift_frame(logs, logs[0].name, 2.9).query("flagged")["parameter"].tolist() == ["k"]
    assert not drift_frame(logs, logs[0].name, 3.5)["flagged"].any()


def test_fixed_parameters_failed_logs_and_reference_order():
    logs = [
        _log(1, {"k": _param(1e9, std=1e7), "f": _param(1.0, fixed=True)}),
        _log(2, {"k": _param(0.9e9, std=1e7)}, result="failed"),
        _log(3, {"k": _param(1.2e9, std=1e7)}),
    ]
    df = drift_frame(logs, logs[2].name)  # the later log as the reference
    assert set(df["parameter"]) == {"k"}
    assert list(df["log"]) == [logs[0].name, logs[2].name]  # time order, failed log left out
    r = _row(df, 1, "k")
    assert r["reference"] == 1.2e9 and r["flagged"]
    assert drift_frame([], None).empty


def test_plot_draws_intervals_and_missing_ones(tmp_path):
    logs = [
        _log(1, {"k": _param(1e9, std=1e7), "c": _param(2.0, scale="linear")}),
        _log(2, {"k": _param(0.9e9, std=1e7), "c": _param(2.1, scale="linear")}),
    ]
    df = drift_frame(logs, logs[0].name)
    assert np.isnan(df[df["parameter"] == "c"]["lower"]).all()
    plot_drift(df, tmp_path / "drift.png")
    assert (tmp_path / "drift.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _cfg(batch: dict) -> Config:
    return Config({"name": "x", "batch": batch}, None, "0")


def test_threshold_pct_is_a_deprecated_alias():
    from tbmcal.app.batch_worker import _options

    assert _options(_cfg({}), {}).drift_min_pct == 0.0
    assert _options(_cfg({}), {}).drift_z == 3.0
    assert _options(_cfg({"drift_z": 1.96}), {}).drift_z == 1.96
    with pytest.raises(ConfigError, match="batch.drift_z"):
        _options(_cfg({"drift_z": 0}), {})
    assert _options(_cfg({"drift_min_pct": 4}), {}).drift_min_pct == 4.0
    with pytest.warns(FutureWarning, match="drift_min_pct"):
        assert _options(_cfg({"threshold_pct": 7}), {}).drift_min_pct == 7.0
    with pytest.raises(ConfigError, match="drift_min_pct only"):
        _options(_cfg({"threshold_pct": 7, "drift_min_pct": 1}), {})
    with pytest.raises(ConfigError, match="batch.drift_min_pct"):
        _options(_cfg({"drift_min_pct": -1}), {})


def _with_modes(log, value: float, unit_std: float):
    """The log's fit recorded a model-form gap: the identified modes alone give ``value``
    (block-jackknife std ``unit_std`` in the unit cube, bounds 1e8-1e10 on a log scale)."""
    log.summary["uncertainty"] = {"modal_estimate": {"k": value},
                                  "modal_estimate_unit_std": {"k": unit_std}}  # fmt: skip
    return log


def test_a_drift_the_identified_modes_do_not_show_is_not_flagged():
    """Waveform +3 % at 0.1 % intervals (z 21), but both fits' modes say 1.00e9 and 1.01e9 ±
    1 % (unit std 0.01 / ln 100): z by the modes 0.7, not flagged, the note says why; the same
    waveform change with modes +10 % (z 6.7) is flagged."""
    sd = 0.01 / math.log(100.0)
    ref = _with_modes(_log(1, {"k": _param(1e9, std=1e6)}), 1.00e9, sd)
    calm = _with_modes(_log(2, {"k": _param(1.03e9, std=1.03e6)}), 1.01e9, sd)
    moved = _with_modes(_log(3, {"k": _param(1.03e9, std=1.03e6)}), 1.10e9, sd)
    df = drift_frame([ref, calm, moved], ref.name)
    r = _row(df, 2, "k")
    assert r["z"] > 20 and not r["flagged"] and r["assessable"]
    assert "not confirmed by the identified modes" in r["note"] and "z 0.70" in r["note"]
    assert _row(df, 3, "k")["flagged"]


def test_without_a_model_form_gap_the_waveform_alone_decides():
    logs = [_log(1, {"k": _param(1e9, std=1e6)}), _log(2, {"k": _param(1.03e9, std=1.03e6)})]
    assert _row(drift_frame(logs, logs[0].name), 2, "k")["flagged"]
