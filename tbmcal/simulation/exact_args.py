"""Kernel inputs of the exact (first-order-hold) integrator, :mod:`tbmcal.kernels.exact`:
the linear part in real 2×2 modal blocks (classical modes, or the complex modes of the
damping-coupled groups), the nonlinear springs' coupling reduced to the blocks they act on."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..kernels import foh
from ..model.model import Model
from .excitation import Load, load_matrix
from .kernel_args import KernelArgs, classical_modes, spring_args
from .sensors import Sensor, output_matrices

#: complex modes with an eigenvector matrix worse conditioned than this: Newmark dense instead
MAX_EIGVEC_COND = 1e10
#: blocks whose coupling to the nonlinear springs is below this (relative) leave their recurrence
NL_COUPLING_TOL = 1e-12
#: modal damping terms c_ij below this × √(c_ii c_jj) do not couple modes i and j
DAMPING_COUPLING_TOL = 1e-10


def exact_args(
    model: Model,
    loads: Sequence[Load],
    sensors: Sequence[Sensor],
    *,
    path: str,
    max_mode_hz: float | None,
    n_sub: int,
    load_scale: float,
) -> KernelArgs | None:
    """Kernel inputs of :func:`tbmcal.kernels.exact.exact_run` for ``model`` with the loads
    on an input grid of step dt / ``n_sub`` (None: complex modes too ill-conditioned, take
    Newmark dense instead)."""
    B = load_matrix(model, loads, load_scale)
    S, kind, D = output_matrices(model, sensors, loads)
    nl = model.nonlinear_springs()
    dt = model.dt
    h = dt / n_sub
    w, phi, cq, M, C, K = classical_modes(model, path)
    G = nl.gauges
    nn = G.shape[0]
    acc, vel, dis = kind == 0, kind == 1, kind == 2
    common = dict(spring_args(kind, nl), limit_exceeded=False)
    if cq is not None:  # classical: modes (q, q̇), one force per block
        keep = slice(None)
        if max_mode_hz is not None:
            keep = w / (2 * np.pi) <= max_mode_hz
        ph, kq, cq = phi[:, keep], w[keep] ** 2, cq[keep]
        m = kq.size
        Bq, Cy, Gq = ph.T @ B, S @ ph, G @ ph
        Cx = np.zeros((len(kind), 2 * m))
        Cx[dis, :m] = Cy[dis]
        Cx[vel, m:] = Cy[vel]
        Cx[acc, :m] = -Cy[acc] * kq
        Cx[acc, m:] = -Cy[acc] * cq
        Dp = D.copy()
        Dp[acc] += Cy[acc] @ Bq
        Dn = np.zeros((len(kind), nn))
        Dn[acc] = -Cy[acc] @ Gq.T
        coef = foh.modal_coefficients(kq, cq, h)
        coefN = coef
        if nn:
            stiff = np.sqrt(kq) * dt > foh.TRAPEZOID_ABOVE
            coefN = foh.modal_coefficients(kq, cq, dt, stiff)
        args = dict(
            common,
            coef=coef,
            coefN=coefN,
            Ba=Bq,
            Bb=np.zeros((0, B.shape[1])),
            Gx=np.hstack([Gq, np.zeros_like(Gq)]),
            Ga=np.ascontiguousarray(Gq.T),
            Gb=np.zeros((0, nn)),
            Cx=Cx,
            Dp=Dp,
            Dn=Dn,
        )
        return KernelArgs("modal", _compact_nonlinear(args), "exact")
    return _complex_args(w, phi, C, B, S, kind, D, G, common, h, dt, max_mode_hz)


def _complex_args(w, phi, C, B, S, kind, D, G, common, h, dt, max_mode_hz):
    """Non-classical damping: the complex modes of q̈ + Φᵀ C Φ q̇ + Ω² q = Φᵀ (B p − Gᵀ φ)
    in the undamped modal coordinates q, as real 2×2 blocks.

    The modes fall into groups that the damping couples (connected components of
    |c_ij| > DAMPING_COUPLING_TOL·√(c_ii c_jj), c = Φᵀ C Φ, above round-off: e.g. axial,
    lateral and torsional groups of a symmetric machine); each group of two or more modes is
    diagonalised on its own (eig of its first-order matrix, 2 n_g states), and a mode the
    damping does not couple to any other is a classical mode (q, q̇) block.
    """
    n = w.size
    nn = G.shape[0]
    keep = np.ones(n, bool)
    if max_mode_hz is not None:
        keep = w / (2 * np.pi) <= max_mode_hz
    ph = phi[:, keep]
    wk = w[keep]
    Cq = ph.T @ C @ ph
    Bq, Gq = ph.T @ B, G @ ph  # modal loads (m, n_loads), gauges (n_nl, m)
    Sq = S @ ph
    d = np.abs(np.diag(Cq))
    ref = max(float(np.max(d, initial=0.0)), 1e-300)
    link = DAMPING_COUPLING_TOL * np.sqrt(np.outer(d, d)) + 1e-14 * ref
    groups = _coupled_groups(np.abs(Cq) > link)
    single = np.array([g[0] for g in groups if g.size == 1], dtype=np.int64)
    lam, Vu, Vv, Bs, Gs = [], [], [], [], []
    for g in groups:
        if g.size == 1:
            continue
        ng = g.size
        A = np.zeros((2 * ng, 2 * ng))
        A[:ng, ng:] = np.eye(ng)
        A[ng:, :ng] = -np.diag(wk[g] ** 2)
        A[ng:, ng:] = -Cq[np.ix_(g, g)]
        lam_g, V = np.linalg.eig(A)
        try:
            Vinv = np.linalg.inv(V)
        except np.linalg.LinAlgError:
            return None
        if np.linalg.norm(V, 1) * np.linalg.norm(Vinv, 1) > MAX_EIGVEC_COND:
            return None
        lam.append(lam_g)
        Vu.append(ph[:, g] @ V[:ng])  # physical displacement part of each eigenvector
        Vv.append(ph[:, g] @ V[ng:])
        Bs.append(Vinv[:, ng:] @ Bq[g])
        Gs.append(Vinv[:, ng:] @ Gq[:, g].T)
    ncx = sum(x.size for x in lam)
    lam = np.concatenate(lam) if lam else np.zeros(0, complex)
    Vu = np.hstack(Vu) if Vu else np.zeros((S.shape[1], 0), complex)
    Vv = np.hstack(Vv) if Vv else np.zeros((S.shape[1], 0), complex)
    Bs = np.vstack(Bs) if Bs else np.zeros((0, B.shape[1]), complex)
    Gs = np.vstack(Gs) if Gs else np.zeros((0, nn), complex)
    scale = np.maximum(np.abs(lam), 1e-300)
    cplx = lam.imag > 1e-9 * scale
    real = np.abs(lam.imag) <= 1e-9 * scale
    if 2 * int(cplx.sum()) + int(real.sum()) != ncx:
        return None
    psi_u, psi_v = S @ Vu, S @ Vv
    gu = G @ Vu
    acc, vel, dis = kind == 0, kind == 1, kind == 2

    def out_coef(idx):  # output coefficient of each kept eigenvalue (n_out, k)
        c = np.zeros((len(kind), idx.size), dtype=complex)
        c[dis] = psi_u[dis][:, idx]
        c[vel] = psi_v[vel][:, idx]
        c[acc] = psi_v[acc][:, idx] * lam[idx]
        return c

    ic = np.flatnonzero(cplx)
    ir = np.flatnonzero(real)
    ir = ir[np.argsort(lam[ir].real)]
    if ir.size % 2:
        ir = np.append(ir, -1)  # pad: an idle state
    ra, rb = ir[0::2], ir[1::2]
    mc, mr, ms = ic.size, ra.size, single.size
    m = mc + mr + ms
    lam_a, lam_b = lam[ra].real, np.where(rb >= 0, lam[rb].real, 0.0)
    kq, cq = wk[single] ** 2, np.diag(Cq)[single].copy()

    def coefficients(step, trapezoid):
        coef = np.zeros((12, m))
        big = foh.TRAPEZOID_ABOVE / step
        tr = (lambda x: np.abs(x) > big) if trapezoid else (lambda x: None)
        coef[:, :mc] = foh.complex_coefficients(lam[ic], step, tr(lam[ic]))
        coef[:, mc : mc + mr] = foh.real_pair_coefficients(
            lam_a, lam_b, step, (tr(lam_a), tr(lam_b))
        )
        coef[:, mc + mr :] = foh.modal_coefficients(kq, cq, step, tr(np.sqrt(kq)))
        return coef

    coef = coefficients(h, False)
    coefN = coefficients(dt, True) if nn else coef

    def rows(Z, idx):  # rows of Z at idx, zero where idx == -1
        out = np.zeros((idx.size,) + Z.shape[1:], dtype=Z.dtype)
        out[idx >= 0] = Z[idx[idx >= 0]]
        return out

    zl, zn = np.zeros((ms, B.shape[1])), np.zeros((ms, nn))
    Ba = np.vstack([Bs[ic].real, rows(Bs, ra).real, Bq[single]])
    Bb = np.vstack([Bs[ic].imag, rows(Bs, rb).real, zl])
    Ga = np.vstack([Gs[ic].real, rows(Gs, ra).real, Gq[:, single].T])
    Gb = np.vstack([Gs[ic].imag, rows(Gs, rb).real, zn])
    cc, ca, cb = out_coef(ic), out_coef(ra), out_coef(rb)
    ca[:, ra < 0] = 0.0
    cb[:, rb < 0] = 0.0
    Cs = Sq[:, single]  # classical blocks (q, q̇)
    s0 = np.zeros((len(kind), ms))
    s1 = np.zeros((len(kind), ms))
    s0[dis], s1[vel] = Cs[dis], Cs[vel]
    s0[acc], s1[acc] = -Cs[acc] * kq, -Cs[acc] * cq
    Cx = np.hstack([2 * cc.real, ca.real, s0, -2 * cc.imag, cb.real, s1])
    gc = gu[:, ic]
    ga, gb = rows(gu.T, ra).T, rows(gu.T, rb).T
    g0 = Gq[:, single]
    Gx = np.hstack([2 * gc.real, ga.real, g0, -2 * gc.imag, gb.real, np.zeros_like(g0)])
    Dp = D.copy()
    Dp[acc] += Sq[acc] @ Bq  # the kept modes' share of M⁻¹ B (all of it without a cut)
    Dn = np.zeros((len(kind), nn))
    Dn[acc] = -Sq[acc] @ Gq.T
    args = dict(
        common,
        coef=coef,
        coefN=coefN,
        Ba=np.ascontiguousarray(Ba),
        Bb=np.ascontiguousarray(Bb),
        Gx=np.ascontiguousarray(Gx),
        Ga=np.ascontiguousarray(Ga),
        Gb=np.ascontiguousarray(Gb),
        Cx=np.ascontiguousarray(Cx),
        Dp=Dp,
        Dn=Dn,
    )
    return KernelArgs("dense", _compact_nonlinear(args), "exact")


def _coupled_groups(adjacent: np.ndarray) -> list[np.ndarray]:
    """The connected components (index arrays, ascending, in the order of their first
    index) of a symmetric boolean matrix, by breadth-first search."""
    n = adjacent.shape[0]
    label = np.full(n, -1)
    groups = []
    for seed in range(n):
        if label[seed] >= 0:
            continue
        label[seed] = len(groups)
        frontier = np.array([seed])
        while frontier.size:
            frontier = np.flatnonzero(adjacent[frontier].any(axis=0) & (label < 0))
            label[frontier] = len(groups)
        groups.append(np.flatnonzero(label == len(groups)))
    return groups


def _compact_nonlinear(args: dict) -> dict:
    """Keep in the nonlinear springs' recurrence only the blocks a spring acts on and sees
    (the others' correction states stay exactly zero: e.g. the axial modes of a main drive,
    decoupled from the gear meshes by symmetry): ``nl_idx`` and the compact coefN, Gx, Ga,
    Gb."""
    m = args["coef"].shape[1]
    Gx, Ga, Gb = args["Gx"], args["Ga"], args["Gb"]
    nn = Gx.shape[0]
    if nn == 0:
        keep = np.zeros(0, dtype=np.int64)
    else:
        seen = np.max(np.abs(Gx[:, :m]) + np.abs(Gx[:, m:]), axis=0)
        acts = np.max(np.abs(Ga), axis=1)
        if Gb.shape[0]:
            acts = acts + np.max(np.abs(Gb), axis=1)
        c = seen * acts
        keep = np.flatnonzero(c > NL_COUPLING_TOL * max(float(c.max(initial=0.0)), 1e-300))
    args["nl_idx"] = keep.astype(np.int64)
    args["coefN"] = np.ascontiguousarray(args["coefN"][:, keep])
    args["Gx"] = np.ascontiguousarray(np.hstack([Gx[:, keep], Gx[:, m + keep]]))
    args["Ga"] = np.ascontiguousarray(Ga[keep])
    args["Gb"] = np.ascontiguousarray(Gb[keep]) if Gb.shape[0] else Gb
    return args


def pad_blocks(prepared: list[KernelArgs]) -> None:
    """Give every set of an exact batch the same number of blocks and of nonlinear blocks
    (``max_mode_hz``, real eigenvalues or the coupling may give different counts). A padded
    block has zero coefficients, forces, outputs and gauges, so it stays at rest."""
    n = max(a.args["coef"].shape[1] for a in prepared)
    nn = max(a.args["nl_idx"].size for a in prepared)
    for a in prepared:
        g = a.args
        m = g["coef"].shape[1]
        extra = n - m
        if extra:
            g["coef"] = np.hstack([g["coef"], np.zeros((12, extra))])
            g["Ba"] = np.vstack([g["Ba"], np.zeros((extra, g["Ba"].shape[1]))])
            if g["Bb"].shape[0]:
                g["Bb"] = np.vstack([g["Bb"], np.zeros((extra, g["Bb"].shape[1]))])
            z = np.zeros((g["Cx"].shape[0], extra))
            g["Cx"] = np.hstack([g["Cx"][:, :m], z, g["Cx"][:, m:], z])
        k = g["nl_idx"].size
        extra = nn - k
        if extra:
            g["nl_idx"] = np.concatenate([g["nl_idx"], np.zeros(extra, dtype=np.int64)])
            g["coefN"] = np.hstack([g["coefN"], np.zeros((12, extra))])
            g["Ga"] = np.vstack([g["Ga"], np.zeros((extra, g["Ga"].shape[1]))])
            if g["Gb"].shape[0]:
                g["Gb"] = np.vstack([g["Gb"], np.zeros((extra, g["Gb"].shape[1]))])
            z = np.zeros((g["Gx"].shape[0], extra))
            g["Gx"] = np.hstack([g["Gx"][:, :k], z, g["Gx"][:, k:], z])
