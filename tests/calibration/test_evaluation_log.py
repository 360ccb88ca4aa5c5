"""Evaluation log: history.csv rows, cache, KeyboardInterrupt safety, exact resume."""

from __future__ import annotations

import csv
import os
from collections import Counter

import numpy as np
import pytest

from tbmcal.calibration.evaluations import (
    Evaluations,
    atomic_write_text,
    load_history,
    point_key,
)
from tbmcal.calibration.optimizers import HookeJeeves, LeastSquares
from tbmcal.calibration.space import ParameterSpace
from tbmcal.exceptions import ConfigError

SPACE = ParameterSpace.from_config(
    {
        "k_hdl1": {"bounds": [3.0e8, 2.5e9], "scale": "log"},
        "k_adl1": {
            "bounds": [3.0e9, 2.0e10],
            "drives": ["k_adl1_1", "k_adl1_2"],
            "split": "equal",
        },
        "c": {"value": 7.0, "fixed": True},
    }
)


def objective(t: dict[str, float]) -> float:
    """Rosenbrock-like in the unit coordinates of the physical values the model receives."""
    u = SPACE.to_unit({"k_hdl1": t["k_hdl1"], "k_adl1": t["k_adl1_1"] + t["k_adl1_2"]})
    a = -2.2 + 4.4 * u
    assert t["c"] == 7.0
    return float((1 - a[0]) ** 2 + 100 * (a[1] - a[0] ** 2) ** 2)


class Counting:
    """Batch function that counts calls per distinct point; optionally interrupts at call k."""

    def __init__(self, interrupt_at: int | None = None, stream: bool = True):
        self.calls: Counter = Counter()
        self.n = 0
        self.interrupt_at = interrupt_at
        self.stream = stream

    def _one(self, t):
        if self.interrupt_at is not None and self.n + 1 == self.interrupt_at:
            raise KeyboardInterrupt
        self.n += 1
        self.calls[tuple(sorted(t.items()))] += 1
        return objective(t)

    def __call__(self, targets):
        if self.stream:
            return (self._one(t) for t in targets)
        return np.array([self._one(t) for t in targets])


def read_rows(path):
    text = path.read_text()
    assert text.endswith("\n")
    rows = list(csv.reader(text.splitlines()))
    assert all(len(r) == len(rows[0]) for r in rows)
    return rows[0], rows[1:]


HJ = HookeJeeves(max_evals=150, step=0.2)
X0 = np.array([0.25, 0.75])


def test_history_columns_and_rows(tmp_path):
    fn = Counting()
    ev = Evaluations(SPACE, fn, path=tmp_path / "history.csv")
    res = HJ.minimize(ev, x0=X0)
    header, rows = read_rows(tmp_path / "history.csv")
    assert header[:6] == ["index", "batch", "stage", "k_hdl1", "k_adl1", "c"]
    assert header[6:10] == ["objective", "status", "best", "elapsed_s"]
    assert header[10:] == ["unit.k_hdl1", "unit.k_adl1", "residuals"]
    assert len(rows) == res.nfev == fn.n
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    assert {r[2] for r in rows} == {"hooke-jeeves"}  # the tracker's phase
    best = [float(r[6]) for r in rows if r[8] == "1"]
    assert best == sorted(best, reverse=True) and best[-1] == res.fun
    assert {r[5] for r in rows} == {"7.0"}
    df = load_history(tmp_path / "history.csv")
    assert list(df.columns) == header and len(df) == len(rows)
    # physical values are exact for the unit coordinates
    r = rows[-1]
    np.testing.assert_allclose(
        SPACE.from_unit([float(r[10]), float(r[11])]), [float(r[3]), float(r[4])], rtol=1e-15
    )


def test_cache_never_evaluates_a_point_twice(tmp_path):
    fn = Counting(stream=False)
    ev = Evaluations(SPACE, fn, path=tmp_path / "h.csv")
    X = np.array([[0.1, 0.2], [0.1, 0.2], [0.3, 0.4]])
    F = ev.evaluate_batch(X)
    assert F[0] == F[1] and fn.n == 2
    ev.evaluate_batch(X[::-1] + 1e-14)  # within the 12-decimal key
    assert fn.n == 2
    assert ev.lookup([0.3, 0.4]) == F[2]
    assert max(fn.calls.values()) == 1
    _, rows = read_rows(tmp_path / "h.csv")
    assert len(rows) == 2


@pytest.mark.parametrize("stream", [True, False], ids=["streamed", "batch"])
def test_interrupt_then_resume_equals_uninterrupted(tmp_path, stream):
    full_fn = Counting(stream=stream)
    full = HJ.minimize(Evaluations(SPACE, full_fn, path=tmp_path / "full.csv"), x0=X0)
    assert full.nfev == 150

    path = tmp_path / "run" / "history.csv"
    first = Counting(interrupt_at=60, stream=stream)
    with pytest.raises(KeyboardInterrupt):
        HJ.minimize(Evaluations(SPACE, first, path=path), x0=X0)
    _, rows = read_rows(path)  # consistent: whole rows only
    assert len(rows) == (59 if stream else len(rows))
    assert 0 < len(rows) <= 59

    second = Counting(stream=stream)
    ev = Evaluations(SPACE, second, path=path, resume=True)
    assert ev.n_loaded == len(rows)
    resumed = HJ.minimize(ev, x0=X0)

    assert resumed == full
    overall = first.calls + second.calls
    assert len(overall) == full.nfev
    if stream:  # results recorded as they arrive: once per distinct point, overall
        assert set(overall.values()) == {1}
    else:  # a whole-batch call loses the batch in flight (at most 2n + 1 = 5 points)
        twice = [p for p, c in overall.items() if c == 2]
        assert set(overall.values()) <= {1, 2} and len(twice) <= 5
        assert len(twice) == first.n - len(rows)
    _, rows2 = read_rows(path)
    assert [int(r[0]) for r in rows2] == list(range(full.nfev))
    _, rows_full = read_rows(tmp_path / "full.csv")
    # same points and objectives as the uninterrupted run, in the same order
    assert [r[2:6] for r in rows2] == [r[2:6] for r in rows_full]


def test_resume_drops_a_torn_last_row(tmp_path):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, Counting(stream=False), path=path)
    ev.evaluate_batch(np.array([[0.1, 0.2], [0.3, 0.4]]))
    with open(path, "a") as f:
        f.write("2,1,3.1e8,4")  # a hard kill mid-write
    fn = Counting(stream=False)
    ev2 = Evaluations(SPACE, fn, path=path, resume=True)
    assert ev2.n_loaded == 2
    ev2.evaluate_batch(np.array([[0.1, 0.2], [0.5, 0.5]]))
    assert fn.n == 1
    _, rows = read_rows(path)
    assert [r[0] for r in rows] == ["0", "1", "2"]


def test_resume_with_other_parameters_is_an_error(tmp_path):
    path = tmp_path / "history.csv"
    Evaluations(SPACE, Counting(), path=path)
    other = ParameterSpace.from_config({"k": {"bounds": [1, 2]}})
    with pytest.raises(ConfigError, match="cannot resume") as err:
        Evaluations(other, Counting(), path=path, resume=True)
    assert err.value.file == str(path)


def test_failed_and_penalty_rows(tmp_path):
    path = tmp_path / "history.csv"
    vals = iter([np.inf, np.nan, 1e12, 3.0])
    ev = Evaluations(SPACE, lambda ts: [next(vals) for _ in ts], path=path, penalty=1e10)
    F = ev.evaluate_batch(np.array([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]]))
    np.testing.assert_array_equal(F, [np.inf, np.inf, 1e12, 3.0])
    _, rows = read_rows(path)
    assert [r[7] for r in rows] == ["failed", "failed", "failed", "ok"]
    assert [r[8] for r in rows] == ["0", "0", "0", "1"]
    assert ev.best_objective == 3.0


def test_residuals_are_logged_and_replayed(tmp_path):
    path = tmp_path / "history.csv"
    calls = []

    def fn(targets):
        calls.extend(targets)
        u = np.array([SPACE.to_unit({"k_hdl1": t["k_hdl1"], "k_adl1": 2 * t["k_adl1_1"]})
                      for t in targets])  # fmt: skip
        R = u - np.array([0.3, 0.6])
        return np.sum(R**2, axis=1), R

    ev = Evaluations(SPACE, fn, path=path, residuals=True)
    res = LeastSquares(max_evals=100).minimize(ev, x0=X0)
    np.testing.assert_allclose(res.x, [0.3, 0.6], atol=1e-6)
    n = len(calls)
    assert n == res.nfev
    ev2 = Evaluations(SPACE, fn, path=path, residuals=True, resume=True)
    again = LeastSquares(max_evals=100).minimize(ev2, x0=X0)
    assert again == res and len(calls) == n  # everything replayed from history.csv


def test_atomic_write_text(tmp_path):
    p = tmp_path / "sub" / "state.json"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert os.listdir(p.parent) == ["state.json"]


def test_point_key_rounding():
    assert point_key([0.1 + 0.2, 0.0]) == point_key([0.3, -0.0])
    assert point_key([0.3, 0.0]) != point_key([0.3 + 1e-9, 0.0])
