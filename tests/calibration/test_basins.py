"""Global confidence (tbmcal.calibration.basins): a second basin within the noise leaves the
parameters it moves undetermined, with intervals covering both; one outside the noise does
not. Residuals here are analytic: two minima in x0, one in x1."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.calibration import basins
from tbmcal.calibration.identifiability import jacobian
from tbmcal.calibration.uncertainty import laplace

RNG = np.random.default_rng(5)
NOISE = 0.05 * RNG.standard_normal(200)
T = np.linspace(0.0, 1.0, 200)


def _residuals(depth: float):
    """r(x) (200,): a double well in x0 (minima at 0.25 and 0.75; the second one ``depth``
    higher), a single well in x1, plus fixed noise."""

    def r(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        a = (X[:, :1] - 0.25) * (X[:, :1] - 0.75) * 8.0
        lift = depth * np.clip((X[:, :1] - 0.5) * 4.0, 0.0, 1.0)
        return a * np.sin(7 * T) + (X[:, 1:2] - 0.5) * np.cos(3 * T) + lift + NOISE

    return r


def _setup(depth: float):
    r = _residuals(depth)
    best = np.array([0.25, 0.5])
    J = jacobian(r, best, step=1e-4)
    unc = laplace(("a", "b"), best, J, r(best)[0], lambda x: np.asarray(x) * 10.0)
    return r, best, unc


def test_a_rival_within_the_noise_makes_what_it_moves_undetermined():
    r, best, unc = _setup(depth=0.0)
    rival_x = np.array([0.75, 0.5])
    cands = [(best + 1e-4, 0.0), (rival_x, 0.0)]  # the first: the best basin again
    found = basins.find_rivals(unc, best, r(best)[0], 0.0, cands, r)
    assert len(found) == 1 and found[0].differs == ("a",)
    u = basins.cover(unc, [found[0].x], lambda x: np.asarray(x) * 10.0, [found[0].differs],
                     undetermined=True)  # fmt: skip
    assert u.undetermined == (True, False)
    assert u.lower[0] <= 2.5 and u.upper[0] >= 7.5  # covers both basins (SI: × 10)
    assert u.lower[1] == unc.lower[1] and u.upper[1] == unc.upper[1]
    why = basins.rival_reasons(found, ["a", "b"], lambda x: np.asarray(x) * 10.0, best, 0.0)
    assert "a is not determined" in why[0] and "7.5 against 2.5" in why[0]


def test_a_basin_far_above_the_noise_is_no_rival():
    r, best, unc = _setup(depth=0.5)
    found = basins.find_rivals(unc, best, r(best)[0], 0.0, [(np.array([0.75, 0.5]), 1.0)], r)
    assert found == []


@pytest.mark.parametrize("phases, n", [
    ([{"phase": "hooke-jeeves[0]", "x": [0.1], "fun": 1.0}, {"phase": "sobol", "fun": 2.0}], 1),
    ([{"phase": "modal", "x": [0.1], "fun": 1.0, "objective": "modal"}], 0),
])  # fmt: skip
def test_end_points_are_read_from_the_phases(phases, n):
    assert len(basins.end_points(phases)) == n


def test_laplace_leaves_constant_residuals_out_of_the_noise():
    """An unpaired mode's fixed residual (zero Jacobian row) does not inflate the noise."""
    J = np.vstack([np.eye(2), np.eye(2), np.zeros((1, 2))])
    r = np.array([0.01, -0.01, 0.01, -0.01, 0.69])
    u = laplace(("a", "b"), np.array([0.5, 0.5]), J, r, lambda x: np.asarray(x))
    assert u.noise_std == pytest.approx(np.sqrt(4e-4 / 2))


def _model_form_case(part_better: bool):
    """Best and candidate residuals (2 sensors × 400 samples) over a structured misfit 4 × the
    noise: the candidate is 1 % worse over the record; ``part_better``: it is better over the
    first half and worse over the second (model-form error), else worse in every block."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 8.0, 400)
    noise = 0.25 * rng.standard_normal((2, 400))
    form = np.vstack([np.sin(11 * t), np.cos(7 * t)])
    r_b = form + noise
    if part_better:
        scale = np.where(t < 4.0, 0.97, 1.0)  # better in the first half ...
        r_c = form * scale + noise
        r_c[:, t >= 4.0] *= np.sqrt(1.0 + 2.0 * 0.02 * np.sum(r_b**2) / np.sum(r_b[:, t >= 4] ** 2))
    else:
        r_c = r_b * 1.01  # 2 % more SSR in every block
    return r_b.ravel(), r_c.ravel()


@pytest.mark.parametrize("part_better, rival", [(True, True), (False, False)])
def test_model_form_rival_only_where_part_of_the_record_prefers_it(part_better, rival):
    r_b, r_c = _model_form_case(part_better)
    unc = laplace(("a",), np.array([0.3]), np.ones((r_b.size, 1)), r_b, lambda x: x)
    f_b = float(np.sqrt(np.mean(r_b**2)))
    cand = [(np.array([0.8]), float(np.sqrt(np.mean(r_c**2))))]

    def rb(X):
        return np.atleast_2d(r_c)

    args = (unc, np.array([0.3]), r_b, f_b, cand, rb)
    assert basins.find_rivals(*args) == []  # the likelihood ratio alone: far outside
    floor = 0.25  # the noise's share: the rest of the misfit is the model's form
    found = basins.find_rivals(*args, blocks=[400, 400], floor=floor)
    assert bool(found) is rival
    if rival:
        assert found[0].block_t is not None and found[0].block_t < 1.9
    # at its noise floor (a right model) the rule does not apply
    assert basins.find_rivals(*args, blocks=[400, 400], floor=f_b) == []


def _near_case(second: float):
    """A double well in x0 with minima 0.45 and ``second`` (0.55: a ridge of 27 between them
    in β ΔSSR; 0.45: one basin), a single well in x1; the local std given as 0.05, so that no
    candidate lies beyond find_rivals' margin (2.9 σ)."""

    def r(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        a = (X[:, :1] - 0.45) * (X[:, :1] - second) * 8.0
        return a * np.sin(7 * T) + (X[:, 1:2] - 0.5) * np.cos(3 * T) + NOISE

    best = np.array([0.45, 0.5])
    unc = laplace(("a", "b"), best, jacobian(r, best, step=1e-4), r(best)[0], lambda x: x)
    return r, best, unc, np.array([0.05, 0.05])


def test_a_near_minimum_behind_a_ridge_is_a_rival():
    r, best, unc, sd = _near_case(0.55)
    cands = [(np.array([0.55, 0.5]), np.nan)]
    assert basins.find_rivals(unc, best, r(best)[0], 1.0, cands, r, sd) == []  # inside 2.9 σ
    found = basins.near_rivals(unc, best, r(best)[0], 1.0, cands, r, sd)
    assert len(found) == 1 and found[0].differs == ("a",)
    assert found[0].objective == pytest.approx(1.0, rel=0.05)  # as good as the best


def test_a_point_of_the_same_basin_is_no_near_rival():
    """No ridge: a candidate within the noise down the same well (0.48 of a single well at
    0.45; β ΔSSR −2.1, midpoint below it), and one that the polish takes back to the best."""
    r, best, unc, sd = _near_case(0.45)
    near = [(np.array([0.48, 0.5]), np.nan)]
    assert basins.near_rivals(unc, best, r(best)[0], 1.0, near, r, sd) == []
    cands = [(np.array([0.55, 0.5]), np.nan)]
    r2, best2, unc2, sd2 = _near_case(0.55)
    back = basins.near_rivals(unc2, best2, r2(best2)[0], 1.0, cands, r2, sd2,
                              polish=lambda x: best2 + 1e-3)  # fmt: skip
    assert back == []


def test_spectral_siblings_of_a_shear_building():
    """The 3-story bench model (floor masses 0.234, 0.234, 0.179 kg; k1-k3 log-scaled over
    300-30000 N/m, a fourth parameter that does not move the modes): k1-k3 = 2215, 3288,
    5363 N/m and 1989, 5370, 3656 have the same frequencies (8.005, 25.19, 39.90 Hz); the
    search finds that sibling among others, each with those frequencies and the fourth
    parameter unchanged."""
    from scipy.linalg import eigh

    m = np.diag([0.234, 0.234, 0.179])
    lo, hi = np.log(300.0), np.log(3e4)

    def freqs(x):
        k1, k2, k3 = np.exp(lo + np.asarray(x)[:3] * (hi - lo))
        K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3]])
        return np.sqrt(eigh(K, m, eigvals_only=True)) / (2 * np.pi)

    best = np.r_[(np.log([2215.0, 3288.0, 5363.0]) - lo) / (hi - lo), 0.3]
    found = basins.spectral_siblings(freqs, best, [0, 1, 2])
    ks = [np.exp(lo + x[:3] * (hi - lo)) for x in found]
    assert any(np.allclose(k, [1989.0, 5370.0, 3656.0], rtol=2e-3) for k in ks), ks
    for x in found:
        assert np.allclose(freqs(x), freqs(best), rtol=basins.SIBLING_TOL)
        assert x[3] == 0.3 and np.max(np.abs(x - best)) > basins.MIN_SEPARATION
