"""Newmark-β time stepping kernels (numba), in modal or physical coordinates.

The equations are M ü + C u̇ + K u + Gᵀ φ(G u − e(t), t) = B p(t), with linear M, C, K (K holding
the nonlinear springs' nominal stiffness k_j) and a few nonlinear springs j whose correction
force is φ_j(d) = k_j(t)·f_b(d) − k_j·(d + e_j), k_j(t) = k_j(1 + ε_j cos(ω_j t + ϕ_j)), f_b the
backlash function (d − b for d > b, 0 for |d| ≤ b, d + b for d < −b) [DOMAIN.md §2].

Each step solves for the new acceleration a with the Newmark predictors
ũ = u + dt u̇ + (½ − β) dt² a_n, ṽ = u̇ + (1 − γ) dt a_n (Newmark 1959; e.g. Chopra, Dynamics of
Structures, §5.4): S a = B p − C ṽ − K ũ − Gᵀ φ with S = M + γ dt C + β dt² K. The nonlinear
forces reduce to a small system in the n_nl spring deformations, d + H φ(d) = d_lin with
H = β dt² G S⁻¹ Gᵀ (a low-rank update of the factorised linear part), solved by Newton
iterations that are exact once the backlash contact states settle.

In modal coordinates (classical damping, mass-normalised modes) S is diagonal and every matrix
product is a scaled vector; the physical-coordinate kernel takes the dense products S⁻¹K, S⁻¹C,
S⁻¹B precomputed. Loads arrive as p (n_steps, n_loads); outputs are y = C_y · (a | v | u) + D_y p
per row (kind 0 acceleration, 1 velocity, 2 displacement), written to y (n_steps, n_out).

Status codes: 0 ok, 1 diverged (non-finite or above ``BLOWUP``), 2 the nonlinear solve failed.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

OK, DIVERGED, NONLINEAR_FAILED = 0, 1, 2
BLOWUP = 1e150
NEWTON_MAXITER = 40
NEWTON_TOL = 1e-11


@njit(cache=True)
def _phi(d, t, k, eps, omega, phase, b, e, out, slope):
    """Correction forces φ(d) and slopes dφ/dd of the nonlinear springs at time t."""
    for j in range(d.size):
        kt = k[j] * (1.0 + eps[j] * np.cos(omega[j] * t + phase[j]))
        dj = d[j]
        if dj > b[j]:
            f = dj - b[j]
            s = kt
        elif dj < -b[j]:
            f = dj + b[j]
            s = kt
        else:
            f = 0.0
            s = 0.0
        out[j] = kt * f - k[j] * (dj + e[j])
        slope[j] = s - k[j]


@njit(cache=True)
def _solve_small(A, r, x):
    """Solve A x = r in place (Gaussian elimination, partial pivoting); A, r are overwritten."""
    n = r.size
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            r[c], r[p] = r[p], r[c]
        piv = A[c, c]
        if piv == 0.0:
            return False
        for i in range(c + 1, n):
            f = A[i, c] / piv
            if f != 0.0:
                for j in range(c, n):
                    A[i, j] -= f * A[c, j]
                r[i] -= f * r[c]
    for i in range(n - 1, -1, -1):
        s = r[i]
        for j in range(i + 1, n):
            s -= A[i, j] * x[j]
        x[i] = s / A[i, i]
    return True


@njit(cache=True)
def _nonlinear_solve(d, d_lin, H, t, k, eps, omega, phase, b, e, f, slope, work):
    """Solve d + H φ(d) = d_lin for d (in place, started from the given d); φ(d) left in f."""
    n = d.size
    J = work[:, :n]
    r = work[:, n]
    dx = work[:, n + 1]
    scale = 1e-300
    for j in range(n):
        scale = max(scale, abs(d_lin[j]), b[j])
    for it in range(NEWTON_MAXITER):
        _phi(d, t, k, eps, omega, phase, b, e, f, slope)
        res = 0.0
        for i in range(n):
            s = d[i] - d_lin[i]
            for j in range(n):
                s += H[i, j] * f[j]
            r[i] = -s
            res = max(res, abs(s))
        if res <= NEWTON_TOL * scale:
            return True
        for i in range(n):
            for j in range(n):
                J[i, j] = H[i, j] * slope[j]
            J[i, i] += 1.0
        if not _solve_small(J, r, dx):
            return False
        step = 1.0 if it < 10 else 0.5  # damped steps break a rare cycle between kinks
        for i in range(n):
            d[i] += step * dx[i]
    return False


@njit(cache=True)
def _outputs(y_row, Cy, kind, Dy, a, v, u, p_row):
    for r in range(Cy.shape[0]):
        x = a if kind[r] == 0 else (v if kind[r] == 1 else u)
        s = 0.0
        for j in range(x.size):
            s += Cy[r, j] * x[j]
        for l in range(p_row.size):
            s += Dy[r, l] * p_row[l]
        y_row[r] = s


@njit(cache=True)
def newmark_modal(kq, cq, Bq, p, Cy, kind, Dy, Gq, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                  nl_err, t0, dt, beta, gamma, y):  # fmt: skip
    """Newmark in mass-normalised modal coordinates q, starting from rest.

    kq, cq (m,) modal stiffness ω² and damping 2ζω; Bq (m, n_loads) = Φᵀ B; p (n_steps, n_loads);
    Cy (n_out, m), kind (n_out,), Dy (n_out, n_loads); Gq (n_nl, m) = G Φ and the nonlinear
    spring arrays (n_nl,); nl_err (n_steps, n_nl) mesh error e(t) in m; t0, dt in s;
    y (n_steps, n_out) is written. Returns (status, step).
    """
    m = kq.size
    nt = p.shape[0]
    nn = Gq.shape[0]
    nlo = p.shape[1]
    s = 1.0 + gamma * dt * cq + beta * dt * dt * kq
    sinv = 1.0 / s
    bdt2 = beta * dt * dt
    H = np.zeros((nn, nn))
    for i in range(nn):
        for j in range(nn):
            acc = 0.0
            for r in range(m):
                acc += Gq[i, r] * sinv[r] * Gq[j, r]
            H[i, j] = bdt2 * acc
    q = np.zeros(m)
    qd = np.zeros(m)
    qa = np.zeros(m)
    d = np.zeros(nn)
    d_lin = np.zeros(nn)
    f = np.zeros(nn)
    slope = np.zeros(nn)
    work = np.zeros((nn, nn + 2))
    # initial acceleration from equilibrium at rest: a0 = Bq p0 − Gqᵀ φ(−e0)
    if nn > 0:
        for j in range(nn):
            d[j] = -nl_err[0, j]
        _phi(d, t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0], f, slope)
    for r in range(m):
        acc = 0.0
        for l in range(nlo):
            acc += Bq[r, l] * p[0, l]
        for j in range(nn):
            acc -= Gq[j, r] * f[j]
        qa[r] = acc
    _outputs(y[0], Cy, kind, Dy, qa, qd, q, p[0])
    qt = np.zeros(m)
    for i in range(1, nt):
        t = t0 + i * dt
        norm = 0.0
        for r in range(m):
            qt[r] = q[r] + dt * qd[r] + (0.5 - beta) * dt * dt * qa[r]
            vt = qd[r] + (1.0 - gamma) * dt * qa[r]
            acc = 0.0
            for l in range(nlo):
                acc += Bq[r, l] * p[i, l]
            qa[r] = (acc - cq[r] * vt - kq[r] * qt[r]) * sinv[r]
            qd[r] = vt
        if nn > 0:
            for j in range(nn):
                acc = 0.0
                for r in range(m):
                    acc += Gq[j, r] * (qt[r] + bdt2 * qa[r])
                d_lin[j] = acc - nl_err[i, j]
            if not _nonlinear_solve(d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                    nl_err[i], f, slope, work):  # fmt: skip
                return NONLINEAR_FAILED, i
            for r in range(m):
                acc = 0.0
                for j in range(nn):
                    acc += Gq[j, r] * f[j]
                qa[r] -= sinv[r] * acc
        for r in range(m):
            q[r] = qt[r] + bdt2 * qa[r]
            qd[r] += gamma * dt * qa[r]
            norm += abs(qa[r]) + abs(q[r])
        if not norm < BLOWUP:
            return DIVERGED, i
        _outputs(y[i], Cy, kind, Dy, qa, qd, q, p[i])
    return OK, nt


@njit(cache=True)
def newmark_dense(SK, SC, SB, MB, MG, p, Cy, kind, Dy, G, W, H, nl_k, nl_eps, nl_omega,
                  nl_phase, nl_b, nl_err, t0, dt, beta, gamma, y):  # fmt: skip
    """Newmark in physical coordinates for non-classical damping, starting from rest.

    SK, SC (n, n) = S⁻¹K, S⁻¹C; SB (n, n_loads) = S⁻¹B; MB = M⁻¹B and MG (n, n_nl) = M⁻¹Gᵀ for
    the initial acceleration; G (n_nl, n); W (n, n_nl) = S⁻¹Gᵀ; H (n_nl, n_nl) = β dt² G S⁻¹ Gᵀ;
    the rest as in :func:`newmark_modal`. Returns (status, step).
    """
    n = SK.shape[0]
    nt = p.shape[0]
    nn = G.shape[0]
    nlo = p.shape[1]
    bdt2 = beta * dt * dt
    u = np.zeros(n)
    v = np.zeros(n)
    a = np.zeros(n)
    ut = np.zeros(n)
    vt = np.zeros(n)
    d = np.zeros(nn)
    d_lin = np.zeros(nn)
    f = np.zeros(nn)
    slope = np.zeros(nn)
    work = np.zeros((nn, nn + 2))
    if nn > 0:
        for j in range(nn):
            d[j] = -nl_err[0, j]
        _phi(d, t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0], f, slope)
    for r in range(n):
        acc = 0.0
        for l in range(nlo):
            acc += MB[r, l] * p[0, l]
        for j in range(nn):
            acc -= MG[r, j] * f[j]
        a[r] = acc
    _outputs(y[0], Cy, kind, Dy, a, v, u, p[0])
    for i in range(1, nt):
        t = t0 + i * dt
        for r in range(n):
            ut[r] = u[r] + dt * v[r] + (0.5 - beta) * dt * dt * a[r]
            vt[r] = v[r] + (1.0 - gamma) * dt * a[r]
        norm = 0.0
        for r in range(n):
            acc = 0.0
            for l in range(nlo):
                acc += SB[r, l] * p[i, l]
            for c in range(n):
                acc -= SK[r, c] * ut[c] + SC[r, c] * vt[c]
            a[r] = acc
        if nn > 0:
            for j in range(nn):
                acc = 0.0
                for r in range(n):
                    acc += G[j, r] * (ut[r] + bdt2 * a[r])
                d_lin[j] = acc - nl_err[i, j]
            if not _nonlinear_solve(d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                    nl_err[i], f, slope, work):  # fmt: skip
                return NONLINEAR_FAILED, i
            for r in range(n):
                acc = 0.0
                for j in range(nn):
                    acc += W[r, j] * f[j]
                a[r] -= acc
        for r in range(n):
            u[r] = ut[r] + bdt2 * a[r]
            v[r] = vt[r] + gamma * dt * a[r]
            norm += abs(a[r]) + abs(u[r])
        if not norm < BLOWUP:
            return DIVERGED, i
        _outputs(y[i], Cy, kind, Dy, a, v, u, p[i])
    return OK, nt


@njit(cache=True, parallel=True)
def newmark_modal_batch(kq, cq, Bq, p, Cy, kind, Dy, Gq, nl_k, nl_eps, nl_omega, nl_phase,
                        nl_b, nl_err, t0, dt, beta, gamma, y, status):  # fmt: skip
    """:func:`newmark_modal` for n_sets parameter sets in parallel (leading axis = set).

    p and nl_err are shared by all sets; y (n_sets, n_steps, n_out) and status (n_sets, 2)
    are written.
    """
    for s in prange(kq.shape[0]):
        st, step = newmark_modal(kq[s], cq[s], Bq[s], p, Cy[s], kind, Dy[s], Gq[s], nl_k[s],
                                 nl_eps[s], nl_omega[s], nl_phase[s], nl_b[s], nl_err, t0, dt,
                                 beta, gamma, y[s])  # fmt: skip
        status[s, 0] = st
        status[s, 1] = step


@njit(cache=True, parallel=True)
def newmark_dense_batch(SK, SC, SB, MB, MG, p, Cy, kind, Dy, G, W, H, nl_k, nl_eps, nl_omega,
                        nl_phase, nl_b, nl_err, t0, dt, beta, gamma, y, status):  # fmt: skip
    """:func:`newmark_dense` for n_sets parameter sets in parallel (leading axis = set)."""
    for s in prange(SK.shape[0]):
        st, step = newmark_dense(SK[s], SC[s], SB[s], MB[s], MG[s], p, Cy[s], kind, Dy[s], G[s],
                                 W[s], H[s], nl_k[s], nl_eps[s], nl_omega[s], nl_phase[s],
                                 nl_b[s], nl_err, t0, dt, beta, gamma, y[s])  # fmt: skip
        status[s, 0] = st
        status[s, 1] = step
