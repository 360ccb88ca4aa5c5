"""Every Berkeley shake-table record of the stiff 3-story (Bonus, Northridge, Sine 1.0) and of
the 1-story (six records), fitted with the repository's configs (configs/berkeley_*.yaml: the
same sensor mapping, signs, alignment, filter, model and search; the segment cut to each
record's length).

Per record: (a) seeds 1-5 agree within their intervals: each seed's estimate lies inside every
other seed's 95 % interval, unless that seed says it does not know (``determined: false``);
(b) every mode of each fitted model within the compared band lies within 1 % of a mode that
``tbmcal identify`` finds on that record.

Only three of these records travel with the repository (measurements/real/); the others are
read from the shared data folder beside the repository and the tests skip where it is absent.
"""

from __future__ import annotations

import copy
import warnings
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS, ROOT

import tbmcal
from tbmcal.app.identify import identify

pytestmark = pytest.mark.slow

SHARED_LOGS = ROOT.parent / "shared" / "data" / "real" / "berkeley_shake_table"
THREE = ("Bonus_Event", "Northridge", "Sine_1.0")
ONE = (
    "El_Centro_Trial_1",
    "El_Centro_Trial_2",
    "Northridge_Trial_1",
    "Northridge_Trial_2",
    "Sine_Wave_Trial_1_2cm_2Hz",
    "Sine_Wave_Trial_2_2cm_2Hz",
)
SEEDS = (1, 2, 3, 4, 5)
START_S, END_MARGIN_S, MAX_SEGMENT_S = 2.0, 1.5, 30.0
MODE_TOL = 0.01
#: the Xsens clock (README beside the logs); records whose own stamps are unusable are read at it
XSENS_RATE_HZ = 120.0048
#: records with a dropped packet: Northridge trial 2's top sensor skips one step at sample 2693
#: and repeats that stamp on a row of NaN, which tbmcal rejects as a time column; their samples
#: are placed at the rate and the NaN row filled (22.4 s, after the compared segment)
STAMPS_UNUSABLE = ("Northridge_Trial_2",)
UNCERTAINTY = {"method": "laplace"}
#: the 3-story's second session (2025-03-06): its sensors were mounted as the files are named
#: (the 1st_Floor file correlates +0.99 with the table below the first mode, not −0.98 as in
#: the Bonus record the config is written for; quasi-static gains 1.13, 1.25, 1.30 up the
#: building): the config's sign and crossed mapping are the Bonus record's only
AS_MOUNTED = ("Northridge", "Sine_1.0")
AS_NAMED_SENSORS = [
    {"name": "floor1_x", "channel": "f1.Acc_X", "dof": "floor1.x"},
    {"name": "floor2_x", "channel": "f2.Acc_X", "dof": "floor2.x"},
    {"name": "roof_x", "channel": "f3.Acc_X", "dof": "roof.x"},
]


def _need_logs() -> None:
    if not SHARED_LOGS.is_dir():
        pytest.skip(
            f"the shared Berkeley records are not at {SHARED_LOGS} (the folder beside the "
            "repository): only a full checkout with the shared data has all nine"
        )


def _length_s(path: Path) -> float:
    """Seconds of samples in an Xsens CSV (120.0048 Hz; metadata and the zero row left out)."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        rows = sum(1 for line in fh if line[:1].isdigit())
    return (rows - 1) / 120.0048


def _config(kind: str, record: str) -> tbmcal.Config:
    """The repository's config for ``kind`` (three / one) on ``record``'s files."""
    path = CONFIGS / ("berkeley_three_story.yaml" if kind == "three" else "berkeley_one_story.yaml")
    data = copy.deepcopy(yaml.safe_load(path.read_text(encoding="utf-8")))
    prefix = f"Stiff_{'3' if kind == 'three' else '1'}_story__{record}__"
    files = data["measurement"]["file"]
    floors = {"table": "Ground", "f1": "1st", "f2": "2nd", "f3": "3rd", "top": "Top"}
    for key in files:
        files[key] = str(SHARED_LOGS / f"{prefix}{floors[key]}_Floor.csv")
    shortest = min(_length_s(Path(f)) for f in files.values())
    duration = min(MAX_SEGMENT_S, shortest - START_S - END_MARGIN_S)
    data["measurement"]["segment"] = {"start_s": START_S, "duration_s": round(duration, 3)}
    data["calibrate"]["uncertainty"] = UNCERTAINTY
    if kind == "three" and record in AS_MOUNTED:
        data["measurement"]["channels"] = {"f1.Acc_X": {"sign": 1}}
        data["sensors"] = copy.deepcopy(AS_NAMED_SENSORS)
    if record in STAMPS_UNUSABLE:
        data["measurement"]["sample_rate_hz"] = XSENS_RATE_HZ
        data["measurement"]["gaps"] = "interpolate"
    return tbmcal.Config.from_dict(data, base_dir=path.parent)


@cache
def _fits(kind: str, record: str):
    """The config, the fits of seeds 1-5 and the identified modes of one record (cached:
    the two tests of a record share them)."""
    cfg = _config(kind, record)
    fits = {}
    for seed in SEEDS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fits[seed] = tbmcal.fit(cfg, seed=seed, write=False, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        modes = identify(cfg, write=False)
    return cfg, fits, modes


def _estimates(fits) -> dict:
    return {
        seed: {
            k: {"value": e.value, "interval": e.interval, "determined": e.determined}
            for k, e in r.parameters.items()
        }
        for seed, r in fits.items()
    }


def _check_seeds_agree(fits) -> None:
    est = _estimates(fits)
    for seed, r in fits.items():
        assert r.status == "ok", (seed, r.summary["verdict"])
    bad = []
    for name in fits[SEEDS[0]].parameters:
        for i in SEEDS:
            for j in SEEDS:
                if i == j:
                    continue
                ej = fits[j].parameters[name]
                if ej.determined is False:
                    continue  # seed j's interval does not claim the value
                vi = fits[i].parameters[name].value
                if ej.interval is None or not ej.interval[0] <= vi <= ej.interval[1]:
                    bad.append((name, i, vi, j, ej.interval))
    assert not bad, {"outside": bad[:6], "n_outside": len(bad), "estimates": est}


def _check_modes(fits, modes, band) -> None:
    measured = np.asarray(modes.frequency_hz, dtype=float)
    lo, hi = band
    for seed, r in fits.items():
        f = np.array([x for x in r.summary["natural_frequencies_hz"] if lo <= x <= hi])
        assert f.size, (seed, r.summary["natural_frequencies_hz"])
        err = [float(np.min(np.abs(measured / x - 1.0))) if measured.size else np.inf for x in f]
        assert max(err) < MODE_TOL, {
            "seed": seed,
            "model_hz": f.round(3).tolist(),
            "identified_hz": measured.round(3).tolist(),
            "worst_pct": round(100 * max(err), 2),
            "values": {k: round(v, 4) for k, v in r.values.items()},
            "verdict": r.summary["verdict"]["status"],
        }


def _band(cfg) -> tuple[float, float]:
    flt = cfg.data["measurement"]["filter"]
    return float(flt["highpass_hz"]), float(flt["lowpass_hz"])


SINE_BASINS_GAP = (
    "known gap (issue 19, left open): the 3-story's 1 Hz sine record has stiffness "
    "distributions with the same three frequencies (k1-k3 1989, 5370, 3656 N/m and 2215, "
    "3288, 5363: spectral siblings). Since the staged search probes the siblings of its best "
    "probe, all five seeds end in the first (k1 1990-1991, objective 0.637-0.659; before, four "
    "of five ended in the second at 0.727-0.753, determined). They still differ by 0.05 % in k1 "
    "and in modal_zeta, outside each other's local intervals: the refinement stops at max_evals "
    "while still descending along the damping ratio (0.662 after 1500 evaluations, 0.632 after "
    "5000, modal_zeta 0.0044 then 0.0030), and a point the search did not finish has intervals "
    "that do not cover where it was going"
)


SINE_THREE_GAP = (
    "known gap (issue 19, left open): the 3-story's sine drive (0.998 Hz) has its 40th harmonic "
    "on the third mode (39.9 Hz): identify flags that line forced, so the model's third mode "
    "has no identified partner"
)


def _gaps(records, gaps=None):
    """The records as parameters: a known gap's xfail, and (pytest-xdist, --dist loadgroup)
    one worker per record, so that its two tests share one set of fits."""
    gaps = gaps or {}
    return [pytest.param(r, marks=[pytest.mark.xdist_group(f"record-{r}"),
                                   *([pytest.mark.xfail(reason=gaps[r])] if r in gaps else [])])
            for r in records]  # fmt: skip


@pytest.mark.parametrize("record", _gaps(THREE, {"Sine_1.0": SINE_BASINS_GAP}))
def test_three_story_seeds_agree_within_intervals(record):
    _need_logs()
    _, fits, _ = _fits("three", record)
    _check_seeds_agree(fits)


@pytest.mark.parametrize("record", _gaps(THREE, {"Sine_1.0": SINE_THREE_GAP}))
def test_three_story_modes_match_identify(record):
    _need_logs()
    cfg, fits, modes = _fits("three", record)
    _check_modes(fits, modes, _band(cfg))


@pytest.mark.parametrize("record", _gaps(ONE))
def test_one_story_seeds_agree_within_intervals(record):
    _need_logs()
    _, fits, _ = _fits("one", record)
    _check_seeds_agree(fits)


SINE_TRIAL_2_GAP = (
    "known gap (issue 19, left open): the second 2 Hz sine trial puts its drive's harmonics on "
    "the mode; the waveform fit lands at 22.35 Hz against the 22.10 Hz identify finds (+1.1 %), "
    "and the verdict does not see it (the forced-line check needs the line among the identified "
    "forced lines, and this record's segment shows none)"
)


@pytest.mark.parametrize("record", _gaps(ONE, {"Sine_Wave_Trial_2_2cm_2Hz": SINE_TRIAL_2_GAP}))
def test_one_story_modes_match_identify(record):
    _need_logs()
    cfg, fits, modes = _fits("one", record)
    _check_modes(fits, modes, _band(cfg))
