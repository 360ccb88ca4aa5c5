"""The measurement section: validation, units, windows, gaps, filter, resample, alignment."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.data import (
    G0,
    bandpass,
    check_unit,
    estimate_lag,
    load_measurement,
    parse_measurement_spec,
    read_published,
    resample,
)
from tbmcal.exceptions import ConfigError, DataError


@pytest.fixture
def log(tmp_path, signals, write_csv):
    t, ch, _ = signals
    ch = {"acc1 [g]": ch["a1"], "acc2 [g]": ch["a2"], "fz [kN]": ch["f1"], "plain": ch["a1"]}
    return write_csv(tmp_path / "log.csv", t, ch)


def load(path, **kw):
    spec = parse_measurement_spec({"file": path.name, **kw}, config_file="run.yaml")
    return load_measurement(spec, base_dir=path.parent, config_file="run.yaml")


# ---------------------------------------------------------------- config validation


def test_unknown_key_names_nearest(log):
    with pytest.raises(ConfigError) as e:
        load(log, segmnt={"start_s": 1})
    assert str(e.value) == (
        "run.yaml: measurement.segmnt: unknown key 'segmnt'; did you mean 'segment'?"
    )
    with pytest.raises(
        ConfigError,
        match=r"measurement.filter.lowpas_hz: unknown key "
        r"'lowpas_hz'; did you mean 'lowpass_hz'\?",
    ):
        load(log, filter={"lowpas_hz": 10})
    with pytest.raises(ConfigError, match=r"measurement.channels.plain.sing: .*'sign'"):
        load(log, channels={"plain": {"sing": -1}})


def test_config_value_errors(log):
    with pytest.raises(ConfigError, match="give either time_column or sample_rate_hz"):
        load(log, time_column="time", sample_rate_hz=100)
    with pytest.raises(ConfigError, match=r"measurement.units: unknown unit 'gee'"):
        load(log, units="gee")
    with pytest.raises(ConfigError, match=r"measurement.gaps: expected fail or interpolate"):
        load(log, gaps="repair")
    with pytest.raises(ConfigError, match=r"highpass_hz \(50\) must be below lowpass_hz"):
        load(log, filter={"highpass_hz": 50, "lowpass_hz": 10})
    with pytest.raises(ConfigError, match=r"channels.plain.sign: expected 1 or -1"):
        load(log, channels={"plain": {"sign": 2}})
    with pytest.raises(ConfigError, match="detrend: expected one of none, mean, linear"):
        load(log, detrend="quadratic")
    with pytest.raises(ConfigError, match="missing required key 'file'"):
        parse_measurement_spec({})


def test_check_unit():
    assert check_unit("m/s^2", "sensors[0].units") == "m/s2"
    assert check_unit("G", "k") == "g"
    assert check_unit("kN", "k", "force") == "kN"
    with pytest.raises(
        ConfigError,
        match=r"sensors\[0\].units: 'N' is a force unit 'N' for "
        r"acceleration; expected one of g \| m/s2",
    ):
        check_unit("N", "sensors[0].units")


# ---------------------------------------------------------------- channels and units


def test_units_to_si(log, signals):
    _, ch, _ = signals
    m = load(log)
    np.testing.assert_allclose(m.channel("acc1 [g]"), ch["a1"] * G0)
    np.testing.assert_allclose(m.channel("fz [kN]", quantity="force"), ch["f1"] * 1e3)
    np.testing.assert_allclose(m.channel("plain", units="m/s2"), ch["a1"])
    np.testing.assert_allclose(m.channel("plain", units="g"), ch["a1"] * G0)
    np.testing.assert_allclose(m.time, np.arange(2000) / 200.0)
    assert m.fs == pytest.approx(200.0)


def test_unit_problems(log):
    m = load(log)
    with pytest.raises(
        DataError,
        match=r"no unit for acceleration channel 'plain'.*"
        r"set measurement.units \(g or m/s2\)",
    ):
        m.channel("plain", key="sensors[3].channel")
    with pytest.raises(DataError, match=r"unit 'kN' \(force\) .* expected a acceleration unit"):
        m.channel("fz [kN]")


def test_mixed_units_without_per_sensor_unit(tmp_path, signals, write_csv):
    t, ch, _ = signals
    p = write_csv(tmp_path / "mixed.csv", t, {"a [g]": ch["a1"], "b [m/s2]": ch["a2"]})
    m = load(p, units="g")
    np.testing.assert_allclose(m.channel("a [g]"), ch["a1"] * G0)
    with pytest.raises(DataError) as e:
        m.channel("b [m/s2]", key="sensors[1].channel")
    msg = str(e.value)
    assert "mixed.csv: sensors[1].channel: mixed units: the file gives 'm/s2'" in msg
    assert "measurement.units is 'g' (columns in g: a [g])" in msg
    np.testing.assert_allclose(m.channel("b [m/s2]", units="m/s2"), ch["a2"])


def test_unknown_channel_lists_columns(log):
    m = load(log, units="g")
    with pytest.raises(DataError) as e:
        m.channel("acc3 [g]", key="sensors[1].channel")
    msg = str(e.value)
    assert msg.startswith(f"{log}: sensors[1].channel: no channel 'acc3 [g]' in the log; ")
    assert "did you mean 'acc2 [g]'? available: acc1 [g], acc2 [g], fz [kN], plain" in msg
    with pytest.raises(DataError, match=r"measurement.channels.nope: no channel 'nope'"):
        load(log, channels={"nope": {"sign": -1}})


def test_sign_offset_detrend(log, signals):
    _, ch, fs = signals
    m = load(log, units="g", channels={"plain": {"sign": -1, "offset_s": 0.05}})
    y = m.channel("plain")
    np.testing.assert_allclose(y[10:], -ch["a1"][:-10] * G0, atol=1e-9)
    assert np.isnan(y[:10]).all()
    with pytest.raises(DataError, match="the segment window reaches beyond the data"):
        m.channel("plain", window="segment")
    m2 = load(log, units="g", detrend="mean", segment={"start_s": 1.0, "duration_s": 5.0})
    assert m2.channel("plain", window="simulation").mean() == pytest.approx(0.0, abs=1e-12)
    m3 = load(log, units="m/s2", detrend="linear")
    trend = m3.channel("plain") - ch["a1"]
    np.testing.assert_allclose(np.diff(trend, 2), 0.0, atol=1e-12)  # a straight line removed


def test_segment_and_warmup_windows(log):
    m = load(log, units="g", segment={"start_s": 2.0, "duration_s": 3.0}, warmup_s=0.5)
    assert m.segment == slice(400, 1001)
    assert m.simulation == slice(300, 1001)
    assert m.segment_start_s == pytest.approx(2.0)
    assert m.segment_end_s == pytest.approx(5.0)
    assert m.channel("acc1 [g]", window="segment").size == 601
    m2 = load(log, units="g", segment={"start_s": 2.0})
    assert m2.simulation.start == 0 and m2.segment.stop == 2000


def test_segment_outside_log(log):
    with pytest.raises(
        DataError,
        match=r"log.csv: measurement.segment: segment 8-13 s lies "
        r"outside the log, which spans 0-9.995 s \(2000 samples at 200 Hz\)",
    ):
        load(log, segment={"start_s": 8.0, "duration_s": 5.0})
    with pytest.raises(
        DataError,
        match=r"measurement.warmup_s: warmup_s = 3 s reaches before "
        r"the log start",
    ):
        load(log, segment={"start_s": 2.0}, warmup_s=3.0)


# ---------------------------------------------------------------- validation of the data


def _csv(tmp_path, write_csv, t, x, name="bad.csv"):
    return write_csv(tmp_path / name, t, {"a": x})


def test_time_gap_fail_and_interpolate(tmp_path, write_csv):
    t = np.arange(100) * 0.01
    x = np.sin(t * 7.0)
    keep = np.ones(100, bool)
    keep[[40, 41, 42]] = False
    p = _csv(tmp_path, write_csv, t[keep], x[keep])
    with pytest.raises(DataError) as e:
        load(p, units="g")
    msg = str(e.value)
    assert "bad.csv: time: 1 time gaps (3 missing samples at 100 Hz); first after sample 39" in msg
    assert "(t = 0.39 s to 0.43 s, 3 missing); set measurement.gaps: interpolate" in msg
    m = load(p, units="m/s2", gaps="interpolate")
    assert m.n == 100
    np.testing.assert_allclose(m.channel("a"), np.interp(t, t[keep], x[keep]))
    assert any("filled by linear interpolation" in n for n in m.notes)
    with pytest.raises(
        DataError,
        match=r"the longest gap, 3 samples \(0.03 s\), exceeds "
        r"measurement.gaps.max_s = 0.02 s",
    ):
        load(p, units="g", gaps={"mode": "interpolate", "max_s": 0.02})


def test_nan_fail_and_interpolate(tmp_path, write_csv):
    t = np.arange(100) * 0.01
    x = np.sin(t * 7.0)
    x[[20, 21, 60]] = np.nan
    p = _csv(tmp_path, write_csv, t, x)
    m = load(p, units="g")
    with pytest.raises(
        DataError,
        match=r"bad.csv: a: 3 NaN/missing values in 2 runs; first at "
        r"sample 20 \(t = 0.2 s\), longest run 2 samples; set measurement.gaps",
    ):
        m.channel("a")
    m = load(p, units="m/s2", gaps="interpolate")
    y = m.channel("a")
    assert np.isfinite(y).all()
    assert y[60] == pytest.approx(0.5 * (x[59] + x[61]))
    x[0] = np.nan
    p = _csv(tmp_path, write_csv, t, x, "edge.csv")
    with pytest.raises(DataError, match="a run at the start or end of the log cannot be"):
        load(p, units="g", gaps="interpolate").channel("a")


def test_non_uniform_rate(tmp_path, write_csv):
    t = np.arange(100) * 0.01
    t[50:] += 0.004
    p = _csv(tmp_path, write_csv, t, np.sin(t * 7.0))
    with pytest.raises(DataError) as e:
        load(p, units="g")
    msg = str(e.value)
    assert "non-uniform sample rate: estimated 99.5976 Hz (dt 0.0100404 s)" in msg
    assert "worst step t[50] - t[49] = 0.014 s is 39.4 % off (tolerance 5 % of dt" in msg


def test_constant_and_clipped(tmp_path, write_csv):
    t = np.arange(1000) * 0.001
    p = write_csv(
        tmp_path / "q.csv",
        t,
        {
            "dead": np.full(1000, 0.25),
            "clip": np.clip(3 * np.sin(40 * t), -2.0, 2.0),
            "ok": np.sin(40 * t),
        },
    )
    m = load(p, units="g")
    with pytest.raises(
        DataError,
        match=r"q.csv: sensors\[0\].channel \(dead\): channel is "
        r"constant \(every sample = 0.25\)",
    ):
        m.channel("dead", key="sensors[0].channel")
    with pytest.raises(
        DataError,
        match=r"channel looks clipped: \d+(\.\d+)? % of samples sit at "
        r"the rails \(min -2, max 2\); threshold 1 %",
    ):
        m.channel("clip")
    assert m.channel("ok").size == 1000


# ---------------------------------------------------------------- filter, resample, lag


def test_bandpass_same_for_measured_and_simulated(log):
    m = load(log, units="g", filter={"highpass_hz": 2.0, "lowpass_hz": 20.0})
    fs = 200.0
    t = np.arange(4000) / fs
    x = np.sin(2 * np.pi * 0.2 * t) + np.sin(2 * np.pi * 8 * t) + np.sin(2 * np.pi * 60 * t)
    y = m.bandpass(x, fs)
    core = slice(800, 3200)
    np.testing.assert_allclose(y[core], np.sin(2 * np.pi * 8 * t)[core], atol=0.03)
    # zero phase: the passband tone is not delayed; 2-D input filtered row by row
    y2 = m.bandpass(np.vstack([x, 2 * x]), fs)
    np.testing.assert_allclose(y2[1], 2 * y)
    np.testing.assert_allclose(bandpass(x, fs, 2.0, 20.0), y)
    with pytest.raises(
        ConfigError,
        match=r"measurement.filter.lowpass_hz: must be below the "
        r"Nyquist frequency 15 Hz of a signal sampled at 30 Hz",
    ):
        m.bandpass(x, 30.0)
    assert np.array_equal(load(log, units="g").bandpass(x, fs), x)


@pytest.mark.parametrize(
    ("fs_from", "fs_to"), [(10240.0, 200.0), (200.0, 1000.0), (120.0048, 200.0), (1000.0, 333.3)]
)
def test_resample_sine(fs_from, fs_to):
    t = np.arange(int(8 * fs_from)) / fs_from
    x = np.sin(2 * np.pi * 5.0 * t)
    y = resample(x, fs_from, fs_to)
    n_out = int(np.floor((t.size - 1) * fs_to / fs_from + 1e-9)) + 1
    assert y.shape == (n_out,)
    ty = np.arange(n_out) / fs_to
    core = slice(n_out // 8, -n_out // 8)
    np.testing.assert_allclose(y[core], np.sin(2 * np.pi * 5.0 * ty)[core], atol=5e-3)


def test_resample_antialias():
    fs = 10240.0
    t = np.arange(int(4 * fs)) / fs
    x = np.sin(2 * np.pi * 1000.0 * t)  # far above the new Nyquist (100 Hz): must vanish
    y = resample(np.vstack([x, x]), fs, 200.0)
    assert y.shape[0] == 2
    assert np.sqrt(np.mean(y[:, 50:-50] ** 2)) < 1e-3


def test_estimate_lag_and_align(tmp_path, write_csv):
    fs = 100.0
    rng = np.random.default_rng(1)
    n = 3000
    base = np.convolve(rng.standard_normal(n + 50), np.ones(5) / 5, "same")
    ref = base[50:]
    late = base[50 - 7 : n + 50 - 7] + 0.05 * rng.standard_normal(n)  # 7 samples late
    lag, corr = estimate_lag(late, ref, fs, 0.5)
    assert lag == pytest.approx(0.07, abs=0.003) and corr > 0.9
    lag, corr = estimate_lag(-late, ref, fs, 0.5)
    assert lag == pytest.approx(0.07, abs=0.003) and corr < -0.9
    t = np.arange(n) / fs
    p = write_csv(tmp_path / "al.csv", t, {"ref": ref, "late": late})
    m = load(
        p,
        units="m/s2",
        align={"reference": "ref", "max_lag_s": 0.5, "channels": ["late"]},
        segment={"start_s": 1.0, "duration_s": 20.0},
    )
    assert m.lags["late"][0] == pytest.approx(0.07, abs=0.003)
    aligned = m.channel("late", window="segment")
    assert np.corrcoef(aligned, m.channel("ref", window="segment"))[0, 1] > 0.95
    with pytest.raises(ConfigError, match=r"measurement.align.channels: list the channels"):
        load(p, units="g", align={"reference": "ref"})
    with pytest.raises(DataError, match=r"measurement.align.reference: no channel 'rf'"):
        load(p, units="g", align={"reference": "rf", "channels": ["late"]})


# ---------------------------------------------------------------- published values


def test_published_values(tmp_path):
    y = tmp_path / "rms.yaml"
    y.write_text("units: g\nrms:\n  cutterhead_axial: 0.3533\n  beam_front_axial: 0.2162\n")
    pv = read_published(y)
    assert pv.values == {"cutterhead_axial": 0.3533, "beam_front_axial": 0.2162}
    assert pv.units == "g" and pv.metric == "rms"
    c = tmp_path / "rms.csv"
    c.write_text("sensor,rms,units\ncutterhead_axial,0.3533,g\ncutterhead_horizontal,0.2410,g\n")
    assert read_published(c).values["cutterhead_horizontal"] == 0.2410
    c.write_text("sensor,rms\ncutterhead_axial,-1\n")
    with pytest.raises(DataError, match=r"rms.csv: cutterhead_axial: expected a positive number"):
        read_published(c)
    c.write_text("name,val\na,1\n")
    with pytest.raises(DataError, match=r"expected columns 'sensor' and 'rms' \(or 'value'\)"):
        read_published(c)
