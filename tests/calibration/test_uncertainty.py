"""Laplace intervals (tbmcal.calibration.uncertainty) on problems whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal._spec import from_mapping
from tbmcal.app.fit_problem import CalibrateSpec, UncertaintySpec
from tbmcal.calibration import uncertainty as uq
from tbmcal.calibration.space import Parameter, ParameterSpace
from tbmcal.exceptions import ConfigError


def _ar1(n, rho, rng):
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - rho**2)
    for i in range(1, n):
        x[i] = rho * x[i - 1] + e[i]
    return x


def test_ess_white_is_n():
    rng = np.random.default_rng(0)
    n = 20000
    assert uq.effective_size(rng.standard_normal(n), [n]) == pytest.approx(n, rel=0.1)
    assert uq.effective_size(rng.standard_normal(n)) == n  # no blocks: independent


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_ess_ar1(rho):
    rng = np.random.default_rng(1)
    n = 40000
    expected = n * (1 - rho) / (1 + rho)
    assert uq.effective_size(_ar1(n, rho, rng), [n]) == pytest.approx(expected, rel=0.2)


def test_ess_blocks_add_up():
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal(5000), _ar1(5000, 0.8, rng)
    total = uq.effective_size(np.concatenate([a, b]), [5000, 5000])
    assert total == pytest.approx(5000 + 5000 * 0.2 / 1.8, rel=0.15)
    with pytest.raises(ValueError):
        uq.effective_size(a, [10])


def _linear_space(n, lo=-10.0, hi=10.0):
    return ParameterSpace([Parameter(f"p{i}", lo, hi) for i in range(n)])


def _linear_problem(rng, sigma=0.3, m=400):
    """y = A θ + ε with θ in SI; unit coordinates u = (θ − lo)/(hi − lo): J = A (hi − lo)."""
    space = _linear_space(2)
    A = np.column_stack([np.ones(m), np.linspace(-1, 1, m)])
    theta = np.array([1.0, -2.0])
    y = A @ theta + sigma * rng.standard_normal(m)
    est = np.linalg.lstsq(A, y, rcond=None)[0]
    x = space.to_unit(est)
    J = A * 20.0
    r = A @ est - y
    return space, A, theta, x, J, r


def test_linear_least_squares_interval():
    rng = np.random.default_rng(3)
    sigma = 0.3
    space, A, theta, x, J, r = _linear_problem(rng, sigma)
    u = uq.laplace(space.free_names, x, J, r, space.from_unit)
    cov = sigma**2 * np.linalg.inv(A.T @ A)
    np.testing.assert_allclose(u.std, np.sqrt(np.diag(cov)), rtol=0.1)
    np.testing.assert_allclose(u.upper - u.value, uq.Z2 * u.std, rtol=1e-6)
    np.testing.assert_allclose(u.value - u.lower, uq.Z2 * u.std, rtol=1e-6)
    assert u.noise_std == pytest.approx(sigma, rel=0.1)
    assert u.one_sided == (None, None)
    d = u.parameter("p1")
    assert set(d) == {"interval_95", "std"}
    assert u.to_dict()["n_effective"] == 400


def test_linear_coverage():
    """Independent noise: the 95 % intervals contain the truth ~95 % of the time."""
    rng = np.random.default_rng(4)
    hits = 0
    for _ in range(300):
        space, _, theta, x, J, r = _linear_problem(rng, 0.3, 100)
        u = uq.laplace(space.free_names, x, J, r, space.from_unit)
        hits += int(np.sum((u.lower <= theta) & (theta <= u.upper)))
    assert 0.92 <= hits / 600 <= 0.98


def test_log_scale_is_multiplicative():
    space = ParameterSpace([Parameter("k", 1e8, 1e10, scale="log")])
    x = np.array([0.5])
    J = np.array([[1.0], [2.0], [-1.0]]) * 50
    r = np.array([0.1, -0.2, 0.05])
    u = uq.laplace(space.free_names, x, J, r, space.from_unit)
    assert u.lower[0] * u.upper[0] == pytest.approx(u.value[0] ** 2, rel=1e-9)


def test_at_bound_one_sided_and_undetermined():
    space = ParameterSpace([Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 1.0),
                            Parameter("c", 0.0, 1.0)])  # fmt: skip
    rng = np.random.default_rng(5)
    J = np.column_stack([rng.standard_normal(50), rng.standard_normal(50), np.zeros(50)])
    r = 0.01 * rng.standard_normal(50)
    u = uq.laplace(space.free_names, np.array([1.0, 0.0, 0.4]), J, r, space.from_unit)
    assert u.one_sided == ("upper", "lower", None)
    assert u.upper[0] == 1.0 and 0 < u.lower[0] < 1
    assert u.lower[1] == 0.0 and 0 < u.upper[1] < 1
    assert u.undetermined == (False, False, True)
    assert (u.lower[2], u.upper[2]) == (0.0, 1.0)
    assert u.parameter("a")["one_sided"] == "upper"
    assert u.parameter("c")["undetermined"] is True
    assert any("c is not determined" in w for w in uq.needs_sampling(u, np.array([1, 0, 0.4])))


def test_widen_keeps_bounds():
    space = _linear_space(2, 0.0, 10.0)
    u = uq.laplace(space.free_names, np.array([0.5, 0.5]), np.eye(2) * 100,
                   np.array([0.0, 0.0]), space.from_unit)  # fmt: skip
    w = uq.widen(u, np.array([0.01, 0.5]), np.zeros(2), np.full(2, 10.0))
    assert w.upper[0] == pytest.approx(u.upper[0] + 0.05)
    assert (w.lower[1], w.upper[1]) == (2.5, 7.5)


def test_config_section():
    def read(section):
        return from_mapping(CalibrateSpec, section, "calibrate").uncertainty

    assert read({}) == UncertaintySpec(method="auto", n_walkers=None, n_steps=1000)
    assert read({"uncertainty": {"method": "laplace"}}).method == "laplace"
    assert read({"uncertainty": "mcmc"}).method == "mcmc"
    with pytest.raises(ConfigError, match="laplace") as exc:
        read({"uncertainty": {"method": "laplaec"}})
    assert "calibrate.uncertainty.method" in str(exc.value)
    with pytest.raises(ConfigError, match="n_steps"):
        read({"uncertainty": {"n_step": 10}})
    with pytest.raises(ConfigError, match="even number, found 7"):
        read({"uncertainty": {"n_walkers": 7}})
    with pytest.raises(ConfigError, match="≥ 2 × 5 free parameters") as exc:
        read({"uncertainty": {"n_walkers": 8}}).validate("calibrate.uncertainty", dim=5)
    assert exc.value.key == "calibrate.uncertainty.n_walkers"
