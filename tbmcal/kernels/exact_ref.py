"""Plain numpy twins of the kernels in :mod:`tbmcal.kernels.exact` (same arguments).

Written independently with whole-array numpy operations: the blocks' 2×2 matrices are built
from ``coef`` and applied as batched matrix products; the nonlinear solve is the numpy twin of
:mod:`tbmcal.kernels.newmark_ref`. The tests compare every kernel against its twin.
"""

from __future__ import annotations

import numpy as np

from .exact import BLOWUP, DIVERGED, NONLINEAR_FAILED, OK
from .newmark_ref import nonlinear_solve_numpy, phi_numpy


def _blocks(coef):
    """Φ, Γ0, Γ1 as (m, 2, 2) arrays from ``coef`` (12, m)."""
    return tuple(np.moveaxis(coef[4 * k : 4 * k + 4].reshape(2, 2, -1), -1, 0) for k in range(3))


def _forces(B_a, B_b, p):
    """Forces (…, m, 2) of the blocks for loads p (…, n_loads)."""
    fa = p @ B_a.T
    fb = p @ B_b.T if B_b.shape[0] else np.zeros_like(fa)
    return np.stack([fa, fb], axis=-1)


def exact_run_numpy(coef, Ba, Bb, p_in, n_sub, coefN, nl_idx, Gx, Ga, Gb, nl_k, nl_eps,
                    nl_omega, nl_phase, nl_b, nl_err, t0, dt, Cx, Dp, Dn, y):  # fmt: skip
    """Twin of :func:`tbmcal.kernels.exact.exact_run`."""
    m = coef.shape[1]
    nt = y.shape[0]
    Phi, G0, G1 = _blocks(coef)
    F = _forces(Ba, Bb, p_in)  # (nt_in, m, 2)
    x = np.zeros((m, 2))
    X = np.zeros((nt, m, 2))
    for j in range(1, p_in.shape[0]):
        x = (
            np.einsum("rab,rb->ra", Phi, x)
            + np.einsum("rab,rb->ra", G0, F[j - 1])
            + np.einsum("rab,rb->ra", G1, F[j])
        )
        if j % n_sub == 0:
            X[j // n_sub] = x
            if not np.sum(np.abs(x)) < BLOWUP:
                return DIVERGED, j // n_sub
    flat = lambda Z: np.concatenate([Z[..., 0], Z[..., 1]], axis=-1)  # noqa: E731
    P = p_in[::n_sub]
    y[:] = flat(X) @ Cx.T + P @ Dp.T
    nn = Gx.shape[0]
    if nn == 0:
        return OK, nt
    PhiN, G0N, G1N = _blocks(coefN)
    mn = nl_idx.size
    Gxb = np.stack([Gx[:, :mn], Gx[:, mn:]], axis=-1)  # (nn, mn, 2)
    XL = X[:, nl_idx]  # the load states of the coupled blocks
    Gf = np.stack([Ga, Gb if Gb.shape[0] else np.zeros_like(Ga)], axis=-1)  # (m, nn, 2)
    # H[i, j] = Σ_r Gx_r[i] · Γ1_r · Gf_r[j]
    H = np.einsum("irb,rbc,rjc->ij", Gxb, G1N, Gf)
    d = -nl_err[0].copy()
    f, _ = phi_numpy(d, t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0])
    xn = np.zeros((mn, 2))
    XN = np.zeros((nt, mn, 2))
    PHI = np.zeros((nt, nn))
    PHI[0] = f
    for i in range(1, nt):
        t = t0 + i * dt
        g_prev = np.einsum("rjc,j->rc", Gf, f)
        pred = np.einsum("rab,rb->ra", PhiN, xn) - np.einsum("rab,rb->ra", G0N, g_prev)
        d_lin = np.einsum("irb,rb->i", Gxb, XL[i] + pred) - nl_err[i]
        d, f, ok = nonlinear_solve_numpy(
            d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[i]
        )
        if not ok:
            return NONLINEAR_FAILED, i
        xn = pred - np.einsum("rab,rb->ra", G1N, np.einsum("rjc,j->rc", Gf, f))
        if not np.sum(np.abs(xn)) < BLOWUP:
            return DIVERGED, i
        XN[i] = xn
        PHI[i] = f
    CxN = np.concatenate([Cx[:, :m][:, nl_idx], Cx[:, m:][:, nl_idx]], axis=1)
    y += flat(XN) @ CxN.T + PHI @ Dn.T
    return OK, nt


def exact_run_batch_numpy(coef, Ba, Bb, p_in, n_sub, coefN, nl_idx, Gx, Ga, Gb, nl_k, nl_eps,
                          nl_omega, nl_phase, nl_b, nl_err, t0, dt, Cx, Dp, Dn, y,
                          status):  # fmt: skip
    """Twin of :func:`tbmcal.kernels.exact.exact_run_batch` (a plain loop over sets)."""
    for s in range(coef.shape[0]):
        status[s] = exact_run_numpy(
            coef[s],
            Ba[s],
            Bb[s],
            p_in,
            n_sub,
            coefN[s],
            nl_idx[s],
            Gx[s],
            Ga[s],
            Gb[s],
            nl_k[s],
            nl_eps[s],
            nl_omega[s],
            nl_phase[s],
            nl_b[s],
            nl_err,
            t0,
            dt,
            Cx[s],
            Dp[s],
            Dn[s],
            y[s],
        )
