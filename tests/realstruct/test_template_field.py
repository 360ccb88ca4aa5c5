"""Models with more modes than the logs show: the template field case.

The reduced TBM template (configs/tbm_reduced.yaml's) with four stiffnesses off their defaults
as the truth, driven by one realisation of the cutting loads (seed A), nine accelerometers:
generators.write_template_field_log integrates it independently of tbmcal (exact first-order
hold). The config knows another realisation (seed B), measures no load and fits
``targets: {metric: modal, modal: {output_only: true}}`` from the defaults. The sensors do not
see every mode of the symmetric machine; a good field fit must come out good: every stiffness
within 3 % and verdict good, for three truths × two realisation pairs.
"""

from __future__ import annotations

import numpy as np
import pytest
from generators import (
    TEMPLATE_TRUTHS,
    template_config,
    template_truth,
    write_template_field_log,
)

import tbmcal

pytestmark = pytest.mark.slow

#: (seed A of the log's loads and noise, seed B of the config's loads)
SEEDS = ((11, 22), (33, 44))
OPTIMIZER = {"name": "auto", "max_evals": 800, "smooth_evals": 800}
UNCERTAINTY = {"method": "laplace"}


@pytest.mark.parametrize("seeds", SEEDS, ids=["seeds11-22", "seeds33-44"])
@pytest.mark.parametrize("i", range(len(TEMPLATE_TRUTHS)), ids=["truth0", "truth1", "truth2"])
def test_template_field_case_good(tmp_path, i, seeds):
    seed_a, seed_b = seeds
    truth = template_truth(i)
    log = write_template_field_log(
        tmp_path / "field.csv", truth, load_seed=seed_a, noise_seed=seed_a
    )
    cfg = template_config(log, load_seed=seed_b, optimizer=OPTIMIZER, uncertainty=UNCERTAINTY)
    config = tbmcal.Config.from_dict(cfg, base_dir=tmp_path)
    r = tbmcal.fit(config, out=tmp_path / "run", seed=1, progress=False)
    err = {k: r.parameters[k].value / v - 1.0 for k, v in truth.items()}
    verdict = r.summary["verdict"]
    context = {
        "err_pct": {k: round(100 * e, 2) for k, e in err.items()},
        "intervals": {k: r.parameters[k].interval for k in truth},
        "verdict": verdict["status"],
        "reasons": verdict["reasons"],
    }
    assert r.status == "ok", context
    assert max(abs(e) for e in err.values()) < 0.03, context
    assert verdict["status"] == "good", context
    assert np.isfinite(r.objective_after), context
