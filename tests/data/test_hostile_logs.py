"""Logs a hostile (or unlucky) user hands over, read with clear words (issue 14): UTF-16 text
is read, a repeated column name is an error naming it, inf is not called NaN."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tbmcal.data import load_measurement, parse_measurement_spec, quality_table, read_record
from tbmcal.exceptions import DataError


def _frame(n=400):
    t = np.arange(n) / 100.0
    return pd.DataFrame({"time_s": t, "A1": np.sin(2 * np.pi * 3 * t), "A2": np.cos(t)})


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
def test_utf16_is_read_like_utf8(tmp_path, encoding):
    d = _frame()
    plain, wide = tmp_path / "plain.csv", tmp_path / "wide.csv"
    plain.write_text(d.to_csv(index=False), encoding="utf-8")
    wide.write_text(d.to_csv(index=False), encoding=encoding)
    a, b = read_record(plain), read_record(wide)
    assert a.columns == b.columns
    for c in a.columns:
        np.testing.assert_array_equal(a.channels[c], b.channels[c])


def test_binary_is_still_binary(tmp_path):
    p = tmp_path / "x.csv"
    p.write_bytes(b"time_s,A1\n\x00\x01\xff\x00\x13\x00 garbage\n")
    with pytest.raises(DataError, match="binary"):
        read_record(p)


def test_duplicated_header_names_the_column(tmp_path):
    p = tmp_path / "dup.csv"
    d = _frame()
    d.columns = ["time_s", "A1", "A1"]
    d.to_csv(p, index=False)
    with pytest.raises(DataError, match=r"column 'A1' appears twice") as info:
        read_record(p)
    assert info.value.key == "A1" and "A1.1" not in str(info.value)


def test_inf_is_named_infinite_not_nan(tmp_path):
    p = tmp_path / "inf.csv"
    d = _frame()
    d.loc[100:101, "A1"] = [np.inf, -np.inf]
    d.loc[200, "A2"] = np.nan
    d.to_csv(p, index=False)
    spec = parse_measurement_spec({"file": str(p), "time_column": "time_s", "units": "m/s2"})
    m = load_measurement(spec)
    with pytest.raises(DataError) as info:
        m.channel("A1")
    assert "2 infinite values" in str(info.value) and "NaN" not in str(info.value)
    with pytest.raises(DataError, match="1 NaN/missing values"):
        m.channel("A2")
    q = quality_table(m.record)
    assert "inf (2 infinite values)" in q.loc["A1", "warning"]
    assert "NaN" not in q.loc["A1", "warning"] and "NaN (1 in 1 runs)" in q.loc["A2", "warning"]
