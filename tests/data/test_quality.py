"""quality_table: per-channel statistics and warnings."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.data import make_record, quality_table


def test_quality_table_values_and_unit_warning():
    fs = 100.0
    t = np.arange(1000) / fs
    rng = np.random.default_rng(0)
    chans = {
        "a": 0.2 * np.sin(2 * np.pi * 3 * t),
        "b": 0.25 * np.sin(2 * np.pi * 4 * t) + 0.01 * rng.standard_normal(t.size),
        "c": 0.22 * np.sin(2 * np.pi * 5 * t),
        "d_ms2": 9.81 * 0.21 * np.sin(2 * np.pi * 6 * t),  # m/s2 among g
        "clipped": np.clip(np.sin(2 * np.pi * 1 * t), -0.5, 0.5),
        "dead": np.zeros(t.size),
        "holes": np.where(np.arange(t.size) % 100 == 7, np.nan, 0.2 * np.cos(t)),
    }
    units = {"clipped": "deg", "dead": "deg"}
    rec = make_record(t, chans, source="mem", sha256="0", units=units)
    q = quality_table(rec)
    assert list(q.index) == list(chans)
    assert q.loc["a", "rms"] == pytest.approx(0.2 / np.sqrt(2), rel=1e-6)
    assert q.loc["a", "peak"] == pytest.approx(0.2, rel=1e-3)
    assert q.loc["a", "sample_rate_hz"] == pytest.approx(100.0)
    assert q.loc["holes", "nan_count"] == 10 and q.loc["holes", "nan_runs"] == 10
    assert q.loc["holes", "warning"] == "NaN (10 in 10 runs)"
    assert "~9.81x neighbours' RMS" in q.loc["d_ms2", "warning"]
    for c in ("a", "b", "c"):
        assert q.loc[c, "warning"] == ""
    assert q.loc["clipped", "clip_fraction"] > 0.3
    assert q.loc["clipped", "warning"].startswith("clipped (")
    assert q.loc["dead", "warning"] == "constant"


def test_quality_inverse_ratio():
    t = np.arange(500) / 50.0
    chans = {f"m{i}": (1 + 0.1 * i) * np.sin(3 * t + i) for i in range(4)}
    chans["in_g"] = chans["m0"] / 9.81
    q = quality_table(make_record(t, chans, source="mem", sha256="0"))
    assert "~1/9.81x" in q.loc["in_g", "warning"]
    assert (q.drop(index="in_g")["warning"] == "").all()
