"""A metric's behaviour is its methods: no module outside tbmcal/calibration/metric_kinds reads
a capability flag of a metric or compares a metric's name with a literal (each such branch is
a site a new metric would have to touch); the example metric still passes its contract."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest
from contracts import check_metric

from tbmcal.calibration.metric_kinds import METRICS, Metric, register_metric

PACKAGE = Path(__file__).resolve().parents[2] / "tbmcal"
OWN = PACKAGE / "calibration" / "metric_kinds"
FLAGS = {"waveform", "published", "smooth_first", "needs_excitation"}


def _outside() -> list[Path]:
    return [p for p in sorted(PACKAGE.rglob("*.py")) if OWN not in p.parents]


def _metric_like(node: ast.expr, *, kind: bool = True) -> bool:
    """An expression that names a metric: ``metric``, ``x.metric``, ``d.get("metric")``,
    ``d["metric"]``, their ``.name``; with ``kind``, also ``kind`` and ``x.kind`` (a word of
    other meanings too: what a flag is read on)."""
    words = ("metric", "kind") if kind else ("metric",)
    if isinstance(node, ast.Name):
        return node.id in words
    if isinstance(node, ast.Attribute):
        return node.attr in words or (node.attr == "name" and _metric_like(node.value))
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
        return node.func.attr == "get" and any(
            isinstance(a, ast.Constant) and a.value == "metric" for a in node.args
        )
    if isinstance(node, ast.Subscript):
        return isinstance(node.slice, ast.Constant) and node.slice.value == "metric"
    return False


def offences(source: str) -> list[str]:
    """The flag reads and metric-name comparisons in ``source``."""
    tree = ast.parse(source)
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in FLAGS:
            # a read of the attribute itself, or anything of it on a metric (Targets.published()
            # is a method of the targets section, not a flag)
            if id(node) not in called or _metric_like(node.value):
                out.append(f"{node.lineno}: {ast.unparse(node)}")
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            names = [s for s in sides if isinstance(s, ast.Constant) and s.value in METRICS]
            if names and any(_metric_like(s, kind=False) for s in sides):
                out.append(f"{node.lineno}: {ast.unparse(node)}")
    return out


def test_the_scan_sees_what_it_forbids():
    bad = (
        "if t.kind.waveform: pass\n"
        "if metric.needs_excitation: pass\n"
        "if obj.targets.metric == 'modal': pass\n"
        "if run.fit.get('metric') == 'waveform': pass\n"
        "if t.kind.published(): pass\n"
        "if t.kind.name != 'rms': pass\n"
    )
    assert len(offences(bad)) == 6
    fine = "x = targets.published(9.8)\nif item == 'rms': pass\nif p.kind == 'model': pass\n"
    assert offences(fine) == []


def test_no_module_outside_metric_kinds_branches_on_a_metric_flag_or_name():
    found = {
        str(p.relative_to(PACKAGE.parent)): hits
        for p in _outside()
        if (hits := offences(p.read_text(encoding="utf-8")))
    }
    assert found == {}


def test_the_metric_declares_no_capability_flags():
    assert not FLAGS & {f.name for f in dataclasses.fields(Metric)}
    for metric in METRICS.values():
        assert not FLAGS & set(vars(metric))


@pytest.fixture
def restored():
    saved = dict(METRICS)
    yield
    METRICS.clear()
    METRICS.update(saved)


def test_the_example_metric_takes_the_defaults_and_passes_its_contract(restored):
    from extension_examples.peak_metric import METRIC

    register_metric(METRIC)
    check_metric("peak")
    assert METRIC.wants_excitation() and not METRIC.accepts_published()
    assert METRIC.smooth_stand_ins() == () and METRIC.residual_blocks([]) is None
    assert not (METRIC.has_noise_floor() or METRIC.jackknife_intervals() or METRIC.plots_errors())
