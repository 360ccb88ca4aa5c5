"""The evaluation log on resume: long residual vectors come back from history_residuals.bin (a
resumed least-squares run simulates nothing twice), a point re-run only for its residuals adds
no row, a torn residual record is cut, and a row that does not read back is an error naming
its line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tbmcal.calibration.evaluations import RESIDUALS_MAGIC, Evaluations
from tbmcal.calibration.optimizers import LeastSquares
from tbmcal.calibration.space import ParameterSpace
from tbmcal.exceptions import DataError

SPACE = ParameterSpace.from_config(
    {"a": {"bounds": [1.0, 10.0], "scale": "log"}, "b": {"bounds": [-1.0, 1.0]}}
)
T = np.linspace(0.0, 1.0, 500)  # a residual vector longer than history.csv keeps


class Waveform:
    """A waveform-like residual (500 samples); counts the points it simulates, optionally
    interrupting (KeyboardInterrupt) at its n-th point."""

    def __init__(self, interrupt_at: int | None = None):
        self.points: list[tuple[float, float]] = []
        self.interrupt_at = interrupt_at

    def __call__(self, targets):
        F, R = [], []
        for t in targets:
            if self.interrupt_at is not None and len(self.points) + 1 == self.interrupt_at:
                raise KeyboardInterrupt
            self.points.append((t["a"], t["b"]))
            r = np.sin(2 * np.pi * t["a"] * T) + t["b"] - (np.sin(2 * np.pi * 3.3 * T) + 0.2)
            F.append(float(np.sqrt(np.mean(r**2))))
            R.append(r)
        return np.array(F), np.array(R)


X0 = np.array([0.45, 0.5])


def _ls():
    return LeastSquares(max_evals=80)


def _points(path):
    h = pd.read_csv(path)
    return [tuple(r) for r in h[["unit.a", "unit.b"]].to_numpy()]


@pytest.mark.parametrize("store", [False, True], ids=["requested", "all"])
def test_interrupted_least_squares_resumes_without_simulating_twice(tmp_path, store):
    full_fn = Waveform()
    full = _ls().minimize(Evaluations(SPACE, full_fn, path=tmp_path / "full.csv",
                                      residuals=True, store_residuals=store), x0=X0)  # fmt: skip
    assert full.nfev > 15
    path = tmp_path / "history.csv"
    first = Waveform(interrupt_at=12)
    with pytest.raises(KeyboardInterrupt):
        _ls().minimize(Evaluations(SPACE, first, path=path, residuals=True,
                                   store_residuals=store), x0=X0)  # fmt: skip
    assert (tmp_path / "history_residuals.bin").read_bytes().startswith(RESIDUALS_MAGIC)
    n_done = len(pd.read_csv(path))
    assert 0 < n_done <= 11
    second = Waveform()
    ev = Evaluations(SPACE, second, path=path, residuals=True, resume=True,
                     store_residuals=store)  # fmt: skip
    again = _ls().minimize(ev, x0=X0)
    assert again == full
    assert len(second.points) == full.nfev - n_done  # only the points not in history.csv
    assert ev.n_recomputed == 0
    points = _points(path)
    assert points == _points(tmp_path / "full.csv") and len(set(points)) == len(points)


def test_a_point_rerun_for_its_residuals_adds_no_row(tmp_path):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, Waveform(), path=path, residuals=True)
    ev.evaluate_batch(np.array([[0.2, 0.3], [0.4, 0.5]]))  # residuals not asked for: not stored
    fn = Waveform()
    ev2 = Evaluations(SPACE, fn, path=path, residuals=True, resume=True)
    R = ev2.residuals_batch(np.array([[0.4, 0.5]]))
    assert R.shape == (1, T.size) and len(fn.points) == 1
    assert ev2.n_recomputed == 1 and ev2.count == 2 and len(pd.read_csv(path)) == 2
    fn3 = Waveform()  # now stored: read back, not simulated
    ev3 = Evaluations(SPACE, fn3, path=path, residuals=True, resume=True)
    np.testing.assert_array_equal(ev3.residuals_batch(np.array([[0.4, 0.5]])), R)
    assert fn3.points == []


def test_a_torn_residual_record_is_cut(tmp_path):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, Waveform(), path=path, residuals=True, store_residuals=True)
    ev.evaluate_batch(np.array([[0.2, 0.3], [0.4, 0.5]]))
    side = tmp_path / "history_residuals.bin"
    whole = side.stat().st_size
    with open(side, "ab") as f:
        f.write(b"\x02\x00\x00\x00\x00\x00\x00\x00\xf4\x01")  # a hard kill mid-record
    fn = Waveform()
    ev2 = Evaluations(SPACE, fn, path=path, residuals=True, resume=True)
    assert side.stat().st_size == whole
    ev2.residuals_batch(np.array([[0.2, 0.3], [0.4, 0.5]]))
    assert fn.points == []


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: "", "line 3: expected 12 fields, found an empty line"),
        (lambda r: r.replace(",ok,", ",fine,"), "line 3: status: expected ok or failed"),
        (lambda r: "7" + r[1:], "line 3: index 7 out of sequence (expected 1)"),
        (lambda r: r.rsplit(",", 3)[0] + ",x,0.5,", "line 3: unit.a: expected a number"),
        (lambda r: r.rsplit(",", 3)[0] + ",1.5,0.5,", "line 3: unit.*: expected unit-cube"),
    ],
)
def test_a_garbage_row_is_an_error_naming_file_and_line(tmp_path, edit, message):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, Waveform(), path=path, residuals=True)
    ev.evaluate_batch(np.array([[0.1, 0.2], [0.3, 0.4]]))
    lines = path.read_text().splitlines()
    lines[2] = edit(lines[2])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError) as err:
        Evaluations(SPACE, Waveform(), path=path, residuals=True, resume=True)
    assert err.value.file == str(path)
    assert str(err.value).startswith(f"{path}: {message}")
