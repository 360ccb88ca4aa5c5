"""Measured modes from logged signals: subspace identification of frequencies, damping, shapes.

Two methods, both a state-space realisation ``x[k+1] = A x[k] (+ B u[k])``, ``y[k] = C x[k]
(+ D u[k])`` of the (decimated) outputs, solved for every even model order up to ``max_order``:

- ``ssi-cov`` (output-only): covariance-driven stochastic subspace identification. The block
  Hankel matrix of output correlations ``R_i = E[y[k+i] y[k]ᵀ]``, i = 1 … 2s-1, factors as
  observability × controllability; its SVD gives the extended observability matrix Γ and A from
  Γ's shift structure (Peeters & De Roeck, "Reference-based stochastic subspace identification
  for output-only modal analysis", MSSP 13(6), 1999; Van Overschee & De Moor, "Subspace
  Identification for Linear Systems", 1996).
- ``po-moesp`` (input-output, measured force or base acceleration): past-outputs MOESP. The LQ
  factorisation of the stacked block Hankel matrices [U_f; U_p; Y_p; Y_f] projects the future
  outputs off the future inputs with past inputs and outputs as instruments (which removes the
  bias of output noise); the SVD of that block gives Γ (Verhaegen, "Identification of the
  deterministic part of MIMO state space models given in innovations form from input-output
  data", Automatica 30(1), 1994; Katayama, "Subspace Methods for System Identification", 2005,
  §9.5). The LQ is computed as the Cholesky factor of the Gram matrix (same L for full-rank data,
  much cheaper for long records); channels are scaled to unit RMS first.

Poles λ of A give s = ln(λ)·fs, f = |s|/2π, ζ = -Re(s)/|s|; shapes are C ψ (ψ the eigenvectors).
A pole is *stable* at order n when order n-2 has one within 1 % in frequency, 10 % in damping
(absolute 0.005 for very light damping) and MAC ≥ 0.95. Stable poles in [fmin, fmax] with
0 < ζ < 0.2 are grouped by frequency (1 % around the group's median); a group is one mode:
median frequency and damping, shape of its member nearest the median frequency. The quality is
(share of the upper half of the model orders where the mode is stable) × (median MPC, the modal
phase collinearity |Σφ²|²/(Σ|φ|²)², 1 for a real mode) and lies in [0, 1]; modes below
``min_quality`` are dropped, and of two within 1 % the better one is kept.

Complex shapes become real by the rotation that maximises the real part (the principal axis of
the components in the complex plane: θ = ½·arg Σφ_j²), then scaled to max |value| = 1, with
the largest component positive.

Cost: the signals are low-pass filtered and decimated (zero-phase FIR, scipy.signal.decimate)
by the largest integer factor that keeps ``fmax`` below 0.4 × the new rate, and at most
``MAX_SAMPLES`` samples (the first ones) are used. The Hankel depth s covers half a period of the
lowest frequency of interest (``fmin``, at least fs/200) and at least ``max_order`` + one block
of rows, capped by ``MAX_ROWS`` matrix rows. Everything is deterministic (no random numbers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal
from scipy.linalg import blas

from ..exceptions import DataError

MAX_SAMPLES = 200_000  # after decimation
MAX_ROWS = 360  # rows of the block Hankel matrix (s × n_outputs; IO: 2s × (n_in + n_out))
MAX_ZETA = 0.2
STAB_FREQ, STAB_ZETA, STAB_MAC = 0.01, 0.10, 0.95
CLUSTER_TOL = 0.01
DUP_FREQ, DUP_MAC = 0.05, 0.9


@dataclass(frozen=True)
class MeasuredModes:
    """Modes identified from measured signals (``m`` modes at ``n_sensors`` sensors)."""

    sensors: tuple[str, ...]
    frequency_hz: np.ndarray  # (m,) ascending
    damping_ratio: np.ndarray  # (m,)
    shapes: np.ndarray  # (m, n_sensors) real, max |value| = 1, largest component positive
    quality: np.ndarray  # (m,) in [0, 1]
    method: str  # "ssi-cov" or "po-moesp"

    def __len__(self) -> int:
        return int(self.frequency_hz.size)

    def table(self) -> list[dict]:
        """One dict per mode: index (1-based), frequency_hz, damping_ratio, shape, quality."""
        return [
            {
                "index": j + 1,
                "frequency_hz": float(self.frequency_hz[j]),
                "damping_ratio": float(self.damping_ratio[j]),
                "shape": {s: float(v) for s, v in zip(self.sensors, self.shapes[j], strict=True)},
                "quality": float(self.quality[j]),
            }
            for j in range(len(self))
        ]


def identify_modes(
    outputs: np.ndarray,
    fs: float,
    *,
    sensors: Sequence[str],
    inputs: np.ndarray | None = None,
    fmin: float = 0.0,
    fmax: float | None = None,
    max_order: int | None = None,
    min_quality: float = 0.6,
) -> MeasuredModes:
    """Identify the modes in ``outputs`` (n_sensors, n) sampled at ``fs`` Hz.

    inputs: measured excitation (n_inputs, n) on the same time base, or None for output-only.
    fmin/fmax: the band (Hz) of modes to report (default fmax 0.8 × Nyquist). max_order: the
    largest state dimension tried (default: 2 × (n_sensors … ) enough for ~15 modes, see code).
    """
    y = np.atleast_2d(np.asarray(outputs, dtype=float))
    sensors = tuple(str(s) for s in sensors)
    if y.shape[0] != len(sensors):
        raise DataError(f"{y.shape[0]} output rows for {len(sensors)} sensors", key="sensors")
    fs = float(fs)
    if not fs > 0:
        raise DataError(f"sampling rate must be positive, got {fs}", key="fs")
    nyq = 0.5 * fs
    fmax = 0.8 * nyq if fmax is None else float(fmax)
    fmin = float(fmin)
    if not 0 <= fmin < fmax:
        raise DataError(f"the band needs 0 <= fmin < fmax, got {fmin:g} .. {fmax:g} Hz", key="fmin")
    fmax = min(fmax, 0.999 * nyq)
    u = None
    if inputs is not None and np.size(inputs):
        u = np.atleast_2d(np.asarray(inputs, dtype=float))
        if u.shape[1] != y.shape[1]:
            raise DataError(
                f"inputs have {u.shape[1]} samples, outputs {y.shape[1]}", key="excitation"
            )
    if not (np.all(np.isfinite(y)) and (u is None or np.all(np.isfinite(u)))):
        raise DataError("signals contain NaN or inf", key="sensors")

    # decimate (zero-phase FIR) while fmax stays below 0.4 × the new rate
    q = max(1, int(np.floor(fs / (2.5 * fmax))))
    if q > 1:
        y = _decimate(y, q)
        u = None if u is None else _decimate(u, q)
    fsd = fs / q
    y, u = y[:, :MAX_SAMPLES], None if u is None else u[:, :MAX_SAMPLES]
    y = y - y.mean(axis=1, keepdims=True)
    ys = _rms(y)
    y = y / ys[:, None]
    if u is not None:
        u = u - u.mean(axis=1, keepdims=True)
        u = u / _rms(u)[:, None]

    p, n = y.shape
    max_order = int(max_order) if max_order else int(min(80, max(30, 8 * p)))
    max_order += max_order % 2
    f_ref = max(fmin, fsd / 200.0)
    s = max(int(np.ceil(fsd / (2.0 * f_ref))), int(np.ceil(max_order / p)) + 2)
    width = p if u is None else 2 * (p + u.shape[0])  # matrix rows per block row
    s = max(2, min(s, max(MAX_ROWS // width, int(np.ceil(max_order / p)) + 2)))
    if n < 4 * s + 10:
        raise DataError(
            f"{n} samples (after decimation by {q}) are too few for a Hankel depth of {s}",
            key="measurement.segment",
        )
    if u is None:
        U, S = _ssi_cov(y, s)
        method = "ssi-cov"
    else:
        U, S = _po_moesp(u, y, s)
        method = "po-moesp"
    max_order = min(max_order, U.shape[1] - p, S.size)
    orders = list(range(2, max_order + 1, 2))
    poles = [_poles(U, S, p, nn, fsd) for nn in orders]
    modes = _select(poles, orders, fmin, fmax, min_quality)
    if not modes:
        empty = np.zeros(0)
        return MeasuredModes(sensors, empty, empty, np.zeros((0, p)), empty, method)
    f, z, phi, qual = (np.array(v) for v in zip(*modes, strict=True))
    shapes = np.array([_real_shape(ph * ys) for ph in phi])
    return MeasuredModes(sensors, f, z, shapes, np.clip(qual, 0.0, 1.0), method)


# -- realisations --------------------------------------------------------------------------------
def _rms(x: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.mean(x**2, axis=1))
    if np.any(r == 0):
        raise DataError("a signal is constant (zero after removing its mean)", key="sensors")
    return r


def _decimate(x: np.ndarray, q: int) -> np.ndarray:
    # one FIR stage (order 20·q, Hamming window), centred: no phase shift
    return signal.decimate(x, q, ftype="fir", axis=1, zero_phase=True)


def _hankel(x: np.ndarray, start: int, rows: int, cols: int) -> np.ndarray:
    """Block Hankel matrix: block row i holds x[:, start + i : start + i + cols]."""
    return np.vstack([x[:, start + i : start + i + cols] for i in range(rows)])


def _ssi_cov(y: np.ndarray, s: int) -> tuple[np.ndarray, np.ndarray]:
    p, n = y.shape
    nfft = int(2 ** np.ceil(np.log2(2 * n)))
    Y = np.fft.rfft(y, nfft, axis=1)
    lags = 2 * s
    R = np.empty((lags, p, p))  # R[k][i, j] = Σ y_i[t + k] y_j[t] / (n - k)
    for i in range(p):
        r = np.fft.irfft(Y[i][None, :] * np.conj(Y), nfft, axis=1)[:, :lags]  # (p_j, lags)
        R[:, i, :] = r.T
    R /= (n - np.arange(lags))[:, None, None]
    H = np.empty((s * p, s * p))
    for i in range(s):
        for j in range(s):
            H[i * p : (i + 1) * p, j * p : (j + 1) * p] = R[i + j + 1]
    U, S, _ = linalg.svd(H, full_matrices=False)
    return U, S


def _po_moesp(u: np.ndarray, y: np.ndarray, s: int) -> tuple[np.ndarray, np.ndarray]:
    m, p = u.shape[0], y.shape[0]
    cols = y.shape[1] - 2 * s + 1
    z = np.vstack([u, y])
    rows = 2 * s * (m + p)
    G = np.zeros((rows, rows), order="F")
    for c0 in range(0, cols, 4096):  # the Gram matrix of [U_f; U_p; Y_p; Y_f], by columns
        c = min(4096, cols - c0)
        M = np.vstack(
            [
                _hankel(z[:m], c0 + s, s, c),  # U_f
                _hankel(z[:m], c0, s, c),  # U_p
                _hankel(z[m:], c0, s, c),  # Y_p
                _hankel(z[m:], c0 + s, s, c),  # Y_f
            ]
        )
        G = blas.dsyrk(1.0, M, beta=1.0, c=G, lower=1, overwrite_c=1)
    G = np.tril(G) + np.tril(G, -1).T
    G /= cols
    G[np.diag_indices_from(G)] += 1e-10 * np.trace(G) / rows
    L = linalg.cholesky(G, lower=True)
    a, b = s * m, s * (2 * m + p)
    U, S, _ = linalg.svd(np.ascontiguousarray(L[b:, a:b]), full_matrices=False)
    return U, S


def _poles(U: np.ndarray, S: np.ndarray, p: int, order: int, fs: float) -> dict:
    G = U[:, :order] * np.sqrt(S[:order])
    A = linalg.lstsq(G[:-p], G[p:])[0]
    C = G[:p]
    lam, psi = linalg.eig(A)
    keep = lam.imag > 1e-12
    lam, psi = lam[keep], psi[:, keep]
    sc = np.log(lam) * fs
    f = np.abs(sc) / (2 * np.pi)
    z = -sc.real / np.abs(sc)
    phi = (C @ psi).T  # (poles, p)
    phi = phi / np.maximum(np.linalg.norm(phi, axis=1, keepdims=True), 1e-300)
    mpc = (
        np.abs(np.sum(phi**2, axis=1)) ** 2
        / np.maximum(np.sum(np.abs(phi) ** 2, axis=1), 1e-300) ** 2
    )
    return {"f": f, "z": z, "phi": phi, "mpc": mpc}


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC of each row of a with each row of b (complex rows, unit norm not required)."""
    num = np.abs(a @ b.conj().T) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=1), np.sum(np.abs(b) ** 2, axis=1))
    return num / np.maximum(den, 1e-300)


def _select(poles: list[dict], orders: list[int], fmin, fmax, min_quality) -> list[tuple]:
    # stable poles: a match at the previous order
    cand = []  # (f, z, order index, phi, mpc)
    for k in range(1, len(orders)):
        cur, prev = poles[k], poles[k - 1]
        ok = (cur["z"] > 0) & (cur["z"] < MAX_ZETA) & (cur["f"] >= fmin) & (cur["f"] <= fmax)
        if not np.any(ok) or prev["f"].size == 0:
            continue
        mac = _mac(cur["phi"], prev["phi"])
        for i in np.flatnonzero(ok):
            df = np.abs(prev["f"] - cur["f"][i]) / cur["f"][i]
            dz = np.abs(prev["z"] - cur["z"][i])
            zt = np.maximum(STAB_ZETA * cur["z"][i], 0.005)
            if np.any((df < STAB_FREQ) & (dz < zt) & (mac[i] >= STAB_MAC)):
                cand.append((cur["f"][i], cur["z"][i], k, cur["phi"][i], cur["mpc"][i]))
    if not cand:
        return []
    cand.sort(key=lambda c: c[0])
    groups: list[list[tuple]] = [[cand[0]]]
    for c in cand[1:]:
        med = float(np.median([g[0] for g in groups[-1]]))
        if c[0] <= med * (1 + CLUSTER_TOL):
            groups[-1].append(c)
        else:
            groups.append([c])
    upper = list(range(1, len(orders)))
    modes = []
    for g in groups:
        fmed = float(np.median([c[0] for c in g]))
        by_order: dict[int, tuple] = {}  # one pole per order: the nearest to the median
        for c in g:
            if c[2] not in by_order or abs(c[0] - fmed) < abs(by_order[c[2]][0] - fmed):
                by_order[c[2]] = c
        members = list(by_order.values())
        f = float(np.median([c[0] for c in members]))
        z = float(np.median([c[1] for c in members]))
        stab = sum(1 for k in upper if k in by_order) / max(len(upper), 1)
        mpc = float(np.median([c[4] for c in members]))
        quality = stab * mpc
        if quality < min_quality:
            continue
        best = max(members, key=lambda c: (-abs(c[0] - f), c[2]))
        modes.append((f, z, best[3], quality))
    # no duplicates: of two modes within DUP_FREQ whose shapes agree (MAC ≥ DUP_MAC), or within
    # the cluster tolerance whatever their shapes, keep the better (a noise pole beside a mode)
    out: list[tuple] = []
    for m in sorted(modes, key=lambda m: -m[3]):
        dup = any(
            abs(m[0] - o[0]) <= CLUSTER_TOL * o[0]
            or (
                abs(m[0] - o[0]) <= DUP_FREQ * o[0]
                and _mac(m[2][None], o[2][None])[0, 0] >= DUP_MAC
            )
            for o in out
        )
        if not dup:
            out.append(m)
    return sorted(out, key=lambda m: m[0])


def _real_shape(phi: np.ndarray) -> np.ndarray:
    """Real shape of a complex one: rotated to maximise the real part, max |value| = 1, the
    largest component positive."""
    theta = 0.5 * np.angle(np.sum(phi**2))
    r = np.real(phi * np.exp(-1j * theta))
    i = int(np.argmax(np.abs(r)))
    return r / r[i] if r[i] != 0 else r
