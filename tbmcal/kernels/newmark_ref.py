"""Plain numpy twins of the kernels in :mod:`tbmcal.kernels.newmark` (same arguments).

Written independently with whole-vector numpy operations and ``np.linalg.solve``; the tests
compare every kernel against its twin.
"""

from __future__ import annotations

import numpy as np

from .newmark import BLOWUP, DIVERGED, NEWTON_MAXITER, NEWTON_TOL, NONLINEAR_FAILED, OK


def phi_numpy(d, t, k, eps, omega, phase, b, e):
    kt = k * (1.0 + eps * np.cos(omega * t + phase))
    fb = np.where(d > b, d - b, np.where(d < -b, d + b, 0.0))
    slope = np.where(np.abs(d) > b, kt, 0.0) - k
    return kt * fb - k * (d + e), slope


def nonlinear_solve_numpy(d, d_lin, H, t, k, eps, omega, phase, b, e):
    """Newton on d + H φ(d) = d_lin; returns (d, φ(d), converged)."""
    d = d.copy()
    scale = max(np.max(np.abs(d_lin), initial=0.0), np.max(b, initial=0.0), 1e-300)
    for it in range(NEWTON_MAXITER):
        f, slope = phi_numpy(d, t, k, eps, omega, phase, b, e)
        res = d + H @ f - d_lin
        if np.max(np.abs(res)) <= NEWTON_TOL * scale:
            return d, f, True
        J = np.eye(d.size) + H * slope[None, :]
        d = d - (1.0 if it < 10 else 0.5) * np.linalg.solve(J, res)
    return d, f, False


def _outputs(Cy, kind, Dy, a, v, u, p_row):
    x = np.where(kind[:, None] == 0, a[None, :], np.where(kind[:, None] == 1, v, u))
    return np.sum(Cy * x, axis=1) + Dy @ p_row


def newmark_modal_numpy(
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
):
    """Twin of :func:`tbmcal.kernels.newmark.newmark_modal`."""
    Sinv = np.diag(1.0 / (1.0 + gamma * dt * cq + beta * dt**2 * kq))
    return _newmark_numpy(
        np.diag(kq),
        np.diag(cq),
        np.eye(kq.size),
        Sinv,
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
    )


def newmark_dense_numpy(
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
):
    """Twin of :func:`tbmcal.kernels.newmark.newmark_dense` (takes the same products)."""
    n = SK.shape[0]
    nt = p.shape[0]
    bdt2 = beta * dt * dt
    u, v = np.zeros(n), np.zeros(n)
    f = np.zeros(G.shape[0])
    if G.shape[0]:
        f, _ = phi_numpy(-nl_err[0], t0, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[0])
    a = MB @ p[0] - MG @ f
    y[0] = _outputs(Cy, kind, Dy, a, v, u, p[0])
    d = -nl_err[0].copy()
    for i in range(1, nt):
        t = t0 + i * dt
        ut = u + dt * v + (0.5 - beta) * dt**2 * a
        vt = v + (1 - gamma) * dt * a
        a = SB @ p[i] - SK @ ut - SC @ vt
        if G.shape[0]:
            d_lin = G @ (ut + bdt2 * a) - nl_err[i]
            d, f, ok = nonlinear_solve_numpy(
                d, d_lin, H, t, nl_k, nl_eps, nl_omega, nl_phase, nl_b, nl_err[i]
            )
            if not ok:
                return NONLINEAR_FAILED, i
            a = a - W @ f
        u = ut + bdt2 * a
        v = vt + gamma * dt * a
        if not np.sum(np.abs(a) + np.abs(u)) < BLOWUP:
            return DIVERGED, i
        y[i] = _outputs(Cy, kind, Dy, a, v, u, p[i])
    return OK, nt


def _newmark_numpy(
    Kq,
    Cq,
    Mq,
    Sinv,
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
):
    W = Sinv @ Gq.T
    H = beta * dt**2 * Gq @ W
    Minv = np.linalg.inv(Mq)
    return newmark_dense_numpy(
        Sinv @ Kq,
        Sinv @ Cq,
        Sinv @ Bq,
        Minv @ Bq,
        Minv @ Gq.T,
        p,
        Cy,
        kind,
        Dy,
        Gq,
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
    )


def newmark_modal_batch_numpy(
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
    """Twin of :func:`tbmcal.kernels.newmark.newmark_modal_batch` (a plain loop over sets)."""
    for s in range(kq.shape[0]):
        status[s] = newmark_modal_numpy(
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


def newmark_dense_batch_numpy(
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
    """Twin of :func:`tbmcal.kernels.newmark.newmark_dense_batch`."""
    for s in range(SK.shape[0]):
        status[s] = newmark_dense_numpy(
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


def newmark_modal_linear_numpy(kq, cq, Bq, p, Cy, kind, Dy, dt, beta, gamma, y):
    """Twin of :func:`tbmcal.kernels.newmark.newmark_modal_linear`: one mode at a time."""
    m, nt = kq.size, p.shape[0]
    F = Bq @ p.T  # (m, nt)
    X = np.zeros((3, m, nt))
    for r in range(m):
        sinv = 1.0 / (1.0 + gamma * dt * cq[r] + beta * dt**2 * kq[r])
        q = v = 0.0
        a = F[r, 0]
        X[0, r, 0] = a
        for i in range(1, nt):
            qt = q + dt * v + (0.5 - beta) * dt**2 * a
            vt = v + (1 - gamma) * dt * a
            a = (F[r, i] - cq[r] * vt - kq[r] * qt) * sinv
            q = qt + beta * dt**2 * a
            v = vt + gamma * dt * a
            X[:, r, i] = a, v, q
    bad = ~(np.sum(np.abs(X[0]), axis=0) < BLOWUP)
    if bad.any():
        return DIVERGED, int(np.argmax(bad))
    for r in range(Cy.shape[0]):
        y[:, r] = Cy[r] @ X[kind[r]] + Dy[r] @ p.T
    return OK, nt


def newmark_modal_linear_batch_numpy(kq, cq, Bq, p, Cy, kind, Dy, dt, beta, gamma, y, status):
    """Twin of :func:`tbmcal.kernels.newmark.newmark_modal_linear_batch`."""
    for s in range(kq.shape[0]):
        status[s] = newmark_modal_linear_numpy(
            kq[s], cq[s], Bq[s], p, Cy[s], kind, Dy[s], dt, beta, gamma, y[s]
        )
