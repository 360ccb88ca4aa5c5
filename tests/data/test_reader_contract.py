"""The contract every log format keeps (parametrised over the reader registry; the check is
tests/contracts.py's, which tests/test_extension_points.py runs on a new format): each writes
the same known log in its own way and must read it back as the same Record."""

from __future__ import annotations

import numpy as np
import pytest
from contracts import KnownLog, check_reader

from tbmcal.data.readers import READERS


def write_csv(path, log: KnownLog):
    names = {c: f"{c} [{u}]" for c, u in log.units.items()}
    cols = np.column_stack([log.time, *log.channels.values()])
    lines = [",".join(["time", *names.values()])]
    lines += [",".join(repr(float(v)) for v in row) for row in cols]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return names, log.units


def write_parquet(path, log: KnownLog):
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [pa.field("time", pa.float64())] + [
        pa.field(c, pa.float64(), metadata={"unit": log.units[c]}) for c in log.channels
    ]
    pq.write_table(pa.table([log.time, *log.channels.values()], schema=pa.schema(fields)), path)
    return {c: c for c in log.channels}, log.units


def write_mat(path, log: KnownLog):
    import scipy.io

    scipy.io.savemat(path, {"time": log.time[:, None],
                            **{c: x[:, None] for c, x in log.channels.items()}})  # fmt: skip
    return {c: c for c in log.channels}, {}  # a .mat file holds no units


def write_tdms(path, log: KnownLog):
    from nptdms import ChannelObject, TdmsWriter

    dt = float(log.time[1] - log.time[0])
    props = {c: {"wf_increment": dt, "wf_start_offset": 0.0, "unit_string": log.units[c]}
             for c in log.channels}  # fmt: skip
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("log", c, x, properties=props[c])
                         for c, x in log.channels.items()])  # fmt: skip
    return {c: c for c in log.channels}, log.units


#: the contract's writer of each registered format
WRITERS = {"csv": write_csv, "parquet": write_parquet, "mat": write_mat, "tdms": write_tdms}


def test_every_registered_format_has_a_writer_here():
    assert set(WRITERS) == set(READERS)


@pytest.mark.parametrize("fmt", sorted(READERS))
def test_contract(fmt, tmp_path):
    check_reader(fmt, WRITERS[fmt], tmp_path)
