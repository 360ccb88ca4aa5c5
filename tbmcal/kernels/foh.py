"""Coefficients of the exact first-order-hold recurrence of :mod:`tbmcal.kernels.exact`.

For ẋ = A x + b F(t) with F piecewise linear over a step h,
x(h) = Φ x(0) + Γ0 F(0) + Γ1 F(h) with Φ = e^{A h}, Γ1 = ∫_0^h e^{Aη}(h − η)/h dη b and
Γ0 = ∫_0^h e^{Aη} dη b − Γ1 (Franklin, Powell & Workman, Digital Control of Dynamic Systems,
3rd ed., §6.3.2, "triangle hold equivalent"). Two ways to evaluate them:

- a classically damped mode (A = [[0, 1], [−ω², −2ζω]], b = [0, 1]): the block-triangular
  matrix exponential expm([[A h, b h, 0], [0, 0, 1], [0, 0, 0]]) = [[Φ, Γ0 + Γ1, Γ1], …]
  (Van Loan, IEEE Trans. Autom. Control 23 (1978) 395, "Computing integrals involving the
  matrix exponential"), valid for every ω ≥ 0 and ζ ≥ 0 (rigid, critical, overdamped);
- a scalar complex (or real) eigenvalue λ: Φ = e^{λh}, Γ1 = h φ2(λh), Γ0 = h (φ1 − φ2)(λh)
  with φ1(z) = (e^z − 1)/z and φ2(z) = (e^z − 1 − z)/z² (the exponential-integrator φ
  functions, by their Taylor series near 0).

``coef`` rows (12, m): Φ (00, 01, 10, 11), Γ0 and Γ1 (state 0 from force a, state 0 from
force b, state 1 from a, state 1 from b).

``trapezoid`` (a boolean per block, or per eigenvalue) replaces the exact coefficients by the
trapezoidal rule's, Φ = (I − A h/2)⁻¹ (I + A h/2), Γ0 = Γ1 = (I − A h/2)⁻¹ b h/2 (for the
second-order modes: Newmark's average acceleration, the same recurrence). The nonlinear
springs' recurrence uses it for the blocks with |λ|·h above :data:`TRAPEZOID_ABOVE`: an exact
block's response to a force ramp overshoots the static response when |λ|·h > π (by up to
22 %), which makes the implicit spring solve ill-posed when a backlash opens and the
correction force removes a stiff mesh spring; the trapezoidal response never exceeds it.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

#: |z| below which φ1, φ2 are summed from their Taylor series
SERIES_BELOW = 0.1
#: |λ|·h above which the nonlinear springs' recurrence takes the trapezoidal coefficients
TRAPEZOID_ABOVE = 1.5


def phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ1(z) = (e^z − 1)/z and φ2(z) = (e^z − 1 − z)/z² (complex or real arrays)."""
    z = np.asarray(z)
    small = np.abs(z) < SERIES_BELOW
    zs = np.where(small, z, 0.0)
    p1 = np.zeros_like(zs)
    p2 = np.zeros_like(zs)
    term = np.ones_like(zs)
    fact = 1.0
    for k in range(12):  # φ1 = Σ z^k/(k+1)!, φ2 = Σ z^k/(k+2)!
        fact *= k + 1
        p1 = p1 + term / fact
        p2 = p2 + term / (fact * (k + 2))
        term = term * zs
    zl = np.where(small, 1.0, z)
    e = np.exp(zl)
    big1 = (e - 1.0) / zl
    big2 = (e - 1.0 - zl) / (zl * zl)
    return np.where(small, p1, big1), np.where(small, p2, big2)


def _scalar_gains(z: np.ndarray, h: float, trapezoid) -> tuple:
    """(Φ, Γ0, Γ1) of ż = λ z + f for z = λh: exact, or trapezoidal where ``trapezoid``."""
    p1, p2 = phi12(z)
    e, g0, g1 = np.exp(z), h * (p1 - p2), h * p2
    if trapezoid is not None and np.any(trapezoid):
        den = 1.0 - 0.5 * z
        e = np.where(trapezoid, (1.0 + 0.5 * z) / den, e)
        g0 = np.where(trapezoid, 0.5 * h / den, g0)
        g1 = np.where(trapezoid, 0.5 * h / den, g1)
    return e, g0, g1


def modal_coefficients(kq: np.ndarray, cq: np.ndarray, h: float, trapezoid=None) -> np.ndarray:
    """coef (12, m) of classically damped modes q̈ + cq q̇ + kq q = f (one force per block)."""
    m = kq.size
    N = np.zeros((m, 4, 4))
    N[:, 0, 1] = h
    N[:, 1, 0] = -kq * h
    N[:, 1, 1] = -cq * h
    N[:, 1, 2] = h
    N[:, 2, 3] = 1.0
    E = expm(N) if m else np.zeros((0, 4, 4))
    coef = np.zeros((12, m))
    coef[0], coef[1], coef[2], coef[3] = E[:, 0, 0], E[:, 0, 1], E[:, 1, 0], E[:, 1, 1]
    g1 = E[:, :2, 3]
    g0 = E[:, :2, 2] - g1
    coef[4], coef[6] = g0[:, 0], g0[:, 1]  # force b absent: rows 5, 7, 9, 11 stay 0
    coef[8], coef[10] = g1[:, 0], g1[:, 1]
    if trapezoid is not None and np.any(trapezoid):
        A = np.zeros((m, 2, 2))
        A[:, 0, 1] = 1.0
        A[:, 1, 0] = -kq
        A[:, 1, 1] = -cq
        eye = np.eye(2)
        L = eye - 0.5 * h * A
        Phi = np.linalg.solve(L, eye + 0.5 * h * A)
        g = np.linalg.solve(L, np.broadcast_to(np.array([0.0, 0.5 * h]), (m, 2))[..., None])[..., 0]
        tr = np.asarray(trapezoid, dtype=bool)
        trap = np.zeros((12, m))
        trap[0], trap[1], trap[2], trap[3] = Phi[:, 0, 0], Phi[:, 0, 1], Phi[:, 1, 0], Phi[:, 1, 1]
        trap[4], trap[6], trap[8], trap[10] = g[:, 0], g[:, 1], g[:, 0], g[:, 1]
        coef[:, tr] = trap[:, tr]
    return coef


def complex_coefficients(lam: np.ndarray, h: float, trapezoid=None) -> np.ndarray:
    """coef (12, m) of complex eigenvalues λ (one per conjugate pair), z = a + i b in real
    form: multiplication by a complex number c + i s is [[c, −s], [s, c]]."""
    z = np.asarray(lam, dtype=complex) * h
    coef = np.zeros((12, z.size))
    for k, g in enumerate(_scalar_gains(z, h, trapezoid)):
        coef[4 * k], coef[4 * k + 1] = g.real, -g.imag
        coef[4 * k + 2], coef[4 * k + 3] = g.imag, g.real
    return coef


def real_pair_coefficients(
    lam_a: np.ndarray, lam_b: np.ndarray, h: float, trapezoid_ab=(None, None)
) -> np.ndarray:
    """coef (12, m) of blocks holding two real eigenvalues (state 0: λ_a, force a; state 1:
    λ_b, force b)."""
    coef = np.zeros((12, np.size(lam_a)))
    for lam, rows, tr in zip((lam_a, lam_b), ((0, 4, 8), (3, 7, 11)), trapezoid_ab, strict=True):
        z = np.asarray(lam, dtype=float) * h
        for r, g in zip(rows, _scalar_gains(z, h, tr), strict=True):
            coef[r] = g
    return coef
