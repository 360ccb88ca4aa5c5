"""A history.csv cut mid-line (a hard kill inside a batch's one write) resumes without
splitting a batch: the torn line goes with the rows of its batch before it (issue 21)."""

from __future__ import annotations

import numpy as np

from tbmcal.calibration.evaluations import Evaluations
from tbmcal.calibration.space import ParameterSpace

SPACE = ParameterSpace.from_config({"k": {"bounds": [1.0, 2.0]}, "c": {"bounds": [1.0, 2.0]}})


def _f(values):
    return [float(v["k"] + v["c"]) for v in values]


def test_a_batch_cut_mid_line_is_evaluated_again_under_its_number(tmp_path):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, _f, path=path)
    ev.evaluate_batch(np.array([[0.1, 0.2], [0.3, 0.4]]))  # batch 0
    ev.evaluate_batch(np.array([[0.5, 0.5], [0.6, 0.6], [0.7, 0.7]]))  # batch 1
    full = path.read_text()
    lines = full.splitlines(keepends=True)
    cut = len("".join(lines[:5])) + 9  # inside batch 1's third row
    path.write_text(full[:cut])
    calls = []

    def counting(values):
        calls.append(len(values))
        return _f(values)

    ev2 = Evaluations(SPACE, counting, path=path, resume=True)
    assert ev2.n_loaded == 2 and ev2.n_batches == 1  # batch 1 dropped whole
    ev2.evaluate_batch(np.array([[0.5, 0.5], [0.6, 0.6], [0.7, 0.7]]))
    assert calls == [3]
    assert path.read_text().split("\n")[1:3] == full.split("\n")[1:3]
    batches = [line.split(",")[1] for line in path.read_text().splitlines()[1:]]
    assert batches == ["0", "0", "1", "1", "1"]


def test_a_torn_line_too_short_to_name_its_batch_goes_alone(tmp_path):
    path = tmp_path / "history.csv"
    ev = Evaluations(SPACE, _f, path=path)
    ev.evaluate_batch(np.array([[0.1, 0.2], [0.3, 0.4]]))
    with open(path, "a") as f:
        f.write("2")
    ev2 = Evaluations(SPACE, _f, path=path, resume=True)
    assert ev2.n_loaded == 2
