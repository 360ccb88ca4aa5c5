"""The metric registry (tbmcal.calibration.metric_kinds): every metric module is registered,
and targets.metric accepts exactly the registered names."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

from tbmcal.calibration import metric_kinds
from tbmcal.calibration.metric_kinds import METRICS, Metric, parse_targets
from tbmcal.exceptions import ConfigError

NAMES = ("rms", "waveform", "psd_bands", "rainflow", "frf", "modal")
OPTIONS = {"psd_bands": {"bands": [[1, 10]]}}


def test_every_metric_module_is_registered_under_its_name():
    modules = [m.name for m in pkgutil.iter_modules(metric_kinds.__path__) if m.name != "base"]
    assert sorted(modules) == sorted(NAMES)
    for name in modules:
        metric = importlib.import_module(f"{metric_kinds.__name__}.{name}").METRIC
        assert isinstance(metric, Metric) and metric.name == name
        assert METRICS[name] is metric
    assert tuple(METRICS) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_the_config_accepts_each_registered_metric(name):
    t = parse_targets({"metric": name, **OPTIONS.get(name, {})})
    assert t.metric == name and t.kind is METRICS[name]
    assert isinstance(t, METRICS[name].targets)


def test_the_config_accepts_no_other_metric():
    with pytest.raises(ConfigError, match="targets.metric: unknown metric 'waveforms'; did you "
                       "mean 'waveform'"):  # fmt: skip
        parse_targets({"metric": "waveforms"})
    with pytest.raises(ConfigError, match="unknown metric 'xyz'; valid: frf, modal, psd_bands"):
        parse_targets({"metric": "xyz"})


def test_a_key_of_another_metric_names_it_and_an_unknown_key_is_rejected():
    with pytest.raises(ConfigError, match="targets.modal: modal applies to metric modal only, "
                       "not rms"):  # fmt: skip
        parse_targets({"modal": {}})
    with pytest.raises(ConfigError, match="targets.metrics: unknown key 'metrics'"):
        parse_targets({"metrics": "rms"})
