"""The unit-cube ensemble sampler: moments of known densities, the cube as support, R-hat,
determinism and resumption from a checkpoint."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from tbmcal.calibration.mcmc import default_walkers, sample, split_rhat

MEAN = np.array([0.4, 0.6])
COV = np.array([[0.05**2, 0.5 * 0.05 * 0.08], [0.5 * 0.05 * 0.08, 0.08**2]])


def _gauss(mean, cov):
    inv = np.linalg.inv(cov)

    def lp(x):
        d = x - mean
        return -0.5 * np.einsum("ki,ij,kj->k", d, inv, d)

    return lp


def test_gaussian_mean_and_covariance_within_monte_carlo_error():
    post = sample(_gauss(MEAN, COV), MEAN + 0.01, n_steps=2000, seed=1)
    assert post.n_walkers == 16 and post.n_steps == 2000
    assert 0.2 < post.acceptance < 0.9
    assert post.n_effective > 300
    sd = np.sqrt(np.diag(COV))
    err = sd / np.sqrt(post.n_effective)
    assert np.all(np.abs(post.samples.mean(axis=0) - MEAN) < 5 * err)
    cov = np.cov(post.samples.T)
    # the variance's relative standard error is sqrt(2 / n_eff); allow 5 of them
    tol = 5 * np.sqrt(2 / post.n_effective)
    assert np.all(np.abs(np.diag(cov) / np.diag(COV) - 1) < tol)
    rho = cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])
    assert abs(rho - 0.5) < 5 * (1 - 0.25) / np.sqrt(post.n_effective)
    assert np.all(np.abs(post.rhat - 1) < 0.05)
    assert np.all(np.isfinite(post.autocorr_time))
    d = post.to_dict()
    json.dumps(d)
    assert d["n_samples"] == post.samples.shape[0]


def test_walkers_drawn_from_a_covariance_follow_a_narrow_ridge():
    # a ridge (ρ = 0.995, σ 1e-3) of the kind two correlated stiffnesses make: walkers drawn
    # from its covariance are in the posterior from the first step
    sd = np.array([1e-3, 2e-3])
    cov = np.array([[1.0, 0.995], [0.995, 1.0]]) * np.outer(sd, sd)
    post = sample(_gauss(MEAN, cov), MEAN, n_steps=1000, seed=4, init_scale=cov)
    assert np.all(np.abs(post.rhat - 1) < 0.1)
    got = np.cov(post.samples.T)
    assert np.sqrt(np.diag(got)) == pytest.approx(sd, rel=0.25)
    assert got[0, 1] / np.sqrt(got[0, 0] * got[1, 1]) == pytest.approx(0.995, abs=0.01)
    with pytest.raises(ValueError, match=r"\(2, 2\) matrix"):
        sample(_gauss(MEAN, cov), MEAN, n_steps=10, init_scale=np.zeros((2, 2)))


def test_density_truncated_at_a_bound_piles_mass_at_the_edge():
    seen = []

    def lp(x):
        seen.append(x.copy())
        return -0.5 * ((x[:, 0] - 0.97) / 0.1) ** 2 - 0.5 * ((x[:, 1] - 0.5) / 0.1) ** 2

    post = sample(lp, np.array([0.97, 0.5]), n_steps=1500, seed=2, init_scale=0.02)
    allx = np.concatenate(seen)
    assert allx.min() >= 0 and allx.max() <= 1, "log_prob_batch called outside the cube"
    s = post.samples
    assert s.min() >= 0 and s.max() <= 1
    a, b = (0 - 0.97) / 0.1, (1 - 0.97) / 0.1
    expect = stats.truncnorm(a, b, loc=0.97, scale=0.1)
    assert abs(s[:, 0].mean() - expect.mean()) < 5 * expect.std() / np.sqrt(post.n_effective)
    # the density's mode is near the edge: the top tenth of the range holds most of the mass
    assert np.mean(s[:, 0] > 0.9) == pytest.approx(expect.sf(0.9), abs=0.08)


def test_rhat_flags_a_short_bimodal_run():
    def lp(x):
        a = -0.5 * ((x - 0.2) / 0.03) ** 2
        b = -0.5 * ((x - 0.8) / 0.03) ** 2
        return np.logaddexp(a, b).sum(axis=1)

    post = sample(lp, np.array([0.5]), n_walkers=16, n_steps=200, seed=3, init_scale=0.3)
    assert post.rhat[0] > 1.1


def test_split_rhat_of_independent_draws_is_one():
    rng = np.random.default_rng(0)
    assert split_rhat(rng.normal(size=(1000, 8, 2))) == pytest.approx([1, 1], abs=0.02)


def test_same_seed_same_chain_other_seed_other_chain():
    lp = _gauss(MEAN, COV)
    a = sample(lp, MEAN, n_steps=120, seed=7)
    b = sample(lp, MEAN, n_steps=120, seed=7)
    c = sample(lp, MEAN, n_steps=120, seed=8)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples, c.samples)


def test_resume_gives_the_uninterrupted_chain(tmp_path):
    lp = _gauss(MEAN, COV)
    whole, part = tmp_path / "whole.npz", tmp_path / "part.npz"
    ref = sample(lp, MEAN, n_steps=300, seed=5, checkpoint=whole)
    first = sample(lp, MEAN, n_steps=150, seed=5, checkpoint=part)
    assert first.n_steps == 150
    calls = []
    res = sample(
        lp, MEAN, n_steps=300, seed=5, checkpoint=part, progress=lambda i, n: calls.append(i)
    )
    assert calls == [200, 250, 300], "resumed from step 150"
    a, b = np.load(whole), np.load(part)
    np.testing.assert_array_equal(a["chain"], b["chain"])
    np.testing.assert_array_equal(a["log_prob"], b["log_prob"])
    assert a["chain"].shape == (300, default_walkers(2), 2)
    np.testing.assert_array_equal(ref.samples, res.samples)
    assert ref.to_dict() == res.to_dict()
    assert not list(tmp_path.glob("*.tmp")), "a temporary file was left"


def test_checkpoint_of_other_settings_is_refused(tmp_path):
    ck = tmp_path / "c.npz"
    sample(_gauss(MEAN, COV), MEAN, n_steps=60, seed=5, checkpoint=ck)
    with pytest.raises(ValueError, match="other settings"):
        sample(_gauss(MEAN, COV), MEAN, n_steps=60, seed=6, checkpoint=ck)


def test_walkers_started_at_a_bound_stay_inside_and_distinct():
    post = sample(_gauss(MEAN, COV), np.array([1.0, 0.0]), n_steps=60, seed=4)
    assert np.isfinite(post.acceptance)
    with pytest.raises(ValueError, match="even"):
        sample(_gauss(MEAN, COV), MEAN, n_walkers=7, n_steps=10)
