"""The contracts of tbmcal's extension points, one set of checks each, shared by the contract
suites (parametrised over each registry) and by tests/test_extension_points.py (a new metric,
optimizer, reader and template, each checked by the same functions).

- optimizers (``calibration.optimizers.REGISTRY``): :data:`OPTIMIZER_CHECKS`,
  :func:`check_optimizer`;
- metrics (``calibration.targets.METRICS``): :func:`check_metric`;
- readers (``data.readers.READERS``): :func:`check_reader`;
- templates (``model.templates.TEMPLATES``): :func:`check_template`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable, Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from tbmcal.calibration.optimizers import get_optimizer, optimizer_class
from tbmcal.calibration.optimizers.base import Optimizer, OptimizerOptions
from tbmcal.calibration.result import STATUS_ALL_FAILED, STATUS_CALLBACK, OptimizeResult
from tbmcal.exceptions import ConfigError, DataError

# -- optimizers ----------------------------------------------------------------------------------
CENTRE = np.array([0.3, 0.7, 0.55])
X0 = np.array([0.8, 0.2, 0.5])


class Recorder:
    """Quadratic bowl with residuals; records every point; optional failure region."""

    def __init__(self, fail=None, fail_value=np.inf):
        self.dim = 3
        self.points: list[np.ndarray] = []
        self.fail = fail
        self.fail_value = fail_value

    def _res(self, X):
        R = (X - CENTRE) * np.array([1.0, 2.0, 0.5])
        if self.fail is not None:
            R[self.fail(X)] = np.nan
        return R

    def evaluate_batch(self, X):
        X = np.asarray(X)
        assert X.ndim == 2 and X.shape[1] == 3
        self.points.extend(X)
        F = np.sum(self._res(X) ** 2, axis=1)
        if self.fail is not None:
            F[self.fail(X)] = self.fail_value
        return F

    def residuals_batch(self, X):
        return self._res(np.asarray(X))


def f0() -> float:
    return float(Recorder().evaluate_batch(X0[None])[0])


def run(spec, problem=None, max_evals=60, seed=3, **kw):
    problem = problem or Recorder()
    opt = get_optimizer({**spec, "max_evals": max_evals})
    return opt.minimize(problem, x0=X0, seed=seed, **kw), problem


def respects_max_evals_and_unit_cube(spec: Mapping[str, Any]) -> None:
    res, prob = run(spec, max_evals=25)
    assert res.nfev <= 25
    assert len(prob.points) <= 25
    P = np.array(prob.points)
    assert P.min() >= 0.0 and P.max() <= 1.0


def deterministic_for_a_seed(spec: Mapping[str, Any]) -> None:
    a, pa = run(spec)
    b, pb = run(spec)
    assert a == b
    np.testing.assert_array_equal(np.array(pa.points), np.array(pb.points))


def improves_on_x0(spec: Mapping[str, Any]) -> None:
    res, _ = run(spec)
    assert res.fun < f0()
    assert res.fun < 0.25 * f0()


def result_is_well_formed(spec: Mapping[str, Any]) -> None:
    res, _ = run(spec)
    assert isinstance(res, OptimizeResult)
    assert res.x.shape == (3,) and not res.x.flags.writeable
    assert np.all((res.x >= 0) & (res.x <= 1))
    assert isinstance(res.nfev, int) and res.nfev > 0
    assert isinstance(res.nit, int) and res.nit > 0
    assert isinstance(res.success, bool) and isinstance(res.status, int)
    assert res.message
    assert res.optimizer.startswith(spec["name"].split("+")[0])
    assert res.history and all(n <= res.nfev for n, _ in res.history)
    assert [f for _, f in res.history] == sorted((f for _, f in res.history), reverse=True)
    assert OptimizeResult.from_json(res.to_json()) == res
    assert float(Recorder().evaluate_batch(res.x[None])[0]) == pytest.approx(res.fun)


def handles_failed_evaluations(spec: Mapping[str, Any]) -> None:
    # a "diverged simulation" region covering part of the box, x0 outside it
    for fail_value in (np.inf, np.nan, 1e12):
        prob = Recorder(fail=lambda X: X[:, 1] > 0.85, fail_value=fail_value)
        res, _ = run(spec, problem=prob)
        assert np.isfinite(res.fun) and res.fun < 1e11, fail_value
        assert res.x[1] <= 0.85
        assert res.fun < f0()


def all_failed_is_a_status(spec: Mapping[str, Any]) -> None:
    prob = Recorder(fail=lambda X: np.ones(len(X), bool))
    res, _ = run(spec, problem=prob, max_evals=20)
    assert res.status == STATUS_ALL_FAILED and not res.success
    assert res.fun == np.inf
    assert res.nfev <= 20


def callback_sees_progress_and_can_stop(spec: Mapping[str, Any]) -> None:
    seen = []

    def cb(state):
        seen.append(state.nfev)
        return len(seen) >= 2

    res, _ = run(spec, callback=cb)
    assert res.status == STATUS_CALLBACK and not res.success
    assert len(seen) == 2 and seen[0] <= seen[1] <= res.nfev


def declares_its_capabilities(spec: Mapping[str, Any]) -> None:
    """What a fit asks the optimizer (base.Optimizer) is declared consistently: its own
    options class, budget and storage keys among its options, the settings rebuilding it."""
    cls = optimizer_class(spec["name"])
    assert issubclass(cls, Optimizer) and cls.search is not Optimizer.search
    assert issubclass(cls.Options, OptimizerOptions) and cls.Options is not OptimizerOptions
    keys = {f.name for f in dataclasses.fields(cls.Options)}
    assert {"max_evals", "seed"} <= keys and set(cls.budget_options) <= keys
    assert cls.storage_option is None or cls.storage_option in keys
    assert isinstance(cls.stores_residuals, bool)
    opt = get_optimizer(dict(spec))
    assert get_optimizer(opt.settings()).settings() == opt.settings()
    assert opt.storage_url() is None  # none configured here: in memory
    assert dict(opt.stand_ins()) == {} and opt.stand_in_evals() == 0
    assert isinstance(opt.stages_on_stand_ins(), bool)


OPTIMIZER_CHECKS: tuple[Callable[[Mapping[str, Any]], None], ...] = (
    respects_max_evals_and_unit_cube,
    deterministic_for_a_seed,
    improves_on_x0,
    result_is_well_formed,
    handles_failed_evaluations,
    all_failed_is_a_status,
    callback_sees_progress_and_can_stop,
    declares_its_capabilities,
)


def check_optimizer(spec: Mapping[str, Any]) -> None:
    """Every optimizer check on the registered optimizer of ``spec`` (a config section)."""
    for check in OPTIMIZER_CHECKS:
        check(spec)


# -- metrics -------------------------------------------------------------------------------------
def _signals(n_sensors: int = 2, fs: float = 200.0, n: int = 2000) -> np.ndarray:
    t = np.arange(n) / fs
    rows = [(0.3 + 0.1 * i) * np.sin(2 * np.pi * (5 + 4 * i) * t + 0.2 * i)
            for i in range(n_sensors)]  # fmt: skip
    return np.vstack(rows) + 0.05


def check_metric(name: str, options: Mapping[str, Any] | None = None) -> None:
    """The contract of registered metric ``name`` (``options``: the ``targets:`` keys it needs
    beyond ``metric``): its targets section parses to its class, its features are labelled, a
    signal compared with itself scores zero and a scaled one does not, residual blocks have
    the declared length (and its runs of samples, if it names them, add up to it); its
    stand-ins are registered model metrics; a model metric builds its own objective."""
    from tbmcal.calibration.metric_kinds import METRICS, Metric, Targets, parse_targets
    from tbmcal.calibration.objective import combine_errors

    metric = METRICS[name]
    assert isinstance(metric, Metric) and metric.name == name
    assert issubclass(metric.targets, Targets) and isinstance(metric.caption, str)
    targets = parse_targets({"metric": name, **(options or {})})
    assert type(targets) is metric.targets and targets.kind is metric
    for item in ("ratio", "mode"):
        assert metric.unit_scale(item, 9.81) == 1
    assert metric.unit_scale("rms", 9.81) in (1, 9.81)
    for answer in (metric.accepts_published(), metric.wants_excitation(), metric.has_noise_floor(),
                   metric.jackknife_intervals(), metric.plots_errors()):  # fmt: skip
        assert isinstance(answer, bool)
    assert all(METRICS[n].model for n in metric.smooth_stand_ins())
    if metric.model:  # scored on the linear model: its build makes the objective
        assert type(metric).build is not Metric.build
        return
    labels = targets.feature_labels()
    assert labels and all(isinstance(s, str) for s in labels) and len(set(labels)) == len(labels)
    fs, y = 200.0, _signals()
    feats = targets.features(y, fs)
    assert feats.shape == (y.shape[0], len(labels)) and np.all(np.isfinite(feats))
    cond = SimpleNamespace(sensors=("s1", "s2"), measured=y, measured_features=feats, fs=fs)
    metric.check_conditions([cond], targets)
    blocks = metric.residual_blocks([cond])
    assert blocks is None or sum(blocks) == metric.residual_count(cond)
    e, r = metric.compare(targets, cond, y, feats)
    assert e.shape == (feats.size,) and r.shape == (metric.residual_count(cond),)
    np.testing.assert_allclose(e, 0.0, atol=1e-12)
    np.testing.assert_allclose(r, 0.0, atol=1e-12)
    x = 1.2 * y
    e, r = metric.compare(targets, cond, x, targets.features(x, fs))
    assert np.all(np.abs(e) > 1e-3) and r.shape == (metric.residual_count(cond),)
    w = np.ones(e.size)
    assert combine_errors(e, w, "relative_rms") > 0


# -- readers -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class KnownLog:
    """The small record every reader's contract writes and reads back: time (s) on a 200 Hz
    grid, two channels with their units."""

    time: np.ndarray
    channels: dict[str, np.ndarray]
    units: dict[str, str]

    @property
    def sample_rate_hz(self) -> float:
        return 200.0


def known_log() -> KnownLog:
    t = np.arange(64) / 200.0
    chans = {"acc_x": 0.25 * np.sin(2 * np.pi * 9 * t), "force": 1e3 * np.cos(2 * np.pi * 4 * t)}
    return KnownLog(t, chans, {"acc_x": "g", "force": "kN"})


#: a writer of the known log in a format: (path, log) -> the channel names it reads back under
#: and the units the format carries (those it cannot hold read back as "")
Writer = Callable[[Path, KnownLog], tuple[dict[str, str], dict[str, str]]]


def check_reader(fmt: str, write: Writer, folder: Path) -> None:
    """The contract of registered log format ``fmt``: a file of each of its endings, written
    by ``write``, reads back (by ``read_record`` and by the reader itself) as a Record with the
    known time base, channel values and units, its source and sha256; an empty file, garbage
    and a missing file raise DataError naming the file."""
    from tbmcal.data import Record
    from tbmcal.data.readers import READERS, read_record

    reader, log = READERS[fmt], known_log()
    assert reader.name == fmt and reader.extensions
    for ext in reader.extensions:
        path = folder / f"known{ext}"
        names, units = write(path, log)
        for rec in (read_record(path), reader.read(path, None)):
            assert isinstance(rec, Record) and rec.format.startswith(fmt)
            np.testing.assert_allclose(rec.time - rec.time[0], log.time, rtol=0, atol=1e-12)
            assert rec.sample_rate_hz == pytest.approx(log.sample_rate_hz, rel=1e-9)
            for c, x in log.channels.items():
                np.testing.assert_allclose(rec.channels[names[c]], x, rtol=1e-12, atol=1e-12)
                assert rec.units.get(names[c], "") == units.get(c, "")
            assert rec.source == str(path)
            assert rec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
        for bad, content in (("empty", b""), ("garbage", bytes(range(256)) * 4)):
            p = folder / f"{bad}{ext}"
            p.write_bytes(content)
            with pytest.raises(DataError) as err:
                read_record(p)
            assert err.value.file == str(p), (bad, str(err.value))
    missing = folder / f"missing{reader.extensions[0]}"
    with pytest.raises(DataError) as err:
        read_record(missing)
    assert err.value.file == str(missing)


# -- templates -----------------------------------------------------------------------------------
def check_template(name: str) -> None:
    """The contract of registered template ``name``: its expansion is a valid explicit form
    that builds a model with positive natural frequencies, ``defaults`` and ``describe`` cover
    every parameter, and an unknown parameter is a ConfigError naming its key."""
    from tbmcal.model import build_model, modal_analysis
    from tbmcal.model.templates import TEMPLATES, defaults, describe, expand

    t = TEMPLATES[name]
    assert t.name == name and t.description
    form = expand(name, {})
    assert {"bodies", "springs"} <= set(form) <= {"bodies", "springs", "damping"}
    dofs = {f"{b['name']}.{d}" for b in form["bodies"] for d in b["dofs"]}
    assert dofs and all(b["mass"] > 0 for b in form["bodies"])
    springs = [s["name"] for s in form["springs"]]
    assert len(springs) == len(set(springs))
    for s in form["springs"]:
        assert s["k"] > 0
        refs = s["between"] if "between" in s else list(s["gauge"])
        assert all(r == "ground" or r in dofs for r in refs), s["name"]
    assert set(defaults(name)) == set(t.parameters)
    assert [row["name"] for row in describe(name)] == list(t.parameters)
    model = build_model({"template": name, "dt": 1e-3})
    assert model.n_dofs == len(dofs)
    f = modal_analysis(model).frequencies_hz
    assert np.all(np.isfinite(f)) and np.all(f > 0)
    with pytest.raises(ConfigError) as err:
        expand(name, {"no_such_parameter": 1.0})
    assert err.value.key == "model.parameters.no_such_parameter"
