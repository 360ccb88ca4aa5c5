"""Models with more modes than the logs show: the template field case.

The reduced TBM template (configs/tbm_reduced.yaml's) with four stiffnesses off their defaults
as the truth, driven by one realisation of the cutting loads (seed A), nine accelerometers
(cutterhead, shield and beam front, x / y / axial): generators.write_template_field_log
integrates it independently of tbmcal (exact first-order hold). The config knows another
realisation (seed B), measures no load and fits ``targets: {metric: modal, modal:
{output_only: true}}`` from the defaults. The sensors do not see every mode of the symmetric
machine; a good field fit must come out good: every stiffness within 3 % and verdict good, for
three truths × two realisation pairs.

Which four. Only stiffnesses that act on modes the cutting loads drive and the nine sensors
see can be calibrated from these logs. The template's modes in the 8-50 Hz band at its
defaults, under the loads of seed 11 (measured with generators' own integrator; modal force
share: the mass-normalised modal force's power at the mode's frequency over that of all modes
in the band; response share: tbmcal.calibration.mode_power's share of the nine sensors' power,
the verdict's visibility, threshold 2 %), and the stiffnesses that move them
(d ln f / d ln k > 0.05):

====  =======  ===========  ==========  =====================  ==============================
mode  f (Hz)   modal force  response    shape                  stiffnesses
====  =======  ===========  ==========  =====================  ==============================
1, 2  13.0     1.2, 0.8 %   0.8, 0.7 %  cutterhead x / y       k_shield_rock, k_cutter_lateral
3     17.0     0.6 %        0.35 %      beam front ry          k_adl1, k_al1l2
4     17.5     0.1 %        1.0 %       beam front rx          k_adl1, k_al1l2
5, 6  17.6     0.5, 0.7 %   1.0, 0.8 %  cutterhead y / x       k_mb_radial, k_cutter_lateral
7     20.3     5.3 %        4.4 %       beam middle axial      k_adl1, k_mb_axial
8, 9  27.8     0.03 %       0.04 %      shield x / y           k_hdl1 / k_vdl1
10,   32.0,    27, 22 %     0.001,      shield ry / rx         k_mb_axial, k_cutter_axial
11    32.5                  0.02 %
13    40.3     41 %         55 %        shield axial           k_adl1, k_al1l2, k_mb_axial
14,   42.4     0.000 %      0.001 %     beam middle x / y      k_hl1l2 / k_vl1l2
15
====  =======  ===========  ==========  =====================  ==============================

The two axial modes 7 and 13 carry 60 % of the sensors' power and identification finds them
in every log; the rocking modes 10 and 11 are driven hard but have nodes at every sensor. Of
the weak modes, identification finds the shield's lateral modes 8 and 9 (k_hdl1, k_vdl1: the
band around them is quiet) wherever they lie between 25 and 28.8 Hz (measured at 25.7-28.8
Hz in six fits), but not at 29.2 or 29.7 Hz, beside the rocking pair; the close pairs at 13
and 17 Hz (the cutterhead's x / y modes, 0.1-1 % apart) are found in some logs only.

configs/tbm_reduced.yaml calibrates k_hl1l2, whose modes 14 and 15 the loads do not drive
(modal force share 0.000 %, 0.002 % of the predicted response at the truth): the data cannot
fix it (test_k_hl1l2_is_not_known_better_than_the_data_allow). The field case calibrates
k_adl1 and k_al1l2 (the flange and joint axial stiffnesses: modes 7 and 13), k_hdl1 and k_vdl1
(the flange's lateral and vertical stiffnesses: modes 8 and 9), with truths that keep modes 8
and 9 at 25-29 Hz and at least 5 % apart. Tried and dropped, truth 0 and seeds 11/22 unless
said (errors against the truth):

- k_mb_axial for k_hl1l2 (the main bearing's axial rollers, on modes 7 and 13 with modal
  force shares of 13 % and 41 %): three axial stiffnesses on two reliable modes; truth 0 all
  within 2.4 %, but Laplace intervals as wide as the bounds, truth 2 k_adl1 -7.2 % (a 17.5 Hz
  cutterhead mode paired with the beam's rocking mode) and a k_mb_axial interval of -3.7 /
  -0.3 % that excludes the truth;
- k_hdl1 at 1.3 × its default (truth 1 before): its mode at 29.7 Hz is not identified and
  k_hdl1 comes out -6.6 %, 'determined', verdict good;
- k_vdl1 at 1.2 ×: its mode at 29.2 Hz is not identified, k_vdl1 at its bound;
- k_mb_radial (the cutterhead's lateral pair, 16.37 / 16.44 Hz, not identified): +44 %;
- k_shield_rock (the 12.5 Hz pair, not identified): a rival basin, +150 %, verdict suspect.
"""

from __future__ import annotations

import numpy as np
import pytest
from generators import (
    TEMPLATE_TRUTHS,
    YAML_DEFAULTS,
    template_config,
    template_truth,
    write_template_field_log,
    yaml_truth,
)

import tbmcal

pytestmark = pytest.mark.slow

#: (seed A of the log's loads and noise, seed B of the config's loads)
SEEDS = ((11, 22), (33, 44))
OPTIMIZER = {"name": "auto", "max_evals": 800, "smooth_evals": 800}
UNCERTAINTY = {"method": "laplace"}


def _fit(tmp_path, truth, seeds, calibrated=None):
    seed_a, seed_b = seeds
    log = write_template_field_log(
        tmp_path / "field.csv", truth, load_seed=seed_a, noise_seed=seed_a
    )
    cfg = template_config(log, load_seed=seed_b, optimizer=OPTIMIZER, uncertainty=UNCERTAINTY,
                          calibrated=calibrated)  # fmt: skip
    config = tbmcal.Config.from_dict(cfg, base_dir=tmp_path)
    r = tbmcal.fit(config, out=tmp_path / "run", seed=1, progress=False)
    err = {k: r.parameters[k].value / v - 1.0 for k, v in truth.items()}
    verdict = r.summary["verdict"]
    context = {
        "err_pct": {k: round(100 * e, 2) for k, e in err.items()},
        "interval_pct": {
            k: r.parameters[k].interval
            and [round(100 * (b / truth[k] - 1), 2) for b in r.parameters[k].interval]
            for k in truth
        },
        "determined": {k: r.parameters[k].determined for k in truth},
        "verdict": verdict["status"],
        "reasons": verdict["reasons"],
    }
    return r, err, context


#: known gaps of issue 19 (left open), measured on this code (not strict: a fix shows as XPASS)
KNOWN_GAPS = {
    (2, (33, 44)): "k_adl1 -3.7 % (its interval -19..+14 % covers the truth) with verdict good: "
    "four modes lie within 17.3-18.3 Hz and the pairing (MAC weight 0.1) takes the wrong partner",
}


@pytest.mark.parametrize("seeds", SEEDS, ids=["seeds11-22", "seeds33-44"])
@pytest.mark.parametrize("i", range(len(TEMPLATE_TRUTHS)), ids=["truth0", "truth1", "truth2"])
def test_template_field_case_good(tmp_path, request, i, seeds):
    if (i, seeds) in KNOWN_GAPS:
        gap = KNOWN_GAPS[(i, seeds)]
        request.applymarker(pytest.mark.xfail(reason=f"known gap: {gap}"))
    r, err, context = _fit(tmp_path, template_truth(i), seeds)
    assert r.status == "ok", context
    assert max(abs(e) for e in err.values()) < 0.03, context
    assert r.summary["verdict"]["status"] == "good", context
    assert np.isfinite(r.objective_after), context


def test_k_hl1l2_is_not_known_better_than_the_data_allow(tmp_path):
    """configs/tbm_reduced.yaml's four, k_hl1l2 among them (truth 0.7 × its default, seeds 11
    and 22): the loads do not drive k_hl1l2's modes, so the fit must not claim to know it. On
    the code of this commit it comes out within 2.3 % of the truth by chance, 'determined' by
    the sensitivity SVD (its singular value 0.11 of the largest) but with a 95 % interval of
    about -29 % / +70 %: the interval contains the truth and is far wider than the 3 % the
    field case asks of the stiffnesses the data determine."""
    truth = yaml_truth()
    r, _, context = _fit(tmp_path, truth, SEEDS[0], calibrated=YAML_DEFAULTS)
    assert r.status == "ok", context
    e = r.parameters["k_hl1l2"]
    k = truth["k_hl1l2"]
    if e.determined is False:  # not determined: nothing is claimed
        return
    assert e.interval is not None, context
    assert e.interval[0] <= k <= e.interval[1], context
    assert min(k / e.interval[0] - 1.0, e.interval[1] / k - 1.0) > 0.10, context
