"""Logs with more modes than the model: a planar 3-DOF shear building fitted to a building that
also twists (generators.write_torsion_building_log: x and θ per floor, the stiffness centre off
the mass centre, sensors off the centre line, the shake table's acceleration logged).

The logs show the three sway modes and the first torsional mode (13.5 Hz, between sway 1 and
2); the planar model can have only the sway modes. From the defaults (3e3 N/m per story, the
middle of log bounds 3e2-3e4) the fit must recover the planar stiffnesses within 3 %, report
the torsional mode as unmodelled (no model partner) in fit.json's verdict modes, and not fail.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from generators import BUILDING_TRUTHS, TorsionBuilding, building_config, write_torsion_building_log

import tbmcal
from tbmcal.calibration.objective import PENALTY

pytestmark = pytest.mark.slow

#: pinned search and intervals (small budgets: the modal metric and the FRF stage solve only
#: the eigenproblem / the frequency response per evaluation)
OPTIMIZERS = {
    "modal": {"name": "auto", "max_evals": 300, "smooth_evals": 300},
    "waveform": {"name": "auto", "max_evals": 200, "smooth_evals": 500},
}
UNCERTAINTY = {"method": "laplace"}


def _fit(tmp_path, i: int, metric: str):
    truth = TorsionBuilding(k=BUILDING_TRUTHS[i])
    log = write_torsion_building_log(tmp_path / f"building{i}.csv", truth, seed=i + 1)
    cfg = building_config(log, metric=metric, optimizer=OPTIMIZERS[metric],
                          uncertainty=UNCERTAINTY)  # fmt: skip
    config = tbmcal.Config.from_dict(cfg, base_dir=tmp_path)
    r = tbmcal.fit(config, out=tmp_path / f"run_{metric}_{i}", seed=1, progress=False)
    saved = json.loads((r.run_dir / "fit.json").read_text())
    return truth, r, saved


def _unpaired(row: dict) -> bool:
    """A verdict mode row whose measured mode has no model partner."""
    if "pairing" in row:
        return row["pairing"] == "unmodelled"
    return int(row.get("model_mode") or 0) < 1


def _rows_near(modes: list[dict], f_hz: float, tol: float = 0.02) -> list[dict]:
    return [
        r
        for r in modes
        if r.get("measured_hz") is not None and abs(r["measured_hz"] / f_hz - 1.0) <= tol
    ]


def _check(truth: TorsionBuilding, r, saved: dict) -> None:
    k = np.array([r.parameters[f"k{i + 1}"].value for i in range(3)])
    err = k / np.array(truth.k) - 1.0
    verdict = saved["verdict"]
    context = {"k_err_pct": np.round(100 * err, 2).tolist(), "status": saved["status"],
               "verdict": verdict["status"], "reasons": verdict["reasons"]}  # fmt: skip
    # the fit did not fail: the unmodelled mode must not make evaluations fail
    assert saved["status"] == "ok" and saved["ok"], context
    assert np.max(np.abs(err)) < 0.03, context
    # the torsional mode is in fit.json's verdict modes, as a measured mode with no partner
    (f_torsion,) = truth.torsion_frequencies()[truth.torsion_frequencies() < 45.0]
    rows = _rows_near(verdict["modes"], float(f_torsion))
    assert rows, (f_torsion, verdict["modes"])
    assert all(_unpaired(row) for row in rows), (f_torsion, rows)
    # and each sway mode is paired with a model mode within 3 % (partial pairing)
    for f in truth.sway_frequencies():
        near = _rows_near(verdict["modes"], float(f))
        assert near and not all(_unpaired(row) for row in near), (f, verdict["modes"])
        for row in near:
            if not _unpaired(row):
                assert abs(row["error_pct"]) < 3.0, (f, row)


@pytest.mark.parametrize("i", range(len(BUILDING_TRUTHS)), ids=["truth0", "truth1", "truth2"])
def test_modal_metric_with_an_unmodelled_mode(tmp_path, i):
    """``targets.metric: modal`` (input-output: the table is measured)."""
    truth, r, saved = _fit(tmp_path, i, "modal")
    _check(truth, r, saved)
    assert saved["metric"] == "modal"


@pytest.mark.parametrize("i", range(len(BUILDING_TRUTHS)), ids=["truth0", "truth1", "truth2"])
def test_auto_waveform_with_an_unmodelled_mode(tmp_path, i):
    """The default ``auto`` search on ``metric: waveform`` (staged on the FRF and the modes):
    its modal stage must score the unmodelled mode, not fail on every evaluation."""
    truth, r, saved = _fit(tmp_path, i, "waveform")
    _check(truth, r, saved)
    modal = [p for p in saved["phases"] if p["phase"] == "modal"]
    assert modal, [p["phase"] for p in saved["phases"]]
    assert all(p["fun"] < PENALTY for p in modal), modal
