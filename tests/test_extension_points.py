"""Each extension point is one module and one registry line, checked by its registry's
contract (tests/contracts.py): a new metric, optimizer, log format and template, each a small
module in tests/extension_examples/, registered here and run through the same checks as the
built-in ones; the registries are restored afterwards. Also the contract suite of the
templates, parametrised over their registry."""

from __future__ import annotations

import numpy as np
import pytest
from contracts import KnownLog, check_metric, check_optimizer, check_reader, check_template

from tbmcal.calibration.metric_kinds import METRICS, Metric, Targets, register_metric
from tbmcal.calibration.optimizers import REGISTRY, register_optimizer
from tbmcal.data.readers import READERS, register_reader
from tbmcal.model.templates import TEMPLATES, register_template


@pytest.fixture(autouse=True)
def restored():
    """Every registry as it was before the test."""
    registries = (METRICS, REGISTRY, READERS, TEMPLATES)
    saved = [dict(r) for r in registries]
    yield
    for registry, before in zip(registries, saved, strict=True):
        registry.clear()
        registry.update(before)


@pytest.mark.parametrize("name", sorted(TEMPLATES))
def test_template_contract(name):
    check_template(name)


def test_a_new_metric():
    from extension_examples.peak_metric import METRIC

    register_metric(METRIC)
    check_metric("peak")


def test_a_new_optimizer():
    from extension_examples.random_search import RandomSearch

    register_optimizer("random-search", RandomSearch)
    check_optimizer({"name": "random-search"})


def test_a_new_reader(tmp_path):
    from extension_examples.npz_reader import read_npz

    register_reader("npz", read_npz, (".npz",))

    def write(path, log: KnownLog):
        units = np.array([f"{c}={u}" for c, u in log.units.items()])
        with open(path, "wb") as f:  # (np.savez would add the ending .npz once more)
            np.savez(f, time=log.time, units=units, **log.channels)
        return {c: c for c in log.channels}, log.units

    check_reader("npz", write, tmp_path)


def test_a_new_template():
    from extension_examples import two_mass_template as t

    register_template(t.NAME, t.build, t.PARAMETERS, t.DESCRIPTION)
    check_template("two_mass_chain")


def test_the_contract_catches_a_broken_extension():
    class Deaf(Metric):  # its features do not depend on the signal: nothing to fit
        def features(self, targets, x, fs):
            return np.ones((x.shape[0], 1))

    register_metric(Deaf(name="deaf", targets=Targets))
    with pytest.raises(AssertionError):
        check_metric("deaf")


def test_the_registries_refuse_what_would_clash():
    with pytest.raises(ValueError, match=r"\.csv is csv's"):
        register_reader("text", READERS["csv"].read, (".csv",))


@pytest.mark.slow
def test_the_new_metric_and_optimizer_run_a_whole_fit(tmp_path):
    import json
    import warnings

    import yaml
    from _helpers import CONFIGS, ROOT
    from extension_examples.peak_metric import METRIC
    from extension_examples.random_search import RandomSearch

    import tbmcal

    register_metric(METRIC)
    register_optimizer("random-search", RandomSearch)
    config = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    config["measurement"]["file"] = str(ROOT / config["measurement"]["file"])
    config["targets"] = {"metric": "peak", "error": "relative_rms"}
    config["calibrate"]["optimizer"] = {"name": "random-search", "max_evals": 24}
    (tmp_path / "peak.yaml").write_text(yaml.safe_dump(config))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a 24-point random search: its verdict warns
        res = tbmcal.fit(tmp_path / "peak.yaml", out=tmp_path / "run", progress=False)
    record = json.loads((tmp_path / "run" / "fit.json").read_text())
    assert record["metric"] == "peak" and record["optimizer"]["name"] == "random-search"
    assert record["status"] == "ok" and record["nfev"] == 24
    assert list(res.errors["sensor"]) == ["a1", "a2", "a3", "a4"]
    assert res.objective_after == pytest.approx(res.optimize.fun)
