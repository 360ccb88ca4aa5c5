"""[B]'s machine by calibration from its published figures (configs/b_field_machine.yaml): its
first three modes and its transmission ratios as targets, from three seeds; the figures that
are not targets (the beam-front axial RMS, the shield's overturning amplification) computed
after the fit and reported, not tuned."""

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

#: under pytest-xdist (--dist loadgroup) one worker runs this module: its fits are shared
pytestmark = pytest.mark.xdist_group("test_b_field_machine_fit")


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
    for seed, r in fits.items():  # (reported with -s)
        print(f"seed {seed}: objective {r.objective_after:.4g}, verdict "
              f"{r.summary['verdict']['status']}, "
              + ", ".join(f"{n} {e.value:.4g} [{e.interval[0]:.3g}, {e.interval[1]:.3g}]"
                          for n, e in r.parameters.items()))  # fmt: skip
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
    # not determined: the interval is the bounds, or (another basin fits within the noise)
    # it reaches from this basin to the other one
    rivals = (r.summary.get("uncertainty") or {}).get("basins") or []
    for name in ident["undetermined"]:
        est = r.parameters[name]
        others = [b["parameters"][name] for b in rivals if name in b["differs"]]
        if not others:
            assert est.interval == pytest.approx(est.bounds), name
        lo, hi = est.interval
        assert all(lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9) for v in others), (name, others)


@pytest.mark.slow
def test_beam_front_axial_rms_is_compared_not_tuned(fits):
    """[B]'s 0.2411 g is no target: the calibrated model predicts it from [A]'s loads."""
    assert "beam_front_axial" not in set(fits[1].errors["sensor"])
    published = 0.2411
    for seed, r in fits.items():
        rms_g = window_rms(r.values)["beam_front_axial"] / G0
        print(f"seed {seed}: beam-front axial RMS {rms_g:.4f} g ([B] {published} g)")
        assert np.isfinite(rms_g) and published / 2 < rms_g < 2 * published, rms_g


#: [B]'s overturning amplification at the shield: RMS of the shield's rx / ry (angular
#: acceleration) relative to the cutterhead's, "transmission along the machine"
OVERTURNING = {"rx": 1.5521, "ry": 1.3011}


@pytest.mark.slow
def test_overturning_amplification_is_compared_not_tuned(fits):
    """[B]'s 155.21 % / 130.11 % are no target: computed for each seed and reported (run with
    ``-s``), not asserted to match (docs/templates.md gives the measured figures)."""
    labels = set(fits[1].errors["sensor"])
    assert not any("_rx" in lab or "_ry" in lab for lab in labels), labels
    for seed, r in fits.items():
        amp = overturning_amplification(r.values)
        print(f"seed {seed}: overturning amplification shield / cutterhead "
              + ", ".join(f"{k} {100 * v:.1f} % ([B] {100 * OVERTURNING[k]:.2f} %)"
                          for k, v in amp.items()))  # fmt: skip
        assert set(amp) == set(OVERTURNING)
        assert all(np.isfinite(v) and v > 0 for v in amp.values()), amp


def overturning_amplification(values) -> dict[str, float]:
    """RMS(shield.r?) / RMS(cutterhead.r?) over the compared window, per axis rx, ry."""
    rms = window_rms(values)
    return {ax: rms[f"shield_{ax}"] / rms[f"cutterhead_{ax}"] for ax in OVERTURNING}


def window_rms(values) -> dict[str, float]:
    """Each sensor's RMS (SI: m/s², rad/s²) over the compared window (t >= targets.segment
    .start_s) of the model at ``values``."""
    cfg = load_config(CONFIG)
    sc = build_scenario(cfg, params=values)
    res = sc.solver().run(load_scale=sc.load_scales(values))
    start = cfg.data["targets"]["segment"]["start_s"]
    y = res.outputs[:, res.time >= start - 1e-9]
    return {n: float(np.sqrt(np.mean(y[i] ** 2))) for i, n in enumerate(res.names)}
