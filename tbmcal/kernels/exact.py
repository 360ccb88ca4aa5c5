"""Exact (first-order-hold) discretisation kernels (numba), in real 2×2 modal blocks.

The linear part is a set of independent first-order blocks (ẋ_r = A_r x_r + b_r F_r(t), two
states each): a classically damped mode (q, q̇), q̈ + 2ζω q̇ + ω² q = f, or a conjugate pair of
complex modes of the first-order system written in real form (z = a + i b, ż = λ z + β p), or
two real (overdamped) eigenvalues. With the input taken piecewise linear between its samples
(first-order hold) the recurrence

    x_{j+1} = Φ x_j + Γ0 F_j + Γ1 F_{j+1},   Φ = e^{A h},
    Γ1 = ∫_0^h e^{Aη} (h − η)/h dη b,   Γ0 = ∫_0^h e^{Aη} dη b − Γ1

is exact at any step h (the "triangle-hold equivalent": Franklin, Powell & Workman, Digital
Control of Dynamic Systems, 3rd ed., §6.3.2; the same Φ, Γ as scipy.signal.cont2discrete with
method 'foh'). The blocks' coefficients come in as ``coef`` (12, m): rows 0-3 Φ (00, 01, 10,
11), rows 4-7 Γ0 and 8-11 Γ1 (state 0 from force a, state 0 from force b, state 1 from a,
state 1 from b). The forces are F_a = B_a p and, for complex blocks, F_b = B_b p (B_b with zero
rows for classical modes: one force per block). States are stored [x_0 of every block | x_1].

Loads arrive on an input grid of step h = dt / n_sub (the loads' own resolution, so that the
response to the piecewise-linear load is exact, not to its resampling on the model grid);
the load response is exact at h and kept at every n_sub-th step, its n_sub input steps per
model step summed by one matrix product (BLAS) for a chunk of steps at once. The nonlinear springs
(backlash, time-varying mesh stiffness; their nominal k is in the linear part) add the
correction forces −Gᵀ φ(G u − e(t), t) as a second input, by superposition: a recurrence at
the model step dt with the same hold, implicit in φ at the new step. The deformations are
d = d_lin − H φ(d) with H = G_x Γ1 G_f, solved by the Newton iterations of
:mod:`tbmcal.kernels.newmark`; exact whenever the correction force is piecewise linear in time
(no backlash contact change, no mesh variation), second order otherwise. Only the blocks a
spring acts on (``nl_idx``) take part, with coefficients ``coefN`` at dt (trapezoidal for the
stiff blocks: :mod:`tbmcal.kernels.foh`).

Outputs (accelerations exactly from the state and the input, a = f − 2ζω v − ω² q for a mode)
are y = C_x x + D_p p + D_n φ on the model grid. Status codes as in
:mod:`tbmcal.kernels.newmark`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .newmark import (
    _VECTOR_MATH,
    BLOWUP,
    DIVERGED,
    NONLINEAR_FAILED,
    OK,
    _nonlinear_solve,
    _phi,
)

#: model steps per chunk of the load response (its inputs and states stay in cache)
CHUNK = 256


@njit(cache=True, fastmath=_VECTOR_MATH)
def _load_response(coef, Ba, Bb, p_in, n_sub, P, CxT, GxT, Y, DL):
    """Load-only response from rest on the model grid: Y = X Cxᵀ (nt, n_out) and the
    nonlinear springs' deformations DL = X Gxᵀ (nt, n_nl) of the states X (nt, 2m) at the
    model steps; P (nt, n_loads) holds the loads at those steps.

    Advanced in the shifted state ξ_j = x_j − Γ1 F_j, for which the recurrence has a single
    input term, ξ_{j+1} = Φ ξ_j + W p_j with W = (Φ Γ1 + Γ0) B (the form scipy's 'foh' also
    uses). Over one model step of n_sub input steps this sums to
    ξ_{i+1} = Φ^n_sub ξ_i + Σ_k Φ^(n_sub−1−k) W p_{i·n_sub+k}: the inputs of CHUNK model
    steps at once are one matrix product of the loads, viewed as (nt − 1, n_sub·n_loads), with
    the stacked Φ^(n_sub−1−k) W (BLAS, not a loop over the input steps), and the recurrence
    runs at the model step; x = ξ + Γ1 B p. X is kept a chunk at a time. Returns the first
    model step whose state is not finite or above BLOWUP, or -1.
    """
    m = coef.shape[1]
    nt = Y.shape[0]
    nl = p_in.shape[1]
    two = Bb.shape[0] > 0
    c0, c1, c2, c3 = coef[0], coef[1], coef[2], coef[3]
    # W = (Φ Γ1 + Γ0) B and V = Γ1 B, (n_loads, 2m): state 0 of every block, then state 1
    W = np.zeros((nl, 2 * m))
    VT = np.zeros((nl, 2 * m))
    for r in range(m):
        ga0 = c0[r] * coef[8, r] + c1[r] * coef[10, r] + coef[4, r]
        gb0 = c0[r] * coef[9, r] + c1[r] * coef[11, r] + coef[5, r]
        ga1 = c2[r] * coef[8, r] + c3[r] * coef[10, r] + coef[6, r]
        gb1 = c2[r] * coef[9, r] + c3[r] * coef[11, r] + coef[7, r]
        for l in range(nl):
            a = Ba[r, l]
            b = Bb[r, l] if two else 0.0
            W[l, r] = ga0 * a + gb0 * b
            W[l, m + r] = ga1 * a + gb1 * b
            VT[l, r] = coef[8, r] * a + coef[9, r] * b
            VT[l, m + r] = coef[10, r] * a + coef[11, r] * b
    # rows k·n_loads + l: Φ^(n_sub−1−k) W[l]; pw = Φ^j as it goes, Φ^n_sub at the end
    WS = np.empty((n_sub * nl, 2 * m))
    pw = np.zeros((4, m))
    pw[0, :] = 1.0
    pw[3, :] = 1.0
    for k in range(n_sub - 1, -1, -1):
        for l in range(nl):
            w = W[l]
            ws = WS[k * nl + l]
            for r in range(m):
                ws[r] = pw[0, r] * w[r] + pw[1, r] * w[m + r]
                ws[m + r] = pw[2, r] * w[r] + pw[3, r] * w[m + r]
        for r in range(m):
            a0, a1, a2, a3 = pw[0, r], pw[1, r], pw[2, r], pw[3, r]
            pw[0, r] = c0[r] * a0 + c1[r] * a2
            pw[1, r] = c0[r] * a1 + c1[r] * a3
            pw[2, r] = c2[r] * a0 + c3[r] * a2
            pw[3, r] = c2[r] * a1 + c3[r] * a3
    P2 = np.ascontiguousarray(p_in)[: (nt - 1) * n_sub].reshape((nt - 1, n_sub * nl))
    X = np.empty((min(CHUNK, nt - 1), 2 * m))
    Y[0, :] = 0.0  # from rest: x_0 = 0
    DL[0, :] = 0.0
    xi = np.zeros(2 * m)
    for l in range(nl):  # ξ_0 = −Γ1 F_0
        pl = P[0, l]
        for r in range(2 * m):
            xi[r] -= VT[l, r] * pl
    for i0 in range(1, nt, CHUNK):
        n = min(CHUNK, nt - i0)
        Xc = X[:n]
        np.dot(P2[i0 - 1 : i0 - 1 + n], WS, Xc)  # the inputs of steps i0 − 1 → i0, …
        for c in range(n):
            xr = Xc[c]
            for r in range(m):
                u0 = xi[r]
                u1 = xi[m + r]
                xi[r] = pw[0, r] * u0 + pw[1, r] * u1 + xr[r]
                xi[m + r] = pw[2, r] * u0 + pw[3, r] * u1 + xr[m + r]
            for r in range(2 * m):
                xr[r] = xi[r]
            for l in range(nl):
                pl = P[i0 + c, l]
                v = VT[l]
                for r in range(2 * m):
                    xr[r] += v[r] * pl
            norm = 0.0
            for r in range(2 * m):
                norm += abs(xr[r])
            if not norm < BLOWUP:
                return i0 + c
        np.dot(Xc, CxT, Y[i0 : i0 + n])
        if DL.shape[1] > 0:
            np.dot(Xc, GxT, DL[i0 : i0 + n])
    return -1


@njit(cache=True, fastmath=_VECTOR_MATH)
def _nonlinear_states(coefN, Gx, Ga, Gb, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err, t0,
                      dt, DL, XN, PHI):  # fmt: skip
    """The nonlinear springs' response at the model step, by superposition on the load
    response, whose deformations of the springs are DL (nt, n_nl): the correction-force
    states of the coupled blocks go to XN (nt, 2mn) (row 0 at rest), φ to PHI (nt, n_nl).
    Returns (status, step)."""
    m = coefN.shape[1]
    nt = DL.shape[0]
    nn = Gx.shape[0]
    two = Gb.shape[0] > 0
    GaT = np.ascontiguousarray(Ga.T)  # (nn, m)
    GbT = np.ascontiguousarray(Gb.T) if two else np.zeros((nn, m))
    c0, c1, c2, c3 = coefN[0], coefN[1], coefN[2], coefN[3]
    g4, g5, g6, g7 = coefN[4], coefN[5], coefN[6], coefN[7]
    g8, g9, g10, g11 = coefN[8], coefN[9], coefN[10], coefN[11]
    # H = Gx Γ1 G_f: the deformations' response to φ at the end of a step
    H = np.zeros((nn, nn))
    ga = np.zeros(m)
    gb = np.zeros(m)
    for j in range(nn):
        for r in range(m):
            ga[r] = g8[r] * GaT[j, r] + g9[r] * GbT[j, r]
            gb[r] = g10[r] * GaT[j, r] + g11[r] * GbT[j, r]
        for i in range(nn):
            acc = 0.0
            for r in range(m):
                acc += Gx[i, r] * ga[r] + Gx[i, m + r] * gb[r]
            H[i, j] = acc
    xn0 = np.zeros(m)
    xn1 = np.zeros(m)
    p0 = np.zeros(m)
    p1 = np.zeros(m)
    na = np.zeros(m)
    nb = np.zeros(m)
    d = np.zeros(nn)
    d_lin = np.zeros(nn)
    f = np.zeros(nn)
    slope = np.zeros(nn)
    work = np.zeros((nn, nn + 3))
    for j in range(nn):
        d[j] = -nl_err[0, j]
    _phi(d, t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0], f, slope)
    PHI[0] = f
    XN[0, :] = 0.0
    for j in range(nn):
        fj = f[j]
        for r in range(m):
            na[r] += GaT[j, r] * fj
            nb[r] += GbT[j, r] * fj
    for i in range(1, nt):
        t = t0 + i * dt
        for r in range(m):
            u0 = xn0[r]
            u1 = xn1[r]
            p0[r] = c0[r] * u0 + c1[r] * u1 - g4[r] * na[r] - g5[r] * nb[r]
            p1[r] = c2[r] * u0 + c3[r] * u1 - g6[r] * na[r] - g7[r] * nb[r]
        for j in range(nn):
            acc = DL[i, j] - nl_err[i, j]
            for r in range(m):
                acc += Gx[j, r] * p0[r] + Gx[j, m + r] * p1[r]
            d_lin[j] = acc
        if not _nonlinear_solve(d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                nl_err[i], f, slope, work):  # fmt: skip
            return NONLINEAR_FAILED, i
        for r in range(m):
            na[r] = 0.0
            nb[r] = 0.0
        for j in range(nn):
            fj = f[j]
            for r in range(m):
                na[r] += GaT[j, r] * fj
                nb[r] += GbT[j, r] * fj
        norm = 0.0
        xo = XN[i]
        for r in range(m):
            a = na[r]
            b = nb[r]
            xn0[r] = p0[r] - g8[r] * a - g9[r] * b
            xn1[r] = p1[r] - g10[r] * a - g11[r] * b
            xo[r] = xn0[r]
            xo[m + r] = xn1[r]
            norm += abs(xn0[r]) + abs(xn1[r])
        if not norm < BLOWUP:
            return DIVERGED, i
        PHI[i] = f
    return OK, nt


@njit(cache=True, fastmath=_VECTOR_MATH)
def exact_run(coef, Ba, Bb, p_in, n_sub, coefN, nl_idx, Gx, Ga, Gb, nl_k, nl_eps, nl_omega,
              nl_phase, nl_b, nl_err, t0, dt, Cx, Dp, Dn, y):  # fmt: skip
    """Exact (FOH) simulation from rest in real 2×2 blocks, with or without nonlinear springs.

    coef (12, m) at the input step h = dt / n_sub; Ba, Bb (m, n_loads) (Bb (0, n_loads) for
    classical modes); p_in ((nt − 1)·n_sub + 1, n_loads) the loads on the input grid;
    nl_idx (mn,) the blocks a nonlinear spring couples to (the others' correction states stay
    zero), coefN (12, mn) their coefficients at dt; Gx (n_nl, 2mn) maps their states to the
    springs' deformations; Ga, Gb (mn, n_nl) map φ to their forces (which receive −G_a φ,
    −G_b φ); nl_* (n_nl,) and nl_err (nt, n_nl) as in
    :func:`tbmcal.kernels.newmark.newmark_modal`; Cx (n_out, 2m), Dp (n_out, n_loads),
    Dn (n_out, n_nl); y (nt, n_out) is written. Returns (status, step).
    """
    m = coef.shape[1]
    nt = y.shape[0]
    nn = Gx.shape[0]
    mn = nl_idx.size
    # the springs' deformations from all states: Gx scattered to the blocks nl_idx
    GxT = np.zeros((2 * m, nn))
    for r in range(mn):
        q = nl_idx[r]
        for j in range(nn):
            GxT[q, j] += Gx[j, r]
            GxT[m + q, j] += Gx[j, mn + r]
    P = np.ascontiguousarray(p_in[::n_sub])
    Y = np.empty((nt, y.shape[1]))
    DL = np.empty((nt, nn))
    bad = _load_response(coef, Ba, Bb, p_in, n_sub, P, np.ascontiguousarray(Cx.T), GxT, Y, DL)
    if bad >= 0:
        return DIVERGED, bad
    Y += np.dot(P, np.ascontiguousarray(Dp.T))
    if nn > 0:
        PHI = np.zeros((nt, nn))
        XN = np.zeros((nt, 2 * mn))
        st, step = _nonlinear_states(coefN, Gx, Ga, Gb, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                     nl_err, t0, dt, DL, XN, PHI)  # fmt: skip
        if st != OK:
            return st, step
        CxN = np.empty((2 * mn, Cx.shape[0]))
        for r in range(mn):
            CxN[r] = Cx[:, nl_idx[r]]
            CxN[mn + r] = Cx[:, m + nl_idx[r]]
        Y += np.dot(XN, CxN) + np.dot(PHI, np.ascontiguousarray(Dn.T))
    for i in range(nt):
        for o in range(y.shape[1]):
            y[i, o] = Y[i, o]
    return OK, nt


@njit(cache=True, parallel=True)
def exact_run_batch(coef, Ba, Bb, p_in, n_sub, coefN, nl_idx, Gx, Ga, Gb, nl_k, nl_eps,
                    nl_omega, nl_phase, nl_b, nl_err, t0, dt, Cx, Dp, Dn, y, status):  # fmt: skip
    """:func:`exact_run` for n_sets parameter sets in parallel (leading axis = set).

    p_in and nl_err are shared by all sets; y (n_sets, nt, n_out) and status (n_sets, 2) are
    written.
    """
    for s in prange(coef.shape[0]):
        st, step = exact_run(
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
        status[s, 0] = st
        status[s, 1] = step
