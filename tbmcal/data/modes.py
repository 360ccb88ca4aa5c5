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
``min_quality`` are dropped.

Hygiene (every rule says what it did, in ``MeasuredModes.forced`` or ``.warnings``):

- *Forced lines.* A pole at the dominant line of the excitation (a sine-driven table, a
  rotating machine) or at one of its harmonics that behaves as a line (near-zero damping, or a
  line of the excitation itself there, coherent with the outputs) is a forced line, not a mode;
  see :func:`forced_lines`. A measured excitation serves even an output-only identification.
- *Channels not aligned.* Sensors on separate clocks turn a mode's shape complex, its MPC and
  quality fall under the cut-off and modes vanish. The lags are estimated by cross-correlation
  below the first mode (as ``measurement.align`` does); where removing them finds more modes,
  the modes are identified with them removed and a warning names each lag and
  ``measurement.align`` (see :func:`_realigned`).
- *Close pairs.* Of two modes within 5 % whose shapes agree (MAC ≥ 0.9), or within 1 % whatever
  their shapes, the better is kept (a noise pole beside a mode, or two modes these sensors cannot
  tell apart) and a warning names both; two modes within 5 % with different shapes are both
  kept, and a warning names the pair.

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
from .signal import FilterSpec, estimate_lag

MAX_SAMPLES = 200_000  # after decimation
MAX_ROWS = 360  # rows of the block Hankel matrix (s × n_outputs; IO: 2s × (n_in + n_out))
MAX_ZETA = 0.2
STAB_FREQ, STAB_ZETA, STAB_MAC = 0.01, 0.10, 0.95
CLUSTER_TOL = 0.01
DUP_FREQ, DUP_MAC = 0.05, 0.9
ZETA_LINE = 0.002  # a forced line's damping: a sinusoid's correlation does not decay
#: over the local median of the spectrum: the dominant line (25 dB), a harmonic (20 dB)
DOMINANT_RATIO, LINE_RATIO = 10**2.5, 1e2
COHERENCE_MIN = 0.5
KURTOSIS_LINE = 2.0  # a sinusoid with in-band SNR ≥ ~4.5 (1.5 alone; Gaussian 3)
HARMONIC_TOL = 0.0025  # relative: a drive's harmonics wander by ~0.2 % from k × its line
#: the damping rule alone marks a pole on a harmonic forced only where a mode would lie as
#: near some harmonic by chance (2 × max(distance, 1/T) / f0) at most this often
COINCIDENCE = 0.1
LAG_PHASE_DEG, LAG_MIN_CORR = 20.0, 0.5


@dataclass(frozen=True)
class MeasuredModes:
    """Modes identified from measured signals (``m`` modes at ``n_sensors`` sensors)."""

    sensors: tuple[str, ...]
    frequency_hz: np.ndarray  # (m,) ascending
    damping_ratio: np.ndarray  # (m,)
    shapes: np.ndarray  # (m, n_sensors) real, max |value| = 1, largest component positive
    quality: np.ndarray  # (m,) in [0, 1]
    method: str  # "ssi-cov" or "po-moesp"
    #: forced lines (not modes): {"frequency_hz", "damping_ratio", "quality", "reason"}
    forced: tuple[dict, ...] = ()
    #: what the caller should hear: channels not aligned, close pairs of poles
    warnings: tuple[str, ...] = ()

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
    excitation: np.ndarray | None = None,
    fmin: float = 0.0,
    fmax: float | None = None,
    max_order: int | None = None,
    min_quality: float = 0.6,
) -> MeasuredModes:
    """Identify the modes in ``outputs`` (n_sensors, n) sampled at ``fs`` Hz.

    inputs: measured excitation (n_inputs, n) on the same time base, or None for output-only.
    excitation: a measured excitation that only serves to recognise forced lines and channel
    lags (an output-only identification of a log that records its table or force; default:
    ``inputs``). fmin/fmax: the band (Hz) of modes to report (default fmax 0.8 × Nyquist).
    max_order: the largest state dimension tried (default: 2 × (n_sensors … ) enough for ~15
    modes, see code).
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
    u = _samples(inputs, y.shape[1], "inputs")
    ref = _samples(excitation, y.shape[1], "excitation")
    ref = u if ref is None else ref
    if not all(x is None or np.all(np.isfinite(x)) for x in (y, u, ref)):
        raise DataError("signals contain NaN or inf", key="sensors")

    # decimate (zero-phase FIR) while fmax stays below 0.4 × the new rate
    q = max(1, int(np.floor(fs / (2.5 * fmax))))
    y, u, ref = (None if x is None else _decimate(x, q)[:, :MAX_SAMPLES] for x in (y, u, ref))
    assert y is not None
    fsd = fs / q
    band = (fmin, fmax)
    modes, forced, notes, cand = _identify(y, u, ref, fsd, band, max_order, min_quality, q)
    method = "ssi-cov" if u is None else "po-moesp"
    shifted = _realigned(y, u, ref, fsd, band, cand, sensors, min_quality)
    if shifted is not None:
        y_al, u_al, ref_al, note = shifted
        try:
            again = _identify(y_al, u_al, ref_al, fsd, band, max_order, min_quality, q)
        except DataError:  # (too short once cropped: the unaligned answer stands)
            again = ([],)
        if len(again[0]) > len(modes):  # the lags cost modes: keep the aligned identification
            modes, forced, notes = again[0], again[1], [note(len(modes), len(again[0])), *again[2]]
    if not modes:
        empty = np.zeros(0)
        return MeasuredModes(sensors, empty, empty, np.zeros((0, len(sensors))), empty, method,
                             tuple(forced), tuple(notes))  # fmt: skip
    f, z, shapes, qual = (np.array(v) for v in zip(*modes, strict=True))
    return MeasuredModes(sensors, f, z, shapes, np.clip(qual, 0.0, 1.0), method, tuple(forced),
                         tuple(notes))  # fmt: skip


def _samples(x: np.ndarray | None, n: int, key: str) -> np.ndarray | None:
    if x is None or not np.size(x):
        return None
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[1] != n:
        raise DataError(f"{key} have {x.shape[1]} samples, outputs {n}", key="excitation")
    return x


def _identify(y, u, ref, fs, band, max_order, min_quality, q) -> tuple:
    """(modes, forced lines, warnings, candidates) of decimated signals at ``fs``: modes are
    (f, ζ, real shape in the outputs' units, quality), candidates every group of stable poles
    in the band (f, ζ, complex shape of the unit-RMS channels, quality) whatever its quality."""
    y = y - y.mean(axis=1, keepdims=True)
    ys = _rms(y)
    y = y / ys[:, None]
    if u is not None:
        u = u - u.mean(axis=1, keepdims=True)
        u = u / _rms(u)[:, None]
    p, n = y.shape
    max_order = int(max_order) if max_order else int(min(80, max(30, 8 * p)))
    max_order += max_order % 2
    f_ref = max(band[0], fs / 200.0)
    s = max(int(np.ceil(fs / (2.0 * f_ref))), int(np.ceil(max_order / p)) + 2)
    width = p if u is None else 2 * (p + u.shape[0])  # matrix rows per block row
    s = max(2, min(s, max(MAX_ROWS // width, int(np.ceil(max_order / p)) + 2)))
    if n < 4 * s + 10:
        raise DataError(
            f"{n} samples (after decimation by {q}) are too few for a Hankel depth of {s}",
            key="measurement.segment",
        )
    U, S = _ssi_cov(y, s) if u is None else _po_moesp(u, y, s)
    max_order = min(max_order, U.shape[1] - p, S.size)
    orders = list(range(2, max_order + 1, 2))
    poles = [_poles(U, S, p, nn, fs) for nn in orders]
    cand = _candidates(poles, orders, band)
    kept = [c for c in cand if c[3] >= min_quality]
    lines = forced_lines(y, ref, fs, [(c[0], c[1]) for c in kept])
    forced = [
        {"frequency_hz": c[0], "damping_ratio": c[1], "quality": min(c[3], 1.0), "reason": why}
        for c, why in zip(kept, lines, strict=True)
        if why
    ]
    modes, notes = _distinct([c for c, why in zip(kept, lines, strict=True) if not why])
    return [(f, z, _real_shape(ph * ys), qual) for f, z, ph, qual in modes], forced, notes, cand


# -- realisations --------------------------------------------------------------------------------
def _rms(x: np.ndarray) -> np.ndarray:
    r = np.sqrt(np.mean(x**2, axis=1))
    if np.any(r == 0):
        raise DataError("a signal is constant (zero after removing its mean)", key="sensors")
    return r


def _decimate(x: np.ndarray, q: int) -> np.ndarray:
    # one FIR stage (order 20·q, Hamming window), centred: no phase shift
    return signal.decimate(x, q, ftype="fir", axis=1, zero_phase=True) if q > 1 else x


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


def _candidates(poles: list[dict], orders: list[int], band: tuple[float, float]) -> list[tuple]:
    """Groups of stable poles in the band as (f, ζ, complex shape, quality), ascending."""
    fmin, fmax = band
    cand = []  # stable poles, a match at the previous order: (f, z, order index, phi, mpc)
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
        best = max(members, key=lambda c: (-abs(c[0] - f), c[2]))
        modes.append((f, z, best[3], stab * mpc))
    return modes


def _distinct(modes: list[tuple]) -> tuple[list[tuple], list[str]]:
    """No duplicates: of two modes within DUP_FREQ whose shapes agree (MAC ≥ DUP_MAC), or
    within the cluster tolerance whatever their shapes, the better is kept (a noise pole beside
    a mode, or two modes these sensors cannot tell apart) and a warning says so; two modes
    within DUP_FREQ with different shapes are both kept, and a warning names the pair."""
    out: list[tuple] = []
    notes: list[str] = []
    for m in sorted(modes, key=lambda m: -m[3]):
        near = [o for o in out if abs(m[0] - o[0]) <= DUP_FREQ * o[0]]
        macs = [float(_mac(m[2][None], o[2][None])[0, 0]) for o in near]
        dup = [
            (o, mac)
            for o, mac in zip(near, macs, strict=True)
            if abs(m[0] - o[0]) <= CLUSTER_TOL * o[0] or mac >= DUP_MAC
        ]
        if dup:
            o, mac = dup[0]
            notes.append(
                f"close pair: poles at {o[0]:.4g} Hz (quality {o[3]:.2f}) and {m[0]:.4g} Hz "
                f"(quality {m[3]:.2f}), {_apart(m[0], o[0])} apart, shapes at these sensors "
                f"MAC {mac:.2f}: kept {o[0]:.4g} Hz only (one mode with a noise pole beside "
                "it, or two modes these sensors cannot tell apart)"
            )
            continue
        notes += [
            f"close pair: modes at {min(o[0], m[0]):.4g} and {max(o[0], m[0]):.4g} Hz, "
            f"{_apart(m[0], o[0])} apart, with different shapes at these sensors (MAC "
            f"{mac:.2f}): both kept"
            for o, mac in zip(near, macs, strict=True)
        ]
        out.append(m)
    return sorted(out, key=lambda m: m[0]), notes


def _apart(a: float, b: float) -> str:
    return f"{100 * abs(a - b) / min(a, b):.1f} %"


# -- hygiene: forced lines, channel lags --------------------------------------------------------
def forced_lines(
    y: np.ndarray, excitation: np.ndarray | None, fs: float, poles: Sequence[tuple[float, float]]
) -> list[str]:
    """Why each pole (f Hz, ζ) is a forced line rather than a mode ("" for a mode).

    The forcing is the dominant spectral line of the excitation (or, without one, of the
    outputs): the highest peak of the Hann-windowed periodogram (zero-padded ×4), a line when
    it stands DOMINANT_RATIO (25 dB) above the median of the spectrum within ±0.5 Hz (at most
    ±f/2, at least ±20/T; measured: an earthquake table's highest peak 9–18 dB, a sine table's
    28–40 dB, a mode's in the outputs of a 100 s record up to 25 dB, which the damping and
    kurtosis rules below keep a mode). Its frequency f0 is refined by least squares over the
    harmonics k·f0 that stand LINE_RATIO (20 dB) above their own floor (f0 = Σk·f_k / Σk²).
    A pole within 1/T (the record's resolution) or HARMONIC_TOL of a harmonic k·f0 is forced
    when it behaves as a line and not as a resonance: damping at most ZETA_LINE (0.2 %: a
    sinusoid's correlation does not decay), or, with a measured excitation, k = 1 or a line of
    the excitation itself at the pole (20 dB). The damping alone counts only where a mode
    would lie as near a harmonic by chance (2 × max(|f − k·f0|, 1/T) / f0) at most COINCIDENCE
    (10 %) of the time: on a high harmonic of a slow drive the tolerance spans a fifth of the
    spacing, and a lightly damped mode that merely lies within it stays a mode unless the
    excitation's own line shows there. Without one, the pole's band
    of the outputs must also look like a sinusoid: kurtosis at most KURTOSIS_LINE (a sinusoid's
    is 1.5, a randomly driven mode's 3; Brincker, Andersen & Møller, "An indicator for
    separation of structural and harmonic modes in output-only modal testing", IMAC XVIII,
    2000), or a lightly damped mode would pass for a line. With a measured excitation the
    outputs must be coherent with it there (magnitude-squared coherence of any output with it
    ≥ COHERENCE_MIN, Welch; Bendat & Piersol, "Random Data", 4th ed., §9.2). A mode on a
    harmonic with a damping of its own stays a mode; a lightly damped mode on a harmonic cannot
    be told from the line and is reported forced (the reason gives the harmonic and the damping).
    """
    if not poles:
        return []
    excited = excitation is not None
    r = excitation if excitation is not None else y
    n = r.shape[1]
    T = n / fs
    fr, P = _periodogram(r, fs)
    f0 = _fundamental(fr, P, T)
    src = "excitation's" if excited else "outputs'"
    if f0 is None:
        return [""] * len(poles)
    coh = _coherence(excitation, y, fs, f0) if excitation is not None else None
    out = []
    for f, z in poles:
        k = int(round(f / f0))
        tol = max(1.0 / T, HARMONIC_TOL * f)
        if k < 1 or abs(f - k * f0) > tol:
            out.append("")
            continue
        chance = 2.0 * max(abs(f - k * f0), 1.0 / T) / f0  # a mode as near a harmonic
        what = f"the {src} dominant line" if k == 1 else f"harmonic {k} of the {src} line"
        why = [f"{what} at {f0:.5g} Hz", f"damping {100 * z:.3f} %"]
        line = z <= ZETA_LINE
        if coh is None and line:  # no excitation: a lightly damped mode also has ζ ≈ 0
            kurt = _band_kurtosis(y, fs, f)
            line = kurt <= KURTOSIS_LINE
            why.append(f"kurtosis {kurt:.2f} in its band (a sinusoid's is 1.5)")
        if coh is not None:
            ratio = _line_ratio(fr, P, f, 1.0 / T)
            gamma = float(max(np.interp(f, c[0], c[1]) for c in coh))
            line = line and chance <= COINCIDENCE
            line = gamma >= COHERENCE_MIN and (line or k == 1 or ratio >= LINE_RATIO)
            why += [f"{10 * np.log10(ratio):.0f} dB above the excitation's floor",
                    f"coherence {gamma:.2f} with the excitation"]  # fmt: skip
        out.append(", ".join(why) if line else "")
    return out


def _band_kurtosis(y: np.ndarray, fs: float, f: float) -> float:
    """Kurtosis E[x⁴]/E[x²]² of the output strongest at f, band-passed to f ± max(2/T,
    0.5 %·f) (Butterworth, zero-phase; a period of the half-width dropped at each end), over
    the samples whose envelope (Hilbert) reaches a tenth of its 99th percentile, where a drive
    that starts or stops within the record runs: 1.5 for a sinusoid, 3 for the Gaussian response
    of a mode to random forces (2.8 once its low-envelope samples are left out)."""
    n = y.shape[1]
    hw = max(2.0 * fs / n, 0.005 * f)
    sos = signal.butter(2, [max(f - hw, 1e-3 * fs), min(f + hw, 0.499 * fs)], "bandpass",
                        fs=fs, output="sos")  # fmt: skip
    x = signal.sosfiltfilt(sos, y, axis=1)
    edge = min(n // 4, int(fs / hw))
    x = x[:, edge : n - edge]
    x = x[int(np.argmax(np.var(x, axis=1)))]
    env = np.abs(signal.hilbert(x))
    x = x[env >= 0.1 * np.percentile(env, 99)]  # a drive that runs for part of the record
    return float(np.mean(x**4) / max(np.mean(x**2) ** 2, 1e-300))


def _periodogram(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and the sum over rows of unit-RMS, Hann-windowed periodograms (×4 padding)."""
    n = x.shape[1]
    nfft = 1 << int(np.ceil(np.log2(4 * n)))
    x = x - x.mean(axis=1, keepdims=True)
    x = x / np.maximum(x.std(axis=1, keepdims=True), 1e-300)
    X = np.fft.rfft(x * np.hanning(n), nfft, axis=1)
    return np.fft.rfftfreq(nfft, 1.0 / fs), np.sum(np.abs(X) ** 2, axis=0)


def _line_ratio(fr: np.ndarray, P: np.ndarray, f: float, half: float) -> float:
    """The peak of P within f ± half over the median of P within f ± the floor's half-width."""
    T = 1.0 / half
    width = max(min(0.5, 0.5 * f), 20.0 / T)
    peak = P[(fr >= f - half) & (fr <= f + half)]
    floor = P[(fr >= f - width) & (fr <= f + width)]
    if not peak.size:
        return 0.0
    return float(peak.max() / max(float(np.median(floor)), 1e-300))


def _fundamental(fr: np.ndarray, P: np.ndarray, T: float) -> float | None:
    """The dominant line's frequency refined over its harmonics, or None without a line."""
    sel = np.flatnonzero(fr >= 3.0 / T)
    i = int(sel[np.argmax(P[sel])])
    if _line_ratio(fr, P, fr[i], 1.0 / T) < DOMINANT_RATIO:
        return None
    if 0 < i < P.size - 1:  # parabola through the log-spectrum's three bins at the peak
        a, b, c = np.log(np.maximum(P[i - 1 : i + 2], 1e-300))
        den = a - 2 * b + c
        f0 = float(fr[i] + (0.5 * (a - c) / den if den != 0 else 0.0) * (fr[1] - fr[0]))
    else:
        f0 = float(fr[i])
    ks, fk = [1], [f0]
    for k in range(2, int(fr[-1] / f0) + 1):
        near = np.flatnonzero(np.abs(fr - k * f0) <= 2.0 / T)
        if not near.size:
            break
        j = int(near[np.argmax(P[near])])
        if _line_ratio(fr, P, fr[j], 1.0 / T) >= LINE_RATIO:
            ks.append(k)
            fk.append(float(fr[j]))
            f0 = float(np.dot(ks, fk) / np.dot(ks, ks))
    return f0


def _coherence(u: np.ndarray, y: np.ndarray, fs: float, f0: float) -> list[tuple]:
    """(frequencies, γ²) of each excitation row with each output; segments resolve f0 / 8
    (at most n / 8 samples, half overlap)."""
    n = y.shape[1]
    nper = int(min(max(n // 8, 16), 1 << int(np.ceil(np.log2(8.0 * fs / f0)))))
    return [signal.coherence(a, b, fs, nperseg=nper) for a in u for b in y]


def _realigned(y, u, ref, fs, band, cand, sensors, min_quality):
    """Where channels lag each other enough to matter at the band's modes: (outputs moved
    onto the reference's clock, inputs and excitation cropped alike, the warning as a function
    of the mode counts unaligned and aligned); else None.

    The lags are estimated as ``measurement.align`` does (:func:`~.signal.estimate_lag`, the
    peak of the normalised cross-correlation, against the excitation or else the first sensor)
    in a band below the lowest candidate pole that leaves room for one (0.06 to 0.6 × its
    frequency, an octave at least, within the band; without candidates, below the outputs'
    highest spectral peak). There a structure moves as one with its base, or quasi-statically
    under a force, so that the peak is the clock offset and not a resonance's phase; the
    filter's transients (a period of the band's low edge at each end) are left out. The lags
    matter when the spread of the trusted ones (correlation ≥ LAG_MIN_CORR) turns the phase at
    the highest candidate by LAG_PHASE_DEG or more; the caller keeps the aligned identification
    only where it finds more modes.
    """
    r = ref[0] if ref is not None else y[0]
    if ref is None and y.shape[0] < 2:
        return None
    n = y.shape[1]
    floor = max(band[0], 4.0 * fs / n)  # the correlation band's lowest edge
    freqs = sorted(c[0] for c in cand if 0.6 * c[0] >= 2.0 * floor)
    if not freqs:
        fr, Pyy = signal.welch(y, fs, nperseg=min(n, 1024), axis=1)
        inb = (fr >= 10.0 * floor / 3.0) & (fr <= band[1])
        if not np.any(inb):
            return None
        freqs = [float(fr[inb][np.argmax(Pyy.sum(axis=0)[inb])])]
    hi = 0.6 * freqs[0]
    lo = max(floor, 0.1 * hi)
    ftop = max([freqs[-1], *(c[0] for c in cand)])
    flt = FilterSpec(lo, hi, key="measurement.align.filter")
    edge = min(n // 8, int(fs / lo))
    cut = slice(edge, n - edge)
    rb = flt.apply(r, fs)[cut]  # without the filter's start and end transients
    max_lag = min(0.5, 1.0 / hi, 0.1 * n / fs)
    est = [estimate_lag(flt.apply(x, fs)[cut], rb, fs, max_lag) for x in y]
    lags = np.array([lag if abs(c) >= LAG_MIN_CORR else 0.0 for lag, c in est])
    spread = np.ptp(np.append(lags, 0.0) if ref is not None else lags)
    if 360.0 * ftop * spread < LAG_PHASE_DEG:
        return None
    edge = int(np.ceil(np.max(np.abs(lags)) * fs)) + 1
    keep = slice(edge, n - edge)
    y_al = np.array([_advance(x, lag, fs) for x, lag in zip(y, lags, strict=True)])[:, keep]
    crop = (None if x is None else x[:, keep] for x in (u, ref))
    who = "the excitation" if ref is not None else f"'{sensors[0]}'"
    said = ", ".join(f"'{s}' {1e3 * abs(lag):.1f} ms {'late' if lag > 0 else 'early'}"
                     for s, lag in zip(sensors, lags, strict=True) if lag)  # fmt: skip

    def note(n0: int, n1: int) -> str:
        return (
            f"channels are not aligned with {who}: {said} (cross-correlation in "
            f"{lo:.3g}-{hi:.3g} Hz, below the first mode); unaligned {n0} mode(s) pass the "
            f"quality cut-off {min_quality:g}, aligned {n1}: the modes are identified with "
            "these lags removed. Set measurement.align (reference: the base or force channel, "
            f"filter: {{highpass_hz: {lo:.3g}, lowpass_hz: {hi:.3g}}}) so that fits compare "
            "aligned signals too"
        )

    return (y_al, *crop, note)


def _advance(x: np.ndarray, lag: float, fs: float) -> np.ndarray:
    """x moved earlier by ``lag`` seconds, x(t + lag), as a band-limited (Fourier) delay: a
    phase exp(+i 2π f lag) per frequency (circular: the caller drops the wrapped ends)."""
    if lag == 0:
        return x.copy()
    n = x.size
    X = np.fft.rfft(x)
    return np.fft.irfft(X * np.exp(2j * np.pi * np.fft.rfftfreq(n, 1.0 / fs) * lag), n)


def _real_shape(phi: np.ndarray) -> np.ndarray:
    """Real shape of a complex one: rotated to maximise the real part, max |value| = 1, the
    largest component positive."""
    theta = 0.5 * np.angle(np.sum(phi**2))
    r = np.real(phi * np.exp(-1j * theta))
    i = int(np.argmax(np.abs(r)))
    return r / r[i] if r[i] != 0 else r
