"""Confidence that means it: output-only modal intervals cover the truth in at least 90 % of
draws.

Twenty draws of a 3-mass chain (tests/chain_logs.py: exact first-order-hold discretisation,
5 % sensor noise, a random force on mass 2 that the config does not know, sensors on all three
masses): truths drawn log-uniformly from 6e8-3e9 N/m (well inside the fit's bounds, which
span a factor 25), each with its own noise and force realisation. Each is fitted with
``metric: modal`` on the output-only modes and Laplace intervals; the 95 % intervals must
contain the truth in at least 90 % of the draws, for every stiffness and over all of them (a
failed fit gives no interval: it counts as a miss).
"""

from __future__ import annotations

import numpy as np
import pytest
from chain_logs import chain_config, write_chain_log

import tbmcal

pytestmark = pytest.mark.slow

MASSES3 = (2.4e5, 1.2e5, 8.0e4)
N_DRAWS = 20
K_RANGE = (6.0e8, 3.0e9)
MIN_COVERAGE = 0.9
OPTIMIZER = {"name": "auto", "max_evals": 1000, "smooth_evals": 1000}
UNCERTAINTY = {"method": "laplace"}


def test_output_only_modal_intervals_cover_the_truth(tmp_path):
    rng = np.random.default_rng(2019)
    lo, hi = np.log(K_RANGE)
    names = [f"k{i + 1}" for i in range(len(MASSES3))]
    hits = {n: [] for n in names}
    rows, failed = [], []
    for draw in range(N_DRAWS):
        truth = tuple(float(k) for k in np.exp(rng.uniform(lo, hi, len(MASSES3))))
        seed = 100 + draw
        log = write_chain_log(tmp_path / f"chain{draw}.csv", truth, m=MASSES3, seed=seed,
                              sensors=(0, 1, 2), force_dof=1, duration_s=30.0)  # fmt: skip
        cfg = chain_config(log, m=MASSES3, measured_force=False, metric="modal", seed=seed,
                           optimizer=OPTIMIZER)  # fmt: skip
        cfg["calibrate"]["uncertainty"] = UNCERTAINTY
        r = tbmcal.fit(tbmcal.Config.from_dict(cfg, base_dir=tmp_path), write=False,
                       seed=seed, progress=False)  # fmt: skip
        if r.status != "ok":  # no interval from a failed fit: it covers nothing
            failed.append(f"draw {draw}: {r.summary['verdict']['reasons'][:2]}")
        for n, k in zip(names, truth, strict=True):
            e = r.parameters[n]
            inside = e.interval is not None and e.interval[0] <= k <= e.interval[1]
            hits[n].append(inside)
            if not inside:
                iv = e.interval and [f"{100 * (b / k - 1):+.1f}%" for b in e.interval]
                rows.append(f"draw {draw} {n}: {100 * (e.value / k - 1):+.1f}% interval {iv} "
                            f"determined {e.determined}")  # fmt: skip
    per = {n: float(np.mean(v)) for n, v in hits.items()}
    overall = float(np.mean([x for v in hits.values() for x in v]))
    context = "\n".join([f"per parameter {per}, overall {overall:.3f}", *rows, *failed])
    assert overall >= MIN_COVERAGE, context
    assert all(c >= MIN_COVERAGE for c in per.values()), context
