"""Every numba kernel against its plain numpy twin, on random linear and nonlinear models."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.kernels import newmark as nk
from tbmcal.kernels import newmark_ref as ref

NT, N, NL, NOUT, NN = 400, 7, 3, 5, 3
DT, BETA, GAMMA, T0 = 2e-3, 0.25, 0.5, 0.1


def _random_physical(seed, nonlinear, classical):
    """Random lumped M, SPD K, C; loads, outputs and nonlinear springs of realistic size."""
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.5, 3.0, N)
    A = rng.normal(size=(N, N))
    K = 4e3 * (A @ A.T / N + np.eye(N))
    M = np.diag(m)
    C = 0.3 * M + 2e-4 * K
    if not classical:
        g = rng.normal(size=N)
        C = C + 20.0 * np.outer(g, g)
    B = rng.normal(size=(N, NL))
    t = T0 + DT * np.arange(NT)
    p = np.ascontiguousarray(np.stack([30 * np.sin(2 * np.pi * f * t) for f in (2.0, 5.5, 9.0)], 1))
    S = rng.normal(size=(NOUT, N))
    kind = np.array([0, 1, 2, 0, 2], dtype=np.int64)
    D = rng.normal(size=(NOUT, NL))
    nn = NN if nonlinear else 0
    G = rng.normal(size=(nn, N))
    nl = dict(
        nl_k=rng.uniform(1e3, 3e3, nn),
        nl_eps=rng.uniform(0.0, 0.4, nn),
        nl_omega=rng.uniform(20.0, 90.0, nn),
        nl_phase=rng.uniform(0, 2 * np.pi, nn),
        nl_b=np.array([2e-3, 0.0, 5e-3])[:nn],
        nl_err=np.ascontiguousarray(1e-3 * np.sin(np.outer(t, rng.uniform(10, 40, nn)))),
    )
    return M, C, K, B, p, S, kind, D, G, nl


def modal_args(seed, nonlinear):
    M, C, K, B, p, S, kind, D, G, nl = _random_physical(seed, nonlinear, classical=True)
    m = np.diag(M)
    s = 1 / np.sqrt(m)
    w2, v = np.linalg.eigh(K * np.outer(s, s))
    phi = v * s[:, None]
    cq = np.diag(phi.T @ C @ phi).copy()
    return dict(kq=w2, cq=cq, Bq=phi.T @ B, p=p, Cy=S @ phi, kind=kind, Dy=D, Gq=G @ phi, **nl)


def dense_args(seed, nonlinear):
    M, C, K, B, p, S, kind, D, G, nl = _random_physical(seed, nonlinear, classical=False)
    Si = np.linalg.inv(M + GAMMA * DT * C + BETA * DT**2 * K)
    m = np.diag(M)
    W = Si @ G.T
    return dict(SK=Si @ K, SC=Si @ C, SB=Si @ B, MB=B / m[:, None], MG=G.T / m[:, None], p=p,
                Cy=S, kind=kind, Dy=D, G=G, W=W, H=BETA * DT**2 * G @ W, **nl)  # fmt: skip


def _close(a, b, rtol=1e-10):
    scale = np.max(np.abs(b), axis=0, keepdims=True)
    assert np.all(scale > 0)
    assert np.max(np.abs(a - b) / scale) < rtol


@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_newmark_modal_matches_numpy_twin(seed, nonlinear):
    args = modal_args(seed, nonlinear)
    y1, y2 = np.zeros((NT, NOUT)), np.zeros((NT, NOUT))
    st1 = nk.newmark_modal(*args.values(), T0, DT, BETA, GAMMA, y1)
    st2 = ref.newmark_modal_numpy(*args.values(), T0, DT, BETA, GAMMA, y2)
    assert tuple(st1) == tuple(st2) == (nk.OK, NT)
    _close(y1, y2)


@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize("seed", [4, 5, 6])
def test_newmark_dense_matches_numpy_twin(seed, nonlinear):
    args = dense_args(seed, nonlinear)
    y1, y2 = np.zeros((NT, NOUT)), np.zeros((NT, NOUT))
    st1 = nk.newmark_dense(*args.values(), T0, DT, BETA, GAMMA, y1)
    st2 = ref.newmark_dense_numpy(*args.values(), T0, DT, BETA, GAMMA, y2)
    assert tuple(st1) == tuple(st2) == (nk.OK, NT)
    _close(y1, y2)


def test_modal_and_dense_kernels_agree_on_the_same_physics():
    """The modal kernel and the dense kernel integrate the same classical model identically."""
    M, C, K, B, p, S, kind, D, G, nl = _random_physical(8, True, classical=True)
    m = np.diag(M)
    s = 1 / np.sqrt(m)
    w2, v = np.linalg.eigh(K * np.outer(s, s))
    phi = v * s[:, None]
    y1, y2 = np.zeros((NT, NOUT)), np.zeros((NT, NOUT))
    nk.newmark_modal(w2, np.diag(phi.T @ C @ phi).copy(), phi.T @ B, p, S @ phi, kind, D, G @ phi,
                     *nl.values(), T0, DT, BETA, GAMMA, y1)  # fmt: skip
    Si = np.linalg.inv(M + GAMMA * DT * C + BETA * DT**2 * K)
    W = Si @ G.T
    nk.newmark_dense(Si @ K, Si @ C, Si @ B, B / m[:, None], G.T / m[:, None], p, S, kind, D, G,
                     W, BETA * DT**2 * G @ W, *nl.values(), T0, DT, BETA, GAMMA, y2)  # fmt: skip
    _close(y1, y2, rtol=1e-8)


def _stack(sets, shared=("p", "kind", "nl_err")):
    out = {}
    for k in sets[0]:
        out[k] = sets[0][k] if k in shared else np.ascontiguousarray(np.stack([s[k] for s in sets]))
    return out


@pytest.mark.parametrize("nonlinear", [False, True])
def test_newmark_modal_batch_matches_twin_and_single_runs(nonlinear):
    sets = [modal_args(s, nonlinear) for s in (11, 11, 11)]
    for i, s in enumerate(sets):  # same structure, different values
        s["kq"] = s["kq"] * (1 + 0.1 * i)
        s["nl_k"] = s["nl_k"] * (1 + 0.2 * i)
    args = _stack(sets)
    y1, y2 = np.zeros((3, NT, NOUT)), np.zeros((3, NT, NOUT))
    st1, st2 = np.zeros((3, 2), np.int64), np.zeros((3, 2), np.int64)
    nk.newmark_modal_batch(*args.values(), T0, DT, BETA, GAMMA, y1, st1)
    ref.newmark_modal_batch_numpy(*args.values(), T0, DT, BETA, GAMMA, y2, st2)
    np.testing.assert_array_equal(st1, st2)
    assert np.all(st1[:, 0] == nk.OK)
    for i, s in enumerate(sets):
        _close(y1[i], y2[i])
        y = np.zeros((NT, NOUT))
        nk.newmark_modal(*s.values(), T0, DT, BETA, GAMMA, y)
        np.testing.assert_array_equal(y, y1[i])
    assert not np.allclose(y1[0], y1[2])


@pytest.mark.parametrize("nonlinear", [False, True])
def test_newmark_dense_batch_matches_twin_and_single_runs(nonlinear):
    sets = [dense_args(s, nonlinear) for s in (12, 13)]
    for k in ("p", "kind", "nl_err"):
        sets[1][k] = sets[0][k]
    args = _stack(sets)
    y1, y2 = np.zeros((2, NT, NOUT)), np.zeros((2, NT, NOUT))
    st1, st2 = np.zeros((2, 2), np.int64), np.zeros((2, 2), np.int64)
    nk.newmark_dense_batch(*args.values(), T0, DT, BETA, GAMMA, y1, st1)
    ref.newmark_dense_batch_numpy(*args.values(), T0, DT, BETA, GAMMA, y2, st2)
    np.testing.assert_array_equal(st1, st2)
    assert np.all(st1[:, 0] == nk.OK)
    for i, s in enumerate(sets):
        _close(y1[i], y2[i])
        y = np.zeros((NT, NOUT))
        nk.newmark_dense(*s.values(), T0, DT, BETA, GAMMA, y)
        np.testing.assert_array_equal(y, y1[i])


def test_kernels_and_twins_report_divergence_at_the_same_step():
    args = modal_args(21, False)
    args["kq"] = args["kq"] * 0 + (3.0 / DT) ** 2  # omega*dt = 3 > 2 for central difference
    y1, y2 = np.zeros((NT, NOUT)), np.zeros((NT, NOUT))
    st1 = nk.newmark_modal(*args.values(), T0, DT, 0.0, GAMMA, y1)
    st2 = ref.newmark_modal_numpy(*args.values(), T0, DT, 0.0, GAMMA, y2)
    assert st1[0] == st2[0] == nk.DIVERGED
    assert st1[1] == st2[1] < NT


def test_phi_and_newton_match_twin():
    rng = np.random.default_rng(5)
    n = 4
    d = rng.normal(scale=3e-3, size=n)
    k, eps = rng.uniform(1, 2, n), rng.uniform(0, 0.5, n)
    om, ph, b, e = rng.uniform(1, 9, n), rng.uniform(0, 6, n), np.full(n, 1e-3), rng.normal(size=n)
    f, s = np.zeros(n), np.zeros(n)
    nk._phi(d, 0.3, k, eps, om, ph, b, e * 1e-4, f, s)
    f2, s2 = ref.phi_numpy(d, 0.3, k, eps, om, ph, b, e * 1e-4)
    np.testing.assert_allclose(f, f2, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(s, s2, rtol=1e-14, atol=1e-18)
    H = 0.3 * np.eye(n) + 0.05 * rng.normal(size=(n, n))
    d_lin = rng.normal(scale=3e-3, size=n)
    x = np.zeros(n)
    ok = nk._nonlinear_solve(x, d_lin, H, 0.3, k, eps, om, ph, b, e * 1e-4, f, s,
                             np.zeros((n, n + 3)))  # fmt: skip
    x2, f3, ok2 = ref.nonlinear_solve_numpy(np.zeros(n), d_lin, H, 0.3, k, eps, om, ph, b, e * 1e-4)
    assert ok and ok2
    np.testing.assert_allclose(x, x2, rtol=1e-12, atol=1e-16)
    # the solution satisfies d + H φ(d) = d_lin
    np.testing.assert_allclose(x + H @ f3, d_lin, rtol=0, atol=1e-13)


def _linear_args(seed):
    a = modal_args(seed, nonlinear=False)
    return [a[k] for k in ("kq", "cq", "Bq", "p", "Cy", "kind", "Dy")]


@pytest.mark.parametrize("seed", [7, 8])
def test_newmark_modal_linear_matches_twin_and_general_kernel(seed):
    """The decoupled linear kernel equals its twin and the general modal kernel."""
    args = _linear_args(seed)
    y1, y2, y3 = (np.zeros((NT, NOUT)) for _ in range(3))
    st1 = nk.newmark_modal_linear(*args, DT, BETA, GAMMA, y1)
    st2 = ref.newmark_modal_linear_numpy(*args, DT, BETA, GAMMA, y2)
    assert tuple(st1) == tuple(st2) == (nk.OK, NT)
    _close(y1, y2)
    full = modal_args(seed, nonlinear=False)
    nk.newmark_modal(*full.values(), T0, DT, BETA, GAMMA, y3)
    _close(y1, y3)


def test_newmark_modal_linear_batch_matches_twin_and_divergence():
    sets = [_linear_args(s) for s in (9, 10, 11)]
    sets[1][0] = -np.abs(sets[1][0]) * 50  # negative stiffness: exponential growth
    stacked = [np.ascontiguousarray(np.stack([s[i] for s in sets])) for i in (0, 1, 2, 4, 6)]
    kq, cq, Bq, Cy, Dy = stacked
    p, kind = sets[0][3], sets[0][5]
    y1, y2 = np.zeros((3, NT, NOUT)), np.zeros((3, NT, NOUT))
    s1, s2 = np.zeros((3, 2), dtype=np.int64), np.zeros((3, 2), dtype=np.int64)
    with np.errstate(over="ignore", invalid="ignore"):  # set 1 is meant to blow up
        nk.newmark_modal_linear_batch(kq, cq, Bq, p, Cy, kind, Dy, DT, BETA, GAMMA, y1, s1)
        ref.newmark_modal_linear_batch_numpy(kq, cq, Bq, p, Cy, kind, Dy, DT, BETA, GAMMA, y2, s2)
    assert s1.tolist() == s2.tolist()
    assert s1[0].tolist() == s1[2].tolist() == [nk.OK, NT]
    assert s1[1, 0] == nk.DIVERGED and 0 < s1[1, 1] < NT
    _close(y1[0], y2[0])
    _close(y1[2], y2[2])
