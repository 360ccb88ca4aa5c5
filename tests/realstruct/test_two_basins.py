"""Two basins that fit equally well: a 5-mass chain, output-only, a random force on mass 1.

Logs from tests/chain_logs.py (exact first-order-hold discretisation, 5 % sensor noise), fitted
with ``metric: modal`` on the output-only modes from the middle of bounds spanning a factor 25.
With sensors on masses 3-5 only (none on the loaded mass) the logs show the first three modes,
and those modes' frequencies and shapes at masses 3-5 do not fix k1-k3: another chain fits them
exactly (test_premise_second_chain_with_the_same_visible_modes, independent of tbmcal). The fit
must then say it does not know k1-k3 (not determined, or intervals that cover the truth) and
come out suspect; with a sensor on the loaded mass they are determined and the verdict good.
"""

from __future__ import annotations

import numpy as np
import pytest
from chain_logs import chain_config, chain_modes, write_chain_log
from scipy.optimize import least_squares

import tbmcal

MASSES5 = (2.4e5, 1.2e5, 1.0e5, 8.0e4, 4.0e4)
TRUTH5 = (3.0e9, 1.5e9, 1.2e9, 1.0e9, 6.0e8)
FORCE_DOF = 0  # mass 1
WITHOUT = (2, 3, 4)  # masses 3-5: no sensor on the loaded mass
WITH = (0, 2, 3, 4)  # and one on it
AMBIGUOUS = ("k1", "k2", "k3")  # the stiffnesses below the lowest sensor of WITHOUT
VISIBLE_MODES = 3  # what identification finds in the WITHOUT logs (modes 1-3)
OPTIMIZER = {"name": "auto", "max_evals": 1000, "smooth_evals": 1000}
UNCERTAINTY = {"method": "laplace"}


def _visible(k, sensors, n_modes):
    f, v = chain_modes(MASSES5, k)
    return f[:n_modes], v[list(sensors), :n_modes]


def test_premise_second_chain_with_the_same_visible_modes():
    """Independent of tbmcal: a chain with k4, k5 as the truth's and k1-k3 far from it has
    the truth's first three frequencies and the same shapes at masses 3-5 (MAC 1)."""
    f0, s0 = _visible(TRUTH5, WITHOUT, VISIBLE_MODES)

    def residual(lk):
        f, s = _visible(np.r_[np.exp(lk), TRUTH5[3:]], WITHOUT, VISIBLE_MODES)
        mac = np.sum(s * s0, 0) ** 2 / (np.sum(s * s, 0) * np.sum(s0 * s0, 0))
        return np.r_[f / f0 - 1.0, np.sqrt(np.clip(1.0 - mac, 0.0, None))]

    start = np.log(TRUTH5[:3]) + np.log([0.8, 0.8, 1.5])
    r = least_squares(residual, start, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    other = np.exp(r.x) / np.array(TRUTH5[:3]) - 1.0
    assert np.max(np.abs(r.fun)) < 1e-6, r.fun
    assert np.max(np.abs(other)) > 0.1, other  # a distinct chain, not the truth again


def _fit(tmp_path, sensors, seed=1):
    log = write_chain_log(tmp_path / "chain5.csv", TRUTH5, m=MASSES5, seed=seed,
                          sensors=sensors, force_dof=FORCE_DOF)  # fmt: skip
    cfg = chain_config(log, m=MASSES5, measured_force=False, metric="modal", seed=seed,
                       optimizer=OPTIMIZER)  # fmt: skip
    cfg["calibrate"]["uncertainty"] = UNCERTAINTY
    r = tbmcal.fit(tbmcal.Config.from_dict(cfg, base_dir=tmp_path), out=tmp_path / "run",
                   seed=seed, progress=False)  # fmt: skip
    truth = {f"k{i + 1}": k for i, k in enumerate(TRUTH5)}
    context = {
        name: {
            "err_pct": round(100 * (e.value / truth[name] - 1), 2),
            "interval_pct": e.interval
            and [round(100 * (b / truth[name] - 1), 2) for b in e.interval],
            "determined": e.determined,
        }
        for name, e in r.parameters.items()
    }
    context["verdict"] = r.summary["verdict"]["status"]
    context["reasons"] = r.summary["verdict"]["reasons"]
    return r, truth, context


@pytest.mark.slow
def test_no_sensor_on_the_loaded_mass_is_not_sure(tmp_path):
    """Measured (seed 1): the fit ends on the sibling (k2 -10 %, k3 +30 %, objective 1.815e-4);
    five of the jackknife's eight blocks fall into the truth's basin, 0.08 of the unit range
    away, inside the local interval (k3 -32 / +151 %) but behind a ridge: a near rival
    (calibration.basins) with the same objective, so k2 and k3 are not determined and the
    verdict is suspect. Exact modes have just these two chains (64 Sobol starts of the
    premise's residual): the truth and k1 -4 %, k2 -10 %, k3 +23 %."""
    r, truth, context = _fit(tmp_path, WITHOUT)
    assert r.status == "ok", context
    for name in AMBIGUOUS:
        e = r.parameters[name]
        covered = e.interval is not None and e.interval[0] <= truth[name] <= e.interval[1]
        assert e.determined is False or covered, (name, context)
    assert r.summary["verdict"]["status"] == "suspect", context


@pytest.mark.slow
def test_sensor_on_the_loaded_mass_is_determined_and_good(tmp_path):
    r, truth, context = _fit(tmp_path, WITH)
    assert r.status == "ok", context
    assert all(e.determined is True for e in r.parameters.values()), context
    assert r.summary["verdict"]["status"] == "good", context
