"""How often does the verdict cry wolf, and how often does it catch a wrong fit?

Fits on logs from the independent chain generator (tests/chain_logs.py: exact first-order-hold
discretisation, 5 % sensor noise), from the defaults with the default strategy:

- good fits: measured force + waveform, and output-only + ``modal`` (the force on mass 2, no
  force channel), three truths × ``--seeds`` seeds each. A fit whose every stiffness is within
  3 % of the truth is *right*; the false-alarm rate is the share of right fits called suspect.
- wrong fits, where the tool should say suspect: a bound that excludes the truth (k1 limited to
  0.5e9–1.5e9 against 3e9), and a plain Hooke-Jeeves run (400 evaluations) from the middle of
  the bounds, which ends in a wrong basin on these logs.

Not a timing benchmark: it prints counts (``--json`` for the machine-readable form).
``--quick``: one seed, and one wrong fit of each kind.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from chain_logs import TRUTHS, chain_config, write_chain_log  # noqa: E402

from tbmcal.app.fitting import fit  # noqa: E402
from tbmcal.config.schema import config_from_dict  # noqa: E402


def _run(tmp: Path, truth, seed: int, **kw) -> dict:
    force_dof = kw.pop("force_dof", 0)
    log = write_chain_log(tmp / f"chain_{seed}_{force_dof}.csv", truth, seed=seed,
                          force_dof=force_dof)  # fmt: skip
    cfg = config_from_dict(chain_config(log, seed=seed, **kw), base_dir=tmp)
    r = fit(cfg, write=False, progress=False)
    err = [r.values[f"k{i + 1}"] / t - 1 for i, t in enumerate(truth)]
    return {"max_error_pct": round(100 * float(np.max(np.abs(err))), 3),
            "verdict": r.summary["verdict"]["status"],
            "reasons": r.summary["verdict"]["reasons"]}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=3)
    a = ap.parse_args()
    seeds = range(1, 2 if a.quick else a.seeds + 1)
    good: list[dict] = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for t, truth in enumerate(TRUTHS):
            for seed in seeds:
                for case, kw in (("waveform", {}),
                                 ("modal output-only", {"metric": "modal",
                                                        "measured_force": False,
                                                        "force_dof": 1})):  # fmt: skip
                    row = _run(tmp, truth, seed, **dict(kw))
                    good.append({"case": case, "truth": t, "seed": seed, **row})
        wrong = [{"case": "bound excludes k1", **_run(tmp, TRUTHS[0], 1,
                                                       bounds={"k1": (5e8, 1.5e9)})},
                 {"case": "hooke-jeeves from the middle",
                  **_run(tmp, TRUTHS[2], 1, optimizer={"name": "hooke-jeeves",
                                                        "max_evals": 400})}]  # fmt: skip
    right = [g for g in good if g["max_error_pct"] < 3.0]
    false_alarms = [g for g in right if g["verdict"] != "good"]
    really_wrong = [w for w in wrong if w["max_error_pct"] >= 3.0]
    caught = [w for w in really_wrong if w["verdict"] == "suspect"]
    out = {
        "good_fits": len(good),
        "right_fits": len(right),
        "false_alarms": len(false_alarms),
        "false_alarm_rate": round(len(false_alarms) / max(len(right), 1), 4),
        "wrong_fits": len(really_wrong),
        "wrong_fits_caught": len(caught),
        "fits": good + wrong,
    }
    if a.json:
        print(json.dumps(out, indent=1))
        return
    for g in good + wrong:
        print(f"{g['case']:<30} truth {g.get('truth', '-')} seed {g.get('seed', 1)}: "
              f"max error {g['max_error_pct']:.3g} %, {g['verdict']}")  # fmt: skip
    print(f"false alarms: {len(false_alarms)} of {len(right)} right fits "
          f"({100 * out['false_alarm_rate']:.3g} %); wrong fits caught: {len(caught)} of "
          f"{len(really_wrong)}")  # fmt: skip


if __name__ == "__main__":
    main()
