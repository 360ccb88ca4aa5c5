"""Measurements: readers to one Record type, the ``measurement:`` section, preprocessing."""

from .binary_logs import read_mat, read_parquet, read_tdms
from .csv_logs import read_csv
from .files import file_sha256
from .measurement import Measurement, clip_fraction, load_measurement
from .measurement_spec import AlignSpec, ChannelOptions, MeasurementSpec, parse_measurement_spec
from .published import (
    PublishedMode,
    PublishedValues,
    parse_modes,
    read_published,
    read_published_modes,
)
from .quality import quality_table
from .readers import merge_records, read_record
from .record import Record, TimeBase, make_record, time_stats
from .signal import FilterSpec, bandpass, estimate_lag, resample, resample_length, shift_signal
from .timebase import ReadOptions
from .units import G0, check_unit, normalize_unit, si_factor

__all__ = [
    "G0",
    "AlignSpec",
    "ChannelOptions",
    "FilterSpec",
    "Measurement",
    "MeasurementSpec",
    "PublishedValues",
    "ReadOptions",
    "Record",
    "TimeBase",
    "bandpass",
    "check_unit",
    "clip_fraction",
    "estimate_lag",
    "file_sha256",
    "load_measurement",
    "make_record",
    "merge_records",
    "normalize_unit",
    "parse_measurement_spec",
    "quality_table",
    "read_csv",
    "read_mat",
    "read_parquet",
    "read_published",
    "read_published_modes",
    "parse_modes",
    "PublishedMode",
    "read_record",
    "read_tdms",
    "resample",
    "resample_length",
    "shift_signal",
    "si_factor",
    "time_stats",
]
