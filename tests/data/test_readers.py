"""Readers: round trips per format, CSV variants, and bad files."""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import pytest

from tbmcal.data import ReadOptions, read_mat, read_record
from tbmcal.exceptions import ConfigError, DataError


def _check_roundtrip(rec, t, ch, path):
    np.testing.assert_allclose(rec.time, t, rtol=0, atol=1e-12)
    assert set(ch) <= set(rec.channels)
    for k, v in ch.items():
        np.testing.assert_allclose(rec.channels[k], v, rtol=1e-12, atol=1e-12)
    assert rec.sample_rate_hz == pytest.approx(200.0, rel=1e-9)
    assert rec.source == str(path)
    assert rec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_csv_roundtrip_comma(tmp_path, signals, write_csv):
    t, ch, _ = signals
    p = write_csv(tmp_path / "log.csv", t, ch)
    rec = read_record(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.time_column == "time"
    assert rec.format == "csv"
    assert rec.columns == ["a1", "a2", "f1"]


def test_csv_semicolon_and_metadata_lines(tmp_path, signals, write_csv):
    t, ch, _ = signals
    pre = ["sep=;", "Device:;node 7", "StartTime:;2024-01-01 10:00", ""]
    p = write_csv(tmp_path / "log.csv", t, ch, delimiter=";", pre=pre, time_name="t")
    rec = read_record(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.metadata["Device"] == "node 7"
    assert rec.start_time == "2024-01-01 10:00"


def test_csv_semicolon_decimal_comma(tmp_path):
    p = tmp_path / "eu.csv"
    p.write_text("zeit;acc\n0,0;1,5\n0,5;2,5\n1,0;-1,25\n1,5;0,0\n2,0;3,0\n2,5;1,0\n")
    rec = read_record(p)
    np.testing.assert_allclose(rec.channels["acc"], [1.5, 2.5, -1.25, 0.0, 3.0, 1.0])
    assert rec.sample_rate_hz == pytest.approx(2.0)


def test_csv_tab_and_header_units(tmp_path, signals, write_csv):
    t, ch, _ = signals
    ch2 = {"a1 [g]": ch["a1"]}
    p = write_csv(tmp_path / "log.tsv", t * 1e3, ch2, delimiter="\t", time_name="time [ms]")
    rec = read_record(p)
    np.testing.assert_allclose(rec.time, t, atol=1e-12)
    assert rec.units["a1 [g]"] == "g"


def test_csv_no_header_with_sample_rate(tmp_path, signals):
    t, ch, _ = signals
    cols = np.column_stack(list(ch.values()))
    p = tmp_path / "raw.csv"
    np.savetxt(p, cols, delimiter=",")
    rec = read_record(p, ReadOptions(sample_rate_hz=200.0))
    assert rec.columns == ["col0", "col1", "col2"]
    np.testing.assert_allclose(rec.channels["col1"], ch["a2"])
    np.testing.assert_allclose(rec.time, t)
    rec = read_record(p, ReadOptions(sample_rate_hz=200.0, columns=("x", "y", "z")))
    assert rec.columns == ["x", "y", "z"]


def test_csv_time_scale_us(tmp_path, signals, write_csv):
    t, ch, _ = signals
    p = write_csv(tmp_path / "log.csv", 1e6 * t + 5e8, ch, time_name="stamp")
    rec = read_record(p, ReadOptions(time_column="stamp", time_scale="us"))
    np.testing.assert_allclose(rec.time - rec.time[0], t, atol=1e-9)
    rec2 = read_record(p, ReadOptions(time_column="stamp", time_scale=1e-6))
    np.testing.assert_allclose(rec2.time, rec.time)
    with pytest.raises(ConfigError, match="time_scale"):
        read_record(p, ReadOptions(time_column="stamp", time_scale="fortnights"))


def test_parquet_roundtrip_with_units(tmp_path, signals):
    import pyarrow as pa
    import pyarrow.parquet as pq

    t, ch, _ = signals
    fields = [pa.field("time", pa.float64())] + [
        pa.field(k, pa.float64(), metadata={"unit": "g" if k != "f1" else "kN"}) for k in ch
    ]
    tab = pa.table([t, *ch.values()], schema=pa.schema(fields))
    p = tmp_path / "log.parquet"
    pq.write_table(tab, p)
    rec = read_record(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.units == {"a1": "g", "a2": "g", "f1": "kN"}
    assert rec.format == "parquet"


def test_mat_v5_roundtrip(tmp_path, signals):
    import scipy.io

    t, ch, _ = signals
    p = tmp_path / "log.mat"
    scipy.io.savemat(
        p,
        {
            "time": t[:, None],
            **{k: v[:, None] for k, v in ch.items()},
            "fs": 200.0,
            "M": np.column_stack([ch["a1"], ch["a2"]]),
        },
    )
    rec = read_record(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.format == "mat5"
    assert rec.metadata["fs"] == 200.0
    np.testing.assert_allclose(rec.channels["M_2"], ch["a2"])


def test_mat_v73_roundtrip(tmp_path, signals):
    import h5py

    t, ch, _ = signals
    p = tmp_path / "log73.mat"
    # MATLAB v7.3 layout: a 512-byte user block with the text header, then HDF5; arrays
    # stored transposed (an n-by-1 MATLAB vector is a (1, n) dataset), MATLAB_class attrs.
    with h5py.File(p, "w", userblock_size=512) as f:
        for k, v in {"time": t, **ch}.items():
            d = f.create_dataset(k, data=v[None, :])
            d.attrs["MATLAB_class"] = np.bytes_("double")
        d = f.create_dataset(
            "label", data=np.frombuffer(b"ab", dtype=np.uint8)[None, :].astype(np.uint16)
        )
        d.attrs["MATLAB_class"] = np.bytes_("char")
    with open(p, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 .")
    rec = read_mat(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.format == "mat73"


def test_tdms_roundtrip(tmp_path, signals):
    from nptdms import ChannelObject, TdmsWriter

    t, ch, _ = signals
    p = tmp_path / "log.tdms"
    objs = [
        ChannelObject(
            "nodes",
            k,
            v,
            properties={
                "wf_increment": 1 / 200.0,
                "wf_start_offset": 0.0,
                "unit_string": "g" if k != "f1" else "N",
            },
        )
        for k, v in ch.items()
    ]
    with TdmsWriter(p) as w:
        w.write_segment(objs)
    rec = read_record(p)
    _check_roundtrip(rec, t, ch, p)
    assert rec.units["a1"] == "g" and rec.units["f1"] == "N"
    assert rec.groups["a1"] == "nodes"
    with pytest.raises(DataError, match="group 'nodez' not found; did you mean 'nodes'"):
        read_record(p, ReadOptions(group="nodez"))


def test_tdms_different_lengths(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    p = tmp_path / "mixed.tdms"
    with TdmsWriter(p) as w:
        w.write_segment(
            [
                ChannelObject("fast", "a", np.zeros(100), {"wf_increment": 0.01}),
                ChannelObject("slow", "b", np.zeros(10), {"wf_increment": 0.1}),
            ]
        )
    with pytest.raises(DataError, match=r"different lengths .* a: 100, b: 10.*measurement.group"):
        read_record(p)
    rec = read_record(p, ReadOptions(group="slow"))
    assert rec.sample_rate_hz == pytest.approx(10.0)


# ---------------------------------------------------------------- bad files


def test_missing_file(tmp_path):
    p = tmp_path / "nope.csv"
    with pytest.raises(DataError) as e:
        read_record(p)
    assert str(e.value) == f"{p}: file not found"


def test_empty_file(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_bytes(b"")
    with pytest.raises(DataError, match=r"empty.csv: the file is empty \(0 bytes\)"):
        read_record(p)
    p.write_text("\n\n  \n")
    with pytest.raises(DataError, match="empty"):
        read_record(p)


def test_header_only_file(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("time,a\n")
    with pytest.raises(DataError, match="no rows of numbers"):
        read_record(p)


def test_binary_with_csv_name(tmp_path):
    p = tmp_path / "fake.csv"
    p.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(DataError, match=r"fake.csv: this is not a text \(CSV\) file"):
        read_record(p)


def test_unsupported_extension(tmp_path):
    p = tmp_path / "log.xlsx"
    p.write_bytes(b"PK")
    with pytest.raises(DataError, match=r"unsupported file type '.xlsx'; supported: .csv"):
        read_record(p)


def test_corrupt_parquet_and_mat(tmp_path):
    p = tmp_path / "bad.parquet"
    p.write_bytes(b"not parquet at all")
    with pytest.raises(DataError, match="bad.parquet: cannot read as Parquet"):
        read_record(p)
    q = tmp_path / "bad.mat"
    q.write_bytes(b"garbage" * 40)
    with pytest.raises(DataError, match="bad.mat: cannot read as a MATLAB .mat file"):
        read_record(q)


def test_non_numeric_value(tmp_path):
    p = tmp_path / "s.csv"
    lines = ["time,a"] + [f"{i * 0.01},{i}" for i in range(20)]
    lines[15] = "0.14,oops"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataError,
        match=r"s.csv: a: non-numeric value 'oops' at data row 14 \(0-based\), "
        r"file line 16; 1 such values",
    ):
        read_record(p)


def test_non_monotonic_time(tmp_path, write_csv):
    p = tmp_path / "m.csv"
    t = np.arange(10) * 0.1
    t[6] = 0.35
    write_csv(p, t, {"a": np.arange(10.0)})
    with pytest.raises(DataError) as e:
        read_record(p)
    msg = str(e.value)
    assert "m.csv: time: decreasing (not monotonic) at sample 6" in msg
    assert "t[5] = 0.5, t[6] = 0.35 s" in msg


def test_repeated_time(tmp_path, write_csv):
    p = tmp_path / "r.csv"
    t = np.arange(10) * 0.1
    t[4] = t[3]
    write_csv(p, t, {"a": np.arange(10.0)})
    with pytest.raises(
        DataError, match=r"r.csv: time: repeated value at sample 4: t\[3\] = 0\.3, t\[4\] = 0\.3 s"
    ):
        read_record(p)


def test_no_time_column(tmp_path):
    p = tmp_path / "n.csv"
    pd.DataFrame({"x": [1.0, 2.0, 3.0], "y": [3.0, 2.0, 1.0]}).to_csv(p, index=False)
    with pytest.raises(
        DataError,
        match=r"no time column found .*time_column or "
        r"measurement.sample_rate_hz; columns: x, y",
    ):
        read_record(p)


def test_unknown_time_column(tmp_path, signals, write_csv):
    t, ch, _ = signals
    p = write_csv(tmp_path / "log.csv", t, ch)
    with pytest.raises(
        DataError,
        match=r"measurement.time_column: column 'tme' not found; "
        r"did you mean 'time'\?",
    ):
        read_record(p, ReadOptions(time_column="tme"))


def test_a_missing_optional_reader_library_says_which_extra_installs_it():
    from tbmcal.data.binary_logs import _optional

    with pytest.raises(DataError) as err:
        _optional("tbmcal_no_such_module", "TDMS", "npTDMS", "tdms", "log.tdms")
    assert "reading TDMS needs npTDMS: pip install 'tbmcal[tdms]'" in str(err.value)
    assert err.value.file == "log.tdms"
