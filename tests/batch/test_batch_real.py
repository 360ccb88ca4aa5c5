"""A batch over each real building's records (issue 19 part 5): the Berkeley shake table's
stiff 3-story under three events (Bonus, Northridge, Sine 1.0) and its 1-story under six. The
structure did not change between the records, so no stiffness drift may be flagged.

Each record is a set of files, one per sensor: ``batch.files`` groups them by the record's
name (``Stiff_3_story__{log}__Ground_Floor.csv`` ...), with the repository's configs otherwise
as they are, but for the sensors of the 3-story's second session. The config is written for
the Bonus record, whose ``1st_Floor`` sensor reads reversed (correlation with the table below
the first mode −0.98) and whose ``1st_Floor`` and ``2nd_Floor`` files sat on levels 2 and 1.
In the Northridge and Sine 1.0 records (2025-03-06) the same files correlate +0.99, +0.98,
+0.97 with the table and their quasi-static gains rise as named (1.13, 1.25, 1.30): the
sensors were mounted as named. ``batch.overrides`` says so for those two logs; with the Bonus
mapping both fits are suspect (Northridge: k2 at its upper bound, k3 −88 %, objective 0.985;
as mounted: verdict good, 0.40, modes 7.93, 25.07, 39.80 Hz).

The 1-story's second sine trial (2 cm, 2 Hz) comes out +3.0 % in k_story against El Centro
trial 1 (22.35 Hz fitted, 22.10 Hz identified, against 21.96 Hz), at waveform z 4.9: the
waveform's interval is conditional on the model, whose form cannot carry what the sine drive
does to the response. Both fits record the model-form gap (the modes alone give 3454 and 3409
N/m), and the modes' estimates differ by z 0.76 with their block-jackknife errors: the drift
is not confirmed by the modes and not flagged (batch_tables.drift_frame).

The records beyond the two the repository ships are in ``../shared`` beside the repository;
the test skips, saying so, where that folder is absent.
"""

from __future__ import annotations

import pytest
import yaml
from batch_logs import ROOT

from tbmcal.app.batch import run_batch

SHARED = ROOT.parent / "shared" / "data" / "real" / "berkeley_shake_table"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not SHARED.is_dir(),
        reason=f"the shake-table records of this test are not here ({SHARED} is absent: it is "
        "the ../shared folder beside the repository)",
    ),
]

BUILDINGS = {
    "three_story": (
        "berkeley_three_story.yaml",
        "Stiff_3_story",
        {"table": "Ground_Floor", "f1": "1st_Floor", "f2": "2nd_Floor", "f3": "3rd_Floor"},
        3,
    ),
    "one_story": (
        "berkeley_one_story.yaml",
        "Stiff_1_story",
        {"table": "Ground_Floor", "top": "Top_Floor"},
        6,
    ),  # fmt: skip
}


def _config(tmp_path, building: str):
    name, prefix, parts, _ = BUILDINGS[building]
    data = yaml.safe_load((ROOT / "configs" / name).read_text())
    files = {k: f"{prefix}__{{log}}__{v}.csv" for k, v in parts.items()}
    first = sorted(SHARED.glob(files["table"].replace("{log}", "*")))[0]
    rec = first.name[len(prefix) + 2 : -len("__Ground_Floor.csv")]
    data["measurement"]["file"] = {
        k: str(SHARED / f.replace("{log}", rec)) for k, f in files.items()
    }
    data["batch"] = {"files": files}
    if building == "three_story":
        as_named = {
            "measurement": {"channels": {"f1.Acc_X": {"sign": 1}}},
            "sensors": [
                {"name": "floor1_x", "channel": "f1.Acc_X", "dof": "floor1.x"},
                {"name": "floor2_x", "channel": "f2.Acc_X", "dof": "floor2.x"},
                {"name": "roof_x", "channel": "f3.Acc_X", "dof": "roof.x"},
            ],
        }
        data["batch"]["overrides"] = {"Northridge": as_named, "Sine_1.0": as_named}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _table(res) -> str:
    """Per log: outcome, start, verdict, each stiffness with its interval; the drift rows."""
    lines = [f"reference: {res.reference} ({res.reference_reason})"]
    for lg in res.logs:
        s = lg.summary or {}
        ks = [
            f"{n} {p['value']:.0f} [{(p.get('interval_95') or [0, 0])[0]:.0f}, "
            f"{(p.get('interval_95') or [0, 0])[1]:.0f}]" + ("" if p.get("determined") else " (u)")
            for n, p in (s.get("parameters") or {}).items()
            if n.startswith("k")
        ]
        verdict = (s.get("verdict") or {}).get("status", "")
        obj = s.get("objective_after", float("nan"))
        line = f"{lg.name}: {lg.result} {lg.start} {verdict} obj {obj:.3f}; " + "; ".join(ks)
        line += f" | {lg.reason}" if lg.reason else ""
        line += f" | {lg.start_reason}" if "refitted" in lg.start_reason else ""
        lines.append(line)
    d = res.drift
    for r in d[d["parameter"].str.startswith("k")].itertuples():
        lines.append(f"  {r.log} {r.parameter}: {r.change_pct:+.2f} % z {r.z:.2f} "
                     f"flagged {r.flagged} {r.note}")  # fmt: skip
    return "\n".join(lines)


@pytest.mark.parametrize("building", ["three_story", "one_story"])
def test_a_batch_over_one_buildings_records_flags_no_stiffness_drift(building, tmp_path):
    cfg = _config(tmp_path, building)
    res = run_batch(cfg, SHARED, out=tmp_path / "out", progress=False)
    table = _table(res)
    print(f"\n{building}\n{table}")
    assert len(res.logs) == BUILDINGS[building][3], table
    # every record is calibrated, or fails on its own data (the 1-story's Northridge trial 2
    # has a repeated time stamp in its top sensor's file), never for another reason
    assert res.other_failures == 0, table
    assert sum(lg.result == "ok" for lg in res.logs) >= len(res.logs) - 1, table
    # the drift reference is not a suspect fit when a fit that is not suspect exists
    ok = [lg for lg in res.logs if lg.result == "ok"]
    ref = next(lg for lg in ok if lg.name == res.reference)
    if any(lg.summary["verdict"]["status"] != "suspect" for lg in ok):
        assert ref.summary["verdict"]["status"] != "suspect", table
    stiff = res.drift[res.drift["parameter"].str.startswith("k")]
    assert len(stiff) == len(ok) * (3 if building == "three_story" else 1)
    assert not stiff["flagged"].any(), table
