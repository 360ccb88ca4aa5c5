"""The metrics of ``targets.metric``, one module each, registered here; and the reading of
``targets:``.

A metric module defines ``METRIC``, a :class:`~tbmcal.calibration.targets.Metric` (a
subclass overriding the methods whose behaviour differs: features, the comparison, a model
metric's ``build``): its ``targets:`` keys (a subclass of
:class:`~tbmcal.calibration.targets.Targets` when it has options of its own), its report
caption and what it compares. Adding a metric is one module here (and its test) plus its line
in ``_ALL``; a metric defined elsewhere is one ``register_metric(METRIC)`` call.
tests/calibration/test_metric_contract.py checks every registered one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..._spec import from_mapping, keys_of
from ...exceptions import ConfigError
from ..targets import (
    ERRORS,
    METRICS,
    MeasuredIO,
    Metric,
    ModelMetric,
    Targets,
    metric_name,
    register_metric,
)
from . import frf, modal, psd_bands, rainflow, rms, waveform

__all__ = [
    "ERRORS",
    "METRICS",
    "MeasuredIO",
    "Metric",
    "ModelMetric",
    "Targets",
    "parse_targets",
    "register_metric",
]

_ALL = (rms, waveform, psd_bands, rainflow, frf, modal)
# every metric by name, in the order of the docs: the registry targets.METRICS, filled here
for _module in _ALL:
    register_metric(_module.METRIC)


def parse_targets(data: Mapping[str, Any] | None, key: str = "targets") -> Targets:
    """``targets:`` read into its metric's Targets class; a key of another metric's options is
    an error naming that metric."""
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping, found {data!r}", key=key)
    name = "rms" if data.get("metric") is None else data["metric"]
    cls = METRICS[metric_name(name, f"{key}.metric")].targets
    own = keys_of(cls)
    for k in data:
        owner = next((m.name for m in METRICS.values() if k in keys_of(m.targets)), None)
        if k not in own and owner is not None:
            raise ConfigError(f"{k} applies to metric {owner} only, not {name}",
                              key=f"{key}.{k}")  # fmt: skip
    return from_mapping(cls, data, key)
