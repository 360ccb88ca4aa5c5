"""Partial pairing of measured and model modes, the modes' power shares and the verdict's
visibility rules (pure arrays: no fit)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from tbmcal.calibration.modal_objective import MAC_WEIGHT, UNPAIRED, pair_modes, unpaired_errors
from tbmcal.calibration.mode_power import mode_shares
from tbmcal.calibration.verdict import ModeEvidence, judge
from tbmcal.data.modes import MeasuredModes

SENSORS = ("a", "b", "c")


def _measured(freqs, shapes, quality=None) -> MeasuredModes:
    f = np.asarray(freqs, dtype=float)
    q = np.ones(f.size) if quality is None else np.asarray(quality, dtype=float)
    return MeasuredModes(SENSORS, f, np.full(f.size, 0.02), np.asarray(shapes, float), q, "x")


SWAY = np.array([[0.45, 0.8, 1.0], [1.0, 0.45, -0.8], [0.8, -1.0, 0.45]])
TORSION = np.array([0.3, -0.2, 0.25])


def test_an_extra_measured_mode_stays_unpaired_at_a_fixed_cost():
    """Four measured modes (three sways and a torsion the planar model lacks), three model
    modes: the sways pair with their model partners, the torsion stays unpaired at UNPAIRED."""
    meas = _measured([3.0, 7.4, 11.1, 16.6], [SWAY[0], TORSION, SWAY[1], SWAY[2]])
    p = pair_modes(meas, np.array([3.0, 11.1, 16.6]), SWAY)
    assert list(p.model_index) == [0, -1, 1, 2]
    assert np.isnan(p.model_frequency_hz[1]) and p.mac[1] == 0.0
    assert p.error[1] == pytest.approx(UNPAIRED)
    assert np.allclose(p.error[[0, 2, 3]], 0.0, atol=1e-7)
    assert list(p.unpaired_model_modes(3)) == []


def test_a_model_mode_the_logs_do_not_show_costs_nothing():
    meas = _measured([3.0, 16.6], [SWAY[0], SWAY[2]])
    p = pair_modes(meas, np.array([3.0, 11.1, 16.6]), SWAY)
    assert list(p.model_index) == [0, 2]
    assert list(p.unpaired_model_modes(3)) == [1]
    assert np.allclose(p.error, 0.0, atol=1e-7)


def test_no_error_exceeds_the_unpaired_cost_and_the_cost_is_continuous():
    """A model mode moved away from its measured partner: the error grows as
    sqrt(ln² + MAC term) until it reaches UNPAIRED, then stays there (continuous)."""
    meas = _measured([10.0], [SWAY[0]])
    errs = []
    for f in np.geomspace(10.0, 40.0, 400):
        errs.append(pair_modes(meas, np.array([f]), SWAY[:1]).error[0])
    errs = np.array(errs)
    assert errs.max() == pytest.approx(UNPAIRED)
    assert np.max(np.abs(np.diff(errs))) < 0.01  # no jump where the pairing lets go
    f = np.geomspace(10.0, 40.0, 400)
    inside = np.log(f / 10.0) < UNPAIRED
    assert np.allclose(errs[inside], np.log(f[inside] / 10.0), atol=1e-9)


def test_shape_enters_the_pairing_error():
    meas = _measured([10.0], [SWAY[0]])
    p = pair_modes(meas, np.array([10.0]), SWAY[1:2])
    m = p.mac[0]
    assert p.error[0] == pytest.approx(MAC_WEIGHT * np.sqrt(1 - m))


def _two_mode_signals(fs=200.0, seconds=120.0, visible=(1.0, 1.0), seed=0):
    """Sensor signals of two lightly damped modes (4 and 9 Hz) driven by white noise, with
    the shapes SWAY[0], SWAY[1] scaled by ``visible``."""
    rng = np.random.default_rng(seed)
    n = int(fs * seconds)
    out = np.zeros((3, n))
    for f0, shape, a in zip((4.0, 9.0), SWAY[:2], visible, strict=True):
        w = 2 * np.pi * f0
        b, den = signal.bilinear([w**2], [1, 2 * 0.02 * w, w**2], fs)
        q = signal.lfilter(b, den, rng.standard_normal(n))
        out += a * shape[:, None] * q[None, :]
    return out + 0.01 * rng.standard_normal((3, n))


def test_mode_shares_split_the_power_and_see_a_mode_that_is_not_driven():
    y = _two_mode_signals()
    s = mode_shares(y, 200.0, np.array([4.0, 9.0]), SWAY[:2], (0.5, 40.0))
    assert np.all(s > 0.1)  # ±3 % around each: about half of a 2 %-damped resonance
    quiet = _two_mode_signals(visible=(1.0, 0.0))
    s = mode_shares(quiet, 200.0, np.array([4.0, 9.0]), SWAY[:2], (0.5, 40.0))
    assert s[0] > 0.3 and s[1] < 0.01


def _evidence(meas_share, model_share, measured_f, model_f, shapes_meas, shapes_model):
    return ModeEvidence(
        _measured(measured_f, shapes_meas),
        np.asarray(model_f, dtype=float),
        np.asarray(shapes_model, dtype=float),
        None if meas_share is None else np.asarray(meas_share, dtype=float),
        None if model_share is None else np.asarray(model_share, dtype=float),
        (1.0, 30.0),
    )


def _verdict(ev):
    return judge(objective=0.01, waveform=False, at_bound=(), noise_floor=None, modes=ev)


def test_a_weak_unmodelled_mode_is_listed_not_suspect():
    ev = _evidence([0.4, 0.05, 0.3, 0.2], [0.5, 0.3, 0.2], [3.0, 7.4, 11.1, 16.6],
                   [3.0, 11.1, 16.6], [SWAY[0], TORSION, SWAY[1], SWAY[2]], SWAY)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "good", v.reasons
    assert any("7.4 Hz is unmodelled" in n for n in v.notes)
    row = next(r for r in v.modes if r["measured_hz"] == 7.4)
    assert row["pairing"] == "unmodelled" and row["model_mode"] == 0


def test_an_unmodelled_mode_carrying_much_of_the_power_is_suspect():
    ev = _evidence([0.2, 0.5, 0.2, 0.1], [0.5, 0.3, 0.2], [3.0, 7.4, 11.1, 16.6],
                   [3.0, 11.1, 16.6], [SWAY[0], TORSION, SWAY[1], SWAY[2]], SWAY)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "suspect"
    assert any("7.4 Hz has no partner" in r and "much of the response" in r for r in v.reasons)


def test_an_invisible_model_mode_is_listed_a_visible_one_is_suspect():
    shapes = np.vstack([SWAY[0], TORSION, SWAY[2]])
    quiet = _evidence([0.5, 0.4], [0.6, 0.001, 0.4], [3.0, 16.6], [3.0, 9.0, 16.6],
                      [SWAY[0], SWAY[2]], shapes)  # fmt: skip
    v = _verdict(quiet)
    assert v.status == "good", v.reasons
    assert any("model mode 2 at 9 Hz was not measured" in n for n in v.notes)
    loud = _evidence([0.5, 0.4], [0.5, 0.3, 0.2], [3.0, 16.6], [3.0, 9.0, 16.6],
                     [SWAY[0], SWAY[2]], shapes)  # fmt: skip
    v = _verdict(loud)
    assert v.status == "suspect"
    assert any("model mode 2 at 9 Hz is predicted visible" in r for r in v.reasons)


def test_a_misplaced_mode_is_suspect():
    """A measured mode with no partner while a visible model mode sits unmatched nearby:
    the classic wrong fit, whatever the measured mode's share."""
    ev = _evidence([0.5, 0.05, 0.4], [0.5, 0.3, 0.2], [3.0, 11.1, 16.6], [3.0, 13.0, 16.6],
                   SWAY, SWAY)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "suspect"
    assert any("misplaced" in r for r in v.reasons)


def test_leaving_out_a_weak_mode_costs_less_than_leaving_out_a_strong_one():
    """Three model modes, four measured (the 7.4 Hz torsion weak): a model that places its
    modes on the three sways costs less than one that takes the torsion in place of the
    strongest sway, because the unpaired cost follows the measured power share."""
    meas = _measured([3.0, 7.4, 11.1, 16.6], [SWAY[0], SWAY[0], SWAY[1], SWAY[2]])
    u = unpaired_errors(np.array([0.5, 0.02, 0.3, 0.2]), 4)
    assert u[1] < u[0] and u.max() == pytest.approx(UNPAIRED)

    def cost(model_f):
        p = pair_modes(meas, np.array(model_f), SWAY, u)
        return float(np.sum(meas.quality * p.error**2))

    assert cost([3.0, 11.1, 16.6]) < cost([7.4, 11.1, 16.6])
    plain = np.full(4, UNPAIRED)  # without the shares the two cost the same
    p1 = pair_modes(meas, np.array([3.0, 11.1, 16.6]), SWAY, plain)
    p2 = pair_modes(meas, np.array([7.4, 11.1, 16.6]), SWAY, plain)
    assert np.sum(p1.error**2) == pytest.approx(np.sum(p2.error**2), rel=1e-6)


def test_a_model_mode_pushed_just_out_of_the_band_is_a_misplaced_mode():
    """Three measured modes in a 1-30 Hz band; the model's third mode sits at 36 Hz (above
    the band, so it cannot show there): the weak measured 25 Hz mode is not unmodelled."""
    ev = _evidence([0.5, 0.4, 0.03], [0.6, 0.4, 0.0], [3.0, 11.1, 25.0], [3.0, 11.1, 36.0],
                   SWAY, SWAY)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "suspect"
    assert any("36 Hz, just outside the band" in r and "misplaced" in r for r in v.reasons)


def test_a_model_mode_on_a_forced_line_is_suspect():
    meas = _measured([3.0], [SWAY[0]])
    forced = (
        {"frequency_hz": 22.0, "damping_ratio": 0.0007, "quality": 1.0, "reason": "harmonic 11"},
    )
    meas = MeasuredModes(SENSORS, meas.frequency_hz, meas.damping_ratio, meas.shapes,
                         meas.quality, "x", forced=forced)  # fmt: skip
    ev = ModeEvidence(meas, np.array([3.0, 22.3]), SWAY[:2], np.array([0.5]),
                      np.array([0.5, 0.3]), (1.0, 30.0))  # fmt: skip
    v = _verdict(ev)
    assert v.status == "suspect"
    assert any("lies on the forced line at 22 Hz (harmonic 11)" in r for r in v.reasons)


def test_one_pole_of_a_close_pair_matches_the_pair():
    """A symmetric structure's x / y pair 0.3 % apart, identified as one pole whose shape mixes
    the two (45°): MAC with either model mode is 0.5, with their plane 1. It matches the pair
    (both model modes counted as measured); a shape outside that plane does not."""
    x, y = np.array([1.0, 0.0, 0.5]), np.array([0.0, 1.0, 0.5])
    model = np.vstack([SWAY[0], x, y])
    mixed = (x + y) / np.max(x + y)
    ev = _evidence([0.5, 0.5], [0.5, 0.25, 0.25], [3.0, 13.0], [3.0, 13.0, 13.04],
                   [SWAY[0], mixed], model)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "good", v.reasons
    row = next(r for r in v.modes if r["measured_hz"] == 13.0)
    assert row["pairing"] == "paired" and row["close_pair"] == [2, 3]
    assert row["mac"] == pytest.approx(1.0)
    assert not any(r["pairing"] == "not measured" for r in v.modes)
    off = np.array([-0.5, -0.5, 1.0])  # normal to the plane of x and y at these sensors
    ev = _evidence([0.5, 0.5], [0.5, 0.25, 0.25], [3.0, 13.0], [3.0, 13.0, 13.04],
                   [SWAY[0], off], model)  # fmt: skip
    v = _verdict(ev)
    assert v.status == "suspect"
    assert next(r for r in v.modes if r["measured_hz"] == 13.0)["pairing"] == "unmodelled"
