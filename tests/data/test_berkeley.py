"""The real Xsens shake-table logs (measurements/real/berkeley_shake_table)."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.data import (
    estimate_lag,
    load_measurement,
    parse_measurement_spec,
    quality_table,
    read_record,
)

ONE = "Stiff_1_story__El_Centro_Trial_1__{}_Floor.csv"
THREE = "Stiff_3_story__Bonus_Event__{}_Floor.csv"
COLS = [
    "PacketCounter",
    "Euler_X",
    "Euler_Y",
    "Euler_Z",
    "Acc_X",
    "Acc_Y",
    "Acc_Z",
    "Gyr_X",
    "Gyr_Y",
    "Gyr_Z",
]


@pytest.mark.parametrize(
    "name",
    [
        ONE.format("Ground"),
        ONE.format("Top"),
        THREE.format("Ground"),
        THREE.format("1st"),
        THREE.format("2nd"),
        THREE.format("3rd"),
    ],
)
def test_read_xsens_file(berkeley, name):
    path = berkeley / name
    rec = read_record(path)
    assert rec.format == "csv-xsens"
    assert rec.time_column == "SampleTimeFine"
    assert rec.columns == COLS
    assert rec.sample_rate_hz == pytest.approx(120.0, rel=1e-3)
    assert rec.jitter < 1e-3
    assert rec.units["Acc_X"] == "m/s2" and rec.units["Gyr_Z"] == "deg/s"
    assert rec.units["PacketCounter"] == "count"
    assert rec.start_time.startswith("2025-04-0")
    assert rec.metadata["FirmwareVersion"] in ("2.2.1", "3.0.0")
    # the all-zero first row is the initialisation packet, dropped by the Xsens format rule
    n_rows = sum(1 for _ in open(path, encoding="utf-8")) - 8
    assert rec.n_samples == n_rows - 1
    assert rec.channels["PacketCounter"][0] == 1
    assert any("first data row" in n for n in rec.notes)
    assert rec.channels["Acc_X"][0] != 0.0
    # gravity on Z, in m/s2
    assert np.mean(rec.channels["Acc_Z"]) == pytest.approx(9.9, abs=0.3)
    assert 18.0 < rec.duration_s < 23.5
    q = quality_table(rec)
    assert q.loc["Acc_X", "clip_fraction"] < 0.01


def test_merge_and_align_floor_against_table(berkeley):
    spec = {
        "file": {"table": THREE.format("Ground"), "floor2": THREE.format("2nd")},
        "filter": {"highpass_hz": 0.5, "lowpass_hz": 20.0},
        "align": {"reference": "table.Acc_X", "max_lag_s": 0.5},
        "segment": {"start_s": 1.0, "duration_s": 20.0},
    }
    m = load_measurement(parse_measurement_spec(spec), base_dir=berkeley)
    assert m.fs == pytest.approx(120.0, rel=1e-3)
    assert m.n == 2687  # the shorter file; the longer is cut, and the cut is stated
    assert "floor2: last 21 samples cut to the common length 2687" in m.notes
    lag, corr = m.lags["floor2.Acc_X"]
    # separate device clocks; the floor responds through the structure: a plausible delay is
    # a few samples (tens of ms), far inside the search window, with a clear correlation
    assert 0.0 < lag < 0.1
    assert corr > 0.3
    assert m.offsets["floor2.Acc_Z"] == pytest.approx(-lag)  # one clock per file
    # delaying the floor by a known 0.25 s adds that to the recovered lag
    fl = m.bandpass(m.raw("floor2.Acc_X"), m.fs)
    tb = m.bandpass(m.raw("table.Acc_X"), m.fs)
    k = int(round(0.25 * m.fs))
    lag2, _ = estimate_lag(fl[:-k], tb[k:], m.fs, 0.5)
    assert lag2 == pytest.approx(lag + k / m.fs, abs=2e-3)
    x = m.channel("floor2.Acc_X", window="segment")
    assert x.size == m.segment.stop - m.segment.start
    assert np.isfinite(x).all()


def test_one_story_sign_and_units(berkeley):
    spec = parse_measurement_spec(
        {
            "file": {"g": ONE.format("Ground"), "top": ONE.format("Top")},
            "channels": {"top.Acc_X": {"sign": -1}},
            "detrend": "mean",
        }
    )
    m = load_measurement(spec, base_dir=berkeley)
    top = m.channel("top.Acc_X")
    raw = m.raw("top.Acc_X")
    np.testing.assert_allclose(top, -(raw - raw.mean()))
    assert m.unit_of("g.Acc_X") == "m/s2"
