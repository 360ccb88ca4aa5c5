"""[B]'s machine by calibration from its published figures (configs/b_field_machine.yaml): its
first three modes and its transmission ratios as targets, from three seeds; the figures that
are not targets (the beam-front axial RMS) compared after the fit, not tuned."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS

import tbmcal
from tbmcal.app.scenario import build_scenario
from tbmcal.config import load_config
from tbmcal.data import G0

CONFIG = CONFIGS / "b_field_machine.yaml"
SEEDS = (1, 2, 3)
#: the one target the model cannot meet with the others: the shield's own axial mode in the
#: flat load band keeps the shield's axial RMS high while the beam front's falls to [B]'s
#: (docs/templates.md, "[B]'s machine by calibration")
NOT_MET = "shield_axial/cutterhead_axial"


@pytest.fixture(scope="module")
def fits():
    return {s: tbmcal.fit(CONFIG, seed=s, write=False, progress=False) for s in SEEDS}


def _targets() -> dict[str, float]:
    t = yaml.safe_load(CONFIG.read_text())["targets"]
    out = {m["label"]: m["frequency_hz"] for m in t["modes"]}
    out.update({f"{r['sensor']}/{r['reference']}": r["value"] for r in t["ratios"]})
    return out


@pytest.mark.slow
def test_every_target_but_one_within_3_percent(fits):
    targets = _targets()
    for seed, r in fits.items():
        errors = r.errors.set_index("sensor")
        assert set(errors.index) == set(targets)
        assert errors["measured"].to_dict() == pytest.approx(targets)
        met = errors.drop(index=NOT_MET)["error_after_pct"]
        assert (met.abs() <= 3.0).all(), (seed, errors)
        # the one left: measured above [B]'s figure and beyond 3 %, still better than untuned
        row = errors.loc[NOT_MET]
        assert row["error_after_pct"] > 3.0 and row["simulated_after"] < row["simulated_before"]


@pytest.mark.slow
def test_the_three_seeds_agree_within_their_intervals(fits):
    for (s1, a), (s2, b) in itertools.permutations(fits.items(), 2):
        for name, est in a.parameters.items():
            lo, hi = b.parameters[name].interval
            assert lo <= est.value <= hi, (name, s1, est.value, s2, (lo, hi))


@pytest.mark.slow
def test_what_the_seven_numbers_determine_is_said(fits):
    r = fits[1]
    ident = r.summary["identifiability"]
    assert "frequency alone" in ident["warning"] and "load level" in ident["warning"]
    assert [m["label"] for m in ident["published_modes"]] == list(_targets())[:3]
    assert all(m["model_frequency_hz"] is not None for m in ident["published_modes"])
    assert set(ident["informed_by"]) == set(r.parameters)
    assert ident["undetermined"], "seven numbers and six parameters: some stay undetermined"
    for name in ident["undetermined"]:
        assert r.parameters[name].interval == pytest.approx(r.parameters[name].bounds)


@pytest.mark.slow
def test_beam_front_axial_rms_is_compared_not_tuned(fits):
    """[B]'s 0.2411 g is no target: the calibrated model predicts it from [A]'s loads."""
    assert "beam_front_axial" not in set(fits[1].errors["sensor"])
    published = 0.2411
    for r in fits.values():
        rms_g = beam_front_axial_g(r.values)
        assert np.isfinite(rms_g) and published / 2 < rms_g < 2 * published, rms_g


def beam_front_axial_g(values) -> float:
    """The beam-front axial RMS (g) over the compared window (t >= targets.segment.start_s)."""
    cfg = load_config(CONFIG)
    sc = build_scenario(cfg, params=values)
    res = sc.solver().run(load_scale=sc.load_scales(values))
    start = cfg.data["targets"]["segment"]["start_s"]
    y = res.outputs[list(res.names).index("beam_front_axial"), res.time >= start - 1e-9]
    return float(np.sqrt(np.mean(y**2))) / G0
