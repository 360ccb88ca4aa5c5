"""Newmark-β time stepping kernels (numba), in modal or physical coordinates.

The equations are M ü + C u̇ + K u + Gᵀ φ(G u − e(t), t) = B p(t), with linear M, C, K (K holding
the nonlinear springs' nominal stiffness k_j) and a few nonlinear springs j whose correction
force is φ_j(d) = k_j(t)·f_b(d) − k_j·(d + e_j), k_j(t) = k_j(1 + ε_j cos(ω_j t + ϕ_j)), f_b the
backlash function (d − b for d > b, 0 for |d| ≤ b, d + b for d < −b), as in [A]'s gear mesh
(docs/references.md).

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
def _phi_kt(d, kt, k, b, e, out, slope):
    """φ(d) and dφ/dd with the step's mesh stiffness kt already evaluated."""
    for j in range(d.size):
        dj = d[j]
        if dj > b[j]:
            f = dj - b[j]
            s = kt[j]
        elif dj < -b[j]:
            f = dj + b[j]
            s = kt[j]
        else:
            f = 0.0
            s = 0.0
        out[j] = kt[j] * f - k[j] * (dj + e[j])
        slope[j] = s - k[j]


@njit(cache=True)
def _nonlinear_solve(d, d_lin, H, t, k, eps, omega, phase, b, e, f, slope, work):
    """Solve d + H φ(d) = d_lin for d (in place, started from the given d); φ(d) left in f.

    ``work`` is (n_nl, n_nl + 3).
    """
    n = d.size
    J = work[:, :n]
    r = work[:, n]
    dx = work[:, n + 1]
    kt = work[:, n + 2]
    scale = 1e-300
    for j in range(n):
        scale = max(scale, abs(d_lin[j]), b[j])
        kt[j] = k[j] * (1.0 + eps[j] * np.cos(omega[j] * t + phase[j]))
    for it in range(NEWTON_MAXITER):
        _phi_kt(d, kt, k, b, e, f, slope)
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
def _output_order(kind):
    """Permutation grouping the outputs by kind, and the start of each kind's group (4,)."""
    order = np.argsort(kind, kind="mergesort")
    starts = np.zeros(4, dtype=np.int64)
    for q in range(3):
        starts[q + 1] = starts[q] + np.sum(kind == q)
    return order, starts


@njit(cache=True)
def _outputs(y_row, CyT, DyT, order, starts, a, v, u, p_row, buf):
    """y = C_y x + D_y p for one step; CyT (m, n_out), DyT (n_loads, n_out) in kind order.

    The loops run over contiguous output columns (vectorised, no reductions); each output is
    still summed over the states and then the loads in index order.
    """
    n_out = buf.size
    for o in range(n_out):
        buf[o] = 0.0
    for q in range(3):
        o0, o1 = starts[q], starts[q + 1]
        if o1 > o0:
            x = a if q == 0 else (v if q == 1 else u)
            for r in range(x.size):
                xr = x[r]
                for o in range(o0, o1):
                    buf[o] += CyT[r, o] * xr
    for l in range(p_row.size):
        pl = p_row[l]
        for o in range(n_out):
            buf[o] += DyT[l, o] * pl
    for o in range(n_out):
        y_row[order[o]] = buf[o]


@njit(cache=True)
def _kind_sorted(Cy, Dy, order):
    """CyT (m, n_out) and DyT (n_loads, n_out), columns in the order of ``order``."""
    CyT = np.empty((Cy.shape[1], order.size))
    DyT = np.empty((Dy.shape[1], order.size))
    for o in range(order.size):
        CyT[:, o] = Cy[order[o]]
        DyT[:, o] = Dy[order[o]]
    return CyT, DyT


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
    c1 = (0.5 - beta) * dt * dt
    c2 = (1.0 - gamma) * dt
    gdt = gamma * dt
    H = np.zeros((nn, nn))
    for i in range(nn):
        for j in range(nn):
            acc = 0.0
            for r in range(m):
                acc += Gq[i, r] * sinv[r] * Gq[j, r]
            H[i, j] = bdt2 * acc
    BqT = np.ascontiguousarray(Bq.T)
    GqT = np.ascontiguousarray(Gq.T)
    order, starts = _output_order(kind)
    CyT, DyT = _kind_sorted(Cy, Dy, order)
    buf = np.zeros(order.size)
    q = np.zeros(m)
    qd = np.zeros(m)
    qa = np.zeros(m)
    qt = np.zeros(m)
    vt = np.zeros(m)
    fq = np.zeros(m)
    d = np.zeros(nn)
    d_lin = np.zeros(nn)
    f = np.zeros(nn)
    slope = np.zeros(nn)
    work = np.zeros((nn, nn + 3))
    # initial acceleration from equilibrium at rest: a0 = Bq p0 − Gqᵀ φ(−e0)
    if nn > 0:
        for j in range(nn):
            d[j] = -nl_err[0, j]
        _phi(d, t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0], f, slope)
    for l in range(nlo):
        pl = p[0, l]
        for r in range(m):
            qa[r] += BqT[l, r] * pl
    for j in range(nn):
        fj = f[j]
        for r in range(m):
            qa[r] -= Gq[j, r] * fj
    _outputs(y[0], CyT, DyT, order, starts, qa, qd, q, p[0], buf)
    for i in range(1, nt):
        t = t0 + i * dt
        for r in range(m):
            fq[r] = 0.0
        for l in range(nlo):
            pl = p[i, l]
            for r in range(m):
                fq[r] += BqT[l, r] * pl
        for r in range(m):
            qt[r] = q[r] + dt * qd[r] + c1 * qa[r]
            vt[r] = qd[r] + c2 * qa[r]
            qa[r] = (fq[r] - cq[r] * vt[r] - kq[r] * qt[r]) * sinv[r]
        if nn > 0:
            for j in range(nn):
                d_lin[j] = -nl_err[i, j]
            for r in range(m):
                xr = qt[r] + bdt2 * qa[r]
                for j in range(nn):
                    d_lin[j] += GqT[r, j] * xr
            if not _nonlinear_solve(d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                    nl_err[i], f, slope, work):  # fmt: skip
                return NONLINEAR_FAILED, i
            for r in range(m):
                fq[r] = 0.0
            for j in range(nn):
                fj = f[j]
                for r in range(m):
                    fq[r] += Gq[j, r] * fj
            for r in range(m):
                qa[r] -= sinv[r] * fq[r]
        norm = 0.0
        for r in range(m):
            q[r] = qt[r] + bdt2 * qa[r]
            qd[r] = vt[r] + gdt * qa[r]
            norm += abs(qa[r]) + abs(q[r])
        if not norm < BLOWUP:
            return DIVERGED, i
        _outputs(y[i], CyT, DyT, order, starts, qa, qd, q, p[i], buf)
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
    c1 = (0.5 - beta) * dt * dt
    c2 = (1.0 - gamma) * dt
    gdt = gamma * dt
    SKT = np.ascontiguousarray(SK.T)
    SCT = np.ascontiguousarray(SC.T)
    SBT = np.ascontiguousarray(SB.T)
    GT = np.ascontiguousarray(G.T)
    WT = np.ascontiguousarray(W.T)
    order, starts = _output_order(kind)
    CyT, DyT = _kind_sorted(Cy, Dy, order)
    buf = np.zeros(order.size)
    u = np.zeros(n)
    v = np.zeros(n)
    a = np.zeros(n)
    ut = np.zeros(n)
    vt = np.zeros(n)
    d = np.zeros(nn)
    d_lin = np.zeros(nn)
    f = np.zeros(nn)
    slope = np.zeros(nn)
    work = np.zeros((nn, nn + 3))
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
    _outputs(y[0], CyT, DyT, order, starts, a, v, u, p[0], buf)
    for i in range(1, nt):
        t = t0 + i * dt
        for r in range(n):
            ut[r] = u[r] + dt * v[r] + c1 * a[r]
            vt[r] = v[r] + c2 * a[r]
            a[r] = 0.0
        for l in range(nlo):
            pl = p[i, l]
            for r in range(n):
                a[r] += SBT[l, r] * pl
        for c in range(n):
            uc = ut[c]
            vc = vt[c]
            for r in range(n):
                a[r] -= SKT[c, r] * uc + SCT[c, r] * vc
        if nn > 0:
            for j in range(nn):
                d_lin[j] = -nl_err[i, j]
            for r in range(n):
                xr = ut[r] + bdt2 * a[r]
                for j in range(nn):
                    d_lin[j] += GT[r, j] * xr
            if not _nonlinear_solve(d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b,
                                    nl_err[i], f, slope, work):  # fmt: skip
                return NONLINEAR_FAILED, i
            for j in range(nn):
                fj = f[j]
                for r in range(n):
                    a[r] -= WT[j, r] * fj
        norm = 0.0
        for r in range(n):
            u[r] = ut[r] + bdt2 * a[r]
            v[r] = vt[r] + gdt * a[r]
            norm += abs(a[r]) + abs(u[r])
        if not norm < BLOWUP:
            return DIVERGED, i
        _outputs(y[i], CyT, DyT, order, starts, a, v, u, p[i], buf)
    return OK, nt


@njit(cache=True, parallel=True)
def newmark_modal_batch(
    kq,
    cq,
    Bq,
    p,
    Cy,
    kind,
    Dy,
    Gq,
    nl_k,
    nl_eps,
    nl_omega,
    nl_phase,
    nl_b,
    nl_err,
    t0,
    dt,
    beta,
    gamma,
    y,
    status,
):
    """:func:`newmark_modal` for n_sets parameter sets in parallel (leading axis = set).

    p and nl_err are shared by all sets; y (n_sets, n_steps, n_out) and status (n_sets, 2)
    are written.
    """
    for s in prange(kq.shape[0]):
        st, step = newmark_modal(
            kq[s],
            cq[s],
            Bq[s],
            p,
            Cy[s],
            kind,
            Dy[s],
            Gq[s],
            nl_k[s],
            nl_eps[s],
            nl_omega[s],
            nl_phase[s],
            nl_b[s],
            nl_err,
            t0,
            dt,
            beta,
            gamma,
            y[s],
        )
        status[s, 0] = st
        status[s, 1] = step


@njit(cache=True, parallel=True)
def newmark_dense_batch(
    SK,
    SC,
    SB,
    MB,
    MG,
    p,
    Cy,
    kind,
    Dy,
    G,
    W,
    H,
    nl_k,
    nl_eps,
    nl_omega,
    nl_phase,
    nl_b,
    nl_err,
    t0,
    dt,
    beta,
    gamma,
    y,
    status,
):
    """:func:`newmark_dense` for n_sets parameter sets in parallel (leading axis = set)."""
    for s in prange(SK.shape[0]):
        st, step = newmark_dense(
            SK[s],
            SC[s],
            SB[s],
            MB[s],
            MG[s],
            p,
            Cy[s],
            kind,
            Dy[s],
            G[s],
            W[s],
            H[s],
            nl_k[s],
            nl_eps[s],
            nl_omega[s],
            nl_phase[s],
            nl_b[s],
            nl_err,
            t0,
            dt,
            beta,
            gamma,
            y[s],
        )
        status[s, 0] = st
        status[s, 1] = step


# reassociation and contraction only (no 'nnan'/'ninf': the divergence test must see NaN and
# inf): lets the per-step loop over modes, with its divergence sum, vectorise (1.4 -> 0.9 ms)
_VECTOR_MATH = {"reassoc", "contract", "arcp", "nsz"}


@njit(cache=True, fastmath=_VECTOR_MATH)
def newmark_modal_linear(kq, cq, Bq, p, Cy, kind, Dy, dt, beta, gamma, y):
    """Linear Newmark in modal coordinates (no nonlinear springs), all modes per step.

    The modal forces F = p Bqᵀ and the outputs y = (a | v | q) C_yᵀ + p D_yᵀ are block
    products; in between, the independent modal recurrences advance together, step by step
    (the inner loop over modes has no dependence, so it vectorises). The same recurrence and
    result as :func:`newmark_modal` without nonlinear springs. p (n_steps, n_loads),
    y (n_steps, n_out) is written. Returns (status, step).
    """
    m = kq.size
    nt = p.shape[0]
    A = np.dot(p, np.ascontiguousarray(Bq.T))  # (nt, m): forces, overwritten by accelerations
    need_v = False
    need_u = False
    for r in range(kind.size):
        need_v = need_v or kind[r] == 1
        need_u = need_u or kind[r] == 2
    V = np.zeros((nt, m)) if need_v else np.zeros((1, m))
    U = np.zeros((nt, m)) if need_u else np.zeros((1, m))
    bdt2 = beta * dt * dt
    c1 = (0.5 - beta) * dt * dt
    c2 = (1.0 - gamma) * dt
    c3 = gamma * dt
    sinv = 1.0 / (1.0 + c3 * cq + bdt2 * kq)
    cs = cq * sinv
    ks = kq * sinv
    q = np.zeros(m)
    v = np.zeros(m)
    a0 = A[0].copy()  # the previous step's accelerations (a local array: no aliasing with A)
    s = 0.0
    for r in range(m):
        s += abs(a0[r])
    if not s < BLOWUP:  # divergence: a non-finite or huge value
        return DIVERGED, 0
    for i in range(1, nt):
        row = A[i]
        s = 0.0
        for r in range(m):
            qt = q[r] + dt * v[r] + c1 * a0[r]
            vt = v[r] + c2 * a0[r]
            a = row[r] * sinv[r] - cs[r] * vt - ks[r] * qt
            row[r] = a
            a0[r] = a
            q[r] = qt + bdt2 * a
            v[r] = vt + c3 * a
            s += abs(a)
        if not s < BLOWUP:
            return DIVERGED, i
        if need_v:
            V[i] = v
        if need_u:
            U[i] = q
    CyT = np.ascontiguousarray(Cy.T)
    Ya = np.dot(A, CyT)
    Yv = np.dot(V, CyT) if need_v else Ya
    Yu = np.dot(U, CyT) if need_u else Ya
    Yp = np.dot(p, np.ascontiguousarray(Dy.T))
    for i in range(nt):
        for r in range(kind.size):
            k = kind[r]
            y[i, r] = (Ya[i, r] if k == 0 else (Yv[i, r] if k == 1 else Yu[i, r])) + Yp[i, r]
    return OK, nt


@njit(cache=True, parallel=True)
def newmark_modal_linear_batch(kq, cq, Bq, p, Cy, kind, Dy, dt, beta, gamma, y, status):
    """:func:`newmark_modal_linear` for n_sets parameter sets in parallel (leading axis)."""
    for s in prange(kq.shape[0]):
        st, step = newmark_modal_linear(
            kq[s], cq[s], Bq[s], p, Cy[s], kind, Dy[s], dt, beta, gamma, y[s]
        )
        status[s, 0] = st
        status[s, 1] = step
