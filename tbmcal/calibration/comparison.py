"""The compared signals from the simulated ones, with everything but the data precomputed.

Each objective evaluation turns the simulated sensor signals on the model grid into what is
compared with the log: resampled to the log's rate (:func:`tbmcal.data.signal.resample`), the
simulation window's first ``n_sim`` samples, the measurement's zero-phase filter
(:meth:`tbmcal.data.signal.FilterSpec.apply`), the segment. All of it is linear in the
simulated signal; :class:`Comparison` builds the pieces once per condition and
:meth:`Comparison.apply` only applies them:

- resampling is local: each log-rate sample depends on the model samples near it. The
  polyphase FIR (rational rate ratio) and the windowed sinc (a drifting clock: any other
  ratio, downsampling; :func:`tbmcal.data.signal.sinc_operator`) have a finite support of
  +-10 log periods; the cubic spline (upsampling at any other ratio) decays by 2 - sqrt(3) =
  0.27 per sample away from it. Each becomes one sparse matrix (n_sim x n_model, CSR, ~200
  resp. ~60 entries a row): the sinc's is built as such; the FIR's and the spline's are read
  off the existing code by probing it with combs of unit impulses far enough apart not to
  overlap (exact for the FIR, to ~1e-20 for the spline) and checked against the direct
  computation when built. A log on a drifting clock so costs what the same log on an exact
  clock does (the same number of entries a row, no filter at the model rate).
- the measurement filter acts on the short log-rate signal: the same, designed once
  (designing a Butterworth filter costs ~0.9 ms, as much as the filtering).

Two numba kernels do the per-evaluation work on all sensors at once (time-major arrays, the
sensors interleaved): :func:`filtfilt_kernel` (the two ``sosfilt`` passes of
``scipy.signal.sosfiltfilt``, the same operations in the same order) and :func:`csr_kernel`
(sparse matrix times signals). Their plain numpy/scipy twins, :func:`filtfilt_numpy` and
:func:`csr_numpy`, are what the tests compare them with.

The result equals the direct path to rounding (~1e-15 relative; bit for bit where no spline).

:class:`LogComparison` holds both sides of one log: the measured signals go through the same
filter and segment here, and it builds the :class:`Comparison` of the simulated ones. The
objectives' conditions (:mod:`tbmcal.calibration.condition`) are made from it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from numba import njit, prange
from scipy import signal as sps

from ..data.signal import FilterSpec, resample_length, resample_plan, sinc_operator
from ..exceptions import DataError
from .targets import MeasuredIO

if TYPE_CHECKING:
    from ..data.measurement import Measurement
    from ..simulation import Load, Sensor

SPLINE_HALF_WIDTH = 36  # model samples each side of a spline output: 0.27**37 ~ 7e-22
PROBE_CHUNK = 32  # probe signals run at a time (memory: chunk x n_model floats)
PRUNE_RTOL = 1e-18  # operator entries below this fraction of their row's largest are dropped
CHECK_RTOL = 1e-10  # the built operator vs the direct code on a random signal


# -- kernels ---------------------------------------------------------------------------------------
@njit(cache=True)
def _sosfilt_pass(sos, zi, x, y, forward):
    """One pass of cascaded second-order sections (transposed direct form II, as scipy's
    ``sosfilt``) over the columns of x (n, m), from the state zi (n_sections, 2) times the
    first sample of the pass; the result into y (which may be x)."""
    n, m = x.shape
    ns = sos.shape[0]
    z = np.empty((m, ns, 2))
    t0 = 0 if forward else n - 1
    for r in range(m):
        for s in range(ns):
            z[r, s, 0] = zi[s, 0] * x[t0, r]
            z[r, s, 1] = zi[s, 1] * x[t0, r]
    for k in range(n):
        t = k if forward else n - 1 - k
        for r in range(m):
            xc = x[t, r]
            for s in range(ns):
                xn = sos[s, 0] * xc + z[r, s, 0]
                z[r, s, 0] = sos[s, 1] * xc - sos[s, 4] * xn + z[r, s, 1]
                z[r, s, 1] = sos[s, 2] * xc - sos[s, 5] * xn
                xc = xn
            y[t, r] = xc


@njit(cache=True)
def filtfilt_kernel(sos: np.ndarray, zi: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """Forward then backward through the sections ``sos`` (n_sections, 6) of each column of
    the padded signals ``ext`` (n_ext, m), each pass started from ``zi`` (n_sections, 2, from
    ``scipy.signal.sosfilt_zi``) times its first sample: scipy's ``sosfiltfilt`` after its
    padding. Returns (n_ext, m)."""
    y = np.empty_like(ext)
    _sosfilt_pass(sos, zi, ext, y, True)
    _sosfilt_pass(sos, zi, y, y, False)
    return y


def filtfilt_numpy(sos: np.ndarray, zi: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """The plain twin of :func:`filtfilt_kernel`: the two ``scipy.signal.sosfilt`` passes."""
    x = np.ascontiguousarray(ext.T)
    z = zi[:, None, :]
    y, _ = sps.sosfilt(sos, x, axis=-1, zi=z * x[None, :, :1])
    y = y[:, ::-1]
    y, _ = sps.sosfilt(sos, y, axis=-1, zi=z * y[None, :, :1])
    return np.ascontiguousarray(y[:, ::-1].T)


@njit(cache=True, parallel=True)
def csr_kernel(
    indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """A @ x for the CSR matrix A (indptr, indices, data) and signals x (n_cols, m).

    Rows in parallel; up to four signals at a time, each summed in a register in the row's
    entry order (so the result does not depend on the number of threads)."""
    n_rows = indptr.size - 1
    m = x.shape[1]
    out = np.empty((n_rows, m))
    for i in prange(n_rows):
        for r0 in range(0, m, 4):
            nr = min(4, m - r0)
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                w = data[k]
                a0 += w * x[j, r0]
                if nr > 1:
                    a1 += w * x[j, r0 + 1]
                if nr > 2:
                    a2 += w * x[j, r0 + 2]
                if nr > 3:
                    a3 += w * x[j, r0 + 3]
            out[i, r0] = a0
            if nr > 1:
                out[i, r0 + 1] = a1
            if nr > 2:
                out[i, r0 + 2] = a2
            if nr > 3:
                out[i, r0 + 3] = a3
    return out


def csr_numpy(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, x: np.ndarray):
    """The plain twin of :func:`csr_kernel` (scipy.sparse)."""
    a = sp.csr_matrix((data, indices, indptr), shape=(indptr.size - 1, x.shape[0]))
    return np.asarray(a @ x)


# -- a zero-phase filter designed once -------------------------------------------------------------
class FiltFilt:
    """``scipy.signal.sosfiltfilt(sos, x, axis=0)`` (odd padding, scipy's default pad length)
    of time-major signals x (n, m), with the initial state designed once."""

    def __init__(self, sos: np.ndarray, *, kernel: bool = True):
        self.sos = np.ascontiguousarray(sos, dtype=np.float64)
        if self.sos.ndim != 2 or self.sos.shape[1] != 6:
            raise ValueError(f"expected second-order sections (n, 6), found {self.sos.shape}")
        ntaps = 2 * self.sos.shape[0] + 1
        ntaps -= min(int((self.sos[:, 2] == 0).sum()), int((self.sos[:, 5] == 0).sum()))
        self.edge = 3 * ntaps
        self.zi = np.ascontiguousarray(sps.sosfilt_zi(self.sos))  # (n_sections, 2)
        self._run = filtfilt_kernel if kernel else filtfilt_numpy

    def padded(self, x: np.ndarray) -> np.ndarray:
        """The filtered signal with its padding, (n + 2 edge, m); [edge: edge + n] is it."""
        e, n = self.edge, x.shape[0]
        if n <= e:  # scipy's message
            raise ValueError(
                f"The length of the input vector x must be greater than padlen, which is {e}."
            )
        ext = np.empty((n + 2 * e, x.shape[1]))  # scipy's odd extension
        ext[e : e + n] = x
        ext[:e] = 2 * x[:1] - x[e:0:-1]
        ext[e + n :] = 2 * x[-1:] - x[-2 : -(e + 2) : -1]
        return self._run(self.sos, self.zi, ext)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.padded(x)[self.edge : self.edge + x.shape[0]]


# -- the comparison --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Window:
    """``apply(y)``: the compared samples ``start:stop`` of simulated signals on the model
    grid (published values: nothing to resample or filter)."""

    start: int
    stop: int

    def apply(self, y: np.ndarray) -> np.ndarray:
        return y[:, self.start : self.stop]


class Comparison:
    """``apply(y)``: simulated signals (n_sensors, n_model) on the model grid -> the compared
    signals (n_sensors, n_seg) at the log's rate.

    n_model samples at fs_model Hz from the simulation window's start; the window holds n_sim
    log samples at fs Hz; ``segment`` is the compared slice of the window; ``filter_spec``
    the measurement's filter (None or inactive: none). ``key`` names the config key of the error
    raised when the simulation is shorter than the window. ``kernel=False`` runs the numpy
    twins of the kernels instead.
    """

    def __init__(
        self,
        n_model: int,
        fs_model: float,
        fs: float,
        n_sim: int,
        segment: slice,
        filter_spec: FilterSpec | None = None,
        *,
        key: str = "model.dt",
        kernel: bool = True,
    ):
        self.n_model = int(n_model)
        self.fs_model = float(fs_model)
        self.fs = float(fs)
        self.n_sim = int(n_sim)
        self.segment = segment
        self.filter = filter_spec if filter_spec is not None else FilterSpec()
        self.key = key
        self._kernel = kernel
        sos = self.filter.sos(self.fs)  # None without a filter; ConfigError above Nyquist
        self._filt = None if sos is None else FiltFilt(sos, kernel=kernel)
        self.operator: sp.csr_matrix | None = None  # model grid -> window, (n_sim, n_model)
        self._direct: Callable[[np.ndarray], np.ndarray] | None = None
        self.exact_operator = True  # False: the sparse check failed, the direct code runs
        if abs(self.fs_model - self.fs) <= 1e-9 * self.fs:
            self.method, self.n_out = "same", self.n_model
        else:
            self._build_resampling()

    # -------------------------------------------------------------------------- building
    def _build_resampling(self) -> None:
        n, fs_from, fs_to = self.n_model, self.fs_model, self.fs
        method, up, down = resample_plan(fs_from, fs_to)
        self.method = method
        if method == "copy":  # within 1e-12 of the same rate: resample returns a copy
            self.n_out = n
            return
        self.n_out = resample_length(n, fs_from, fs_to)
        rows = min(self.n_sim, self.n_out)
        if method == "sinc":  # built as a matrix: nothing to probe
            op = sinc_operator(n, fs_from, fs_to, rows)
            op.indptr, op.indices = op.indptr.astype(np.int64), op.indices.astype(np.int64)
            self.operator = op
            return
        if method == "poly":

            def direct(x: np.ndarray) -> np.ndarray:
                return sps.resample_poly(x, up, down, axis=-1)[..., :rows]

            centres = np.arange(rows) * (down / up)
            half_width = int(np.ceil(10 * max(up, down) / up)) + 2  # scipy's filter half-length
        else:
            from scipy.interpolate import CubicSpline

            t_in = np.arange(n) / fs_from
            t_eval = np.minimum(np.arange(self.n_out) / fs_to, t_in[-1])[:rows]

            def direct(x: np.ndarray) -> np.ndarray:
                return CubicSpline(t_in, x, axis=-1)(t_eval)

            centres = t_eval * fs_from
            half_width = SPLINE_HALF_WIDTH
        op = probe_operator(direct, n, centres, half_width)
        x = np.random.default_rng(0).standard_normal((2, n))
        want = direct(x)
        got = (op @ x.T).T
        if np.max(np.abs(got - want)) > CHECK_RTOL * max(np.max(np.abs(want)), 1e-300):
            self.exact_operator = False
            self._direct = direct
        else:
            self.operator = op

    # -------------------------------------------------------------------------- applying
    @property
    def n_seg(self) -> int:
        return len(range(*self.segment.indices(self.n_sim)))

    def _window(self, y: np.ndarray) -> np.ndarray:
        """The first n_sim log-rate samples of y (n_sensors, n_model), time-major (n_sim, m)."""
        y = np.asarray(y, dtype=np.float64)
        if y.ndim != 2 or y.shape[1] != self.n_model:
            raise ValueError(f"expected simulated signals (n, {self.n_model}), found {y.shape}")
        if self.n_out < self.n_sim:
            raise DataError(
                f"simulated {self.n_out} samples for a window of {self.n_sim}", key=self.key
            )
        if self._direct is not None:
            return np.ascontiguousarray(self._direct(y).T)
        if self.operator is None:
            return y[:, : self.n_sim].T
        x = np.ascontiguousarray(y.T)
        op = self.operator
        run = csr_kernel if self._kernel else csr_numpy
        return run(op.indptr, op.indices, op.data, x)

    def resampled(self, y: np.ndarray) -> np.ndarray:
        """The first n_sim log-rate samples of y (n_sensors, n_model), before the filter."""
        return np.ascontiguousarray(self._window(y).T)

    def apply(self, y: np.ndarray) -> np.ndarray:
        """The compared signals (n_sensors, n_seg) of the simulated ones (n_sensors, n_model)."""
        z = self._window(y)
        if self._filt is None:
            return np.ascontiguousarray(z[self.segment].T)
        if not np.all(np.isfinite(z)):  # as FilterSpec.apply
            raise DataError("cannot filter a signal with NaN or inf values", key=self.filter.key)
        try:
            padded = self._filt.padded(z)
        except ValueError as e:
            raise DataError(
                f"signal of {z.shape[0]} samples is too short for the filter ({e})",
                key=self.filter.key,
            ) from None
        edge = self._filt.edge
        return np.ascontiguousarray(padded[edge : edge + self.n_sim][self.segment].T)

    __call__ = apply


def probe_operator(
    f: Callable[[np.ndarray], np.ndarray],
    n: int,
    centres: np.ndarray,
    half_width: int,
    *,
    chunk: int = PROBE_CHUNK,
) -> sp.csr_matrix:
    """The matrix A (len(centres), n) of a linear map ``f`` (batch, n) -> (batch, n_rows)
    whose row i only involves columns within ``half_width`` of ``centres[i]``.

    Probe r (r < K = 2 half_width + 1) holds unit impulses at columns r, r + K, r + 2K, ...;
    the window of K columns around a row's centre holds exactly one of them, so ``f(probe)``
    at that row is that column's entry. Entries beyond ``half_width`` alias into others (for a
    decaying map, keep them below the precision wanted).
    """
    n_rows = len(centres)
    k = 2 * int(half_width) + 1
    if n <= k:  # as many probes as columns: take the whole matrix
        a = np.asarray(f(np.eye(n)), dtype=np.float64)[:, :n_rows].T
        return _pruned(sp.csr_matrix(a))
    lo = np.rint(np.asarray(centres, dtype=np.float64)).astype(np.int64) - half_width
    row_idx = np.arange(n_rows)
    rows, cols, vals = [], [], []
    for r0 in range(0, k, chunk):
        rs = np.arange(r0, min(k, r0 + chunk))
        probes = np.zeros((rs.size, n))
        for i, r in enumerate(rs):
            probes[i, r::k] = 1.0
        resp = np.asarray(f(probes), dtype=np.float64)
        for i, r in enumerate(rs):
            j = lo + (r - lo) % k
            ok = (j >= 0) & (j < n)
            rows.append(row_idx[ok])
            cols.append(j[ok])
            vals.append(resp[i, :n_rows][ok])
    out = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_rows, n)
    )
    return _pruned(out)


def _pruned(a: sp.csr_matrix) -> sp.csr_matrix:
    """a without its entries below PRUNE_RTOL of their row's largest (nor exact zeros), its
    column indices sorted."""
    mag = np.abs(a.data)
    counts = np.diff(a.indptr)
    row_max = np.zeros(a.shape[0])
    nonempty = counts > 0
    row_max[nonempty] = np.maximum.reduceat(mag, a.indptr[:-1][nonempty])
    a.data[mag <= PRUNE_RTOL * np.repeat(row_max, counts)] = 0.0
    a.eliminate_zeros()
    a.sort_indices()
    a.indptr = a.indptr.astype(np.int64)
    a.indices = a.indices.astype(np.int64)
    return a


# -- both sides of one log -------------------------------------------------------------------------
class LogComparison:
    """How a log and the simulation of its condition are compared, both sides the same way:
    at the log's rate ``fs`` (Hz), through the measurement's zero-phase filter, cut to its
    segment.

    ``measured(x)`` takes log-rate signals on the simulation window (n, n_sim: the rows of
    ``Scenario.measured_sensors``/``measured_inputs``) to the compared (n, n_seg);
    ``simulated(n_model, fs_model)`` builds the :class:`Comparison` that does the same to the
    simulated sensor outputs on the model grid at each evaluation; ``io`` gives the linear
    system's view (:class:`~tbmcal.calibration.targets.MeasuredIO`) of the model metrics."""

    def __init__(self, measurement: Measurement):
        m = measurement
        self.measurement = m
        self.fs = float(m.fs)
        self.filter = m.spec.filter
        self.n_sim = m.simulation.stop - m.simulation.start
        #: the compared segment within the simulation window (log samples)
        self.segment = slice(m.segment.start - m.simulation.start,
                             m.segment.stop - m.simulation.start)  # fmt: skip

    @property
    def time(self) -> np.ndarray:
        """The compared segment's times (s, from the log's first sample), (n_seg,)."""
        return self.measurement.time[self.measurement.segment]

    def measured(self, x: np.ndarray) -> np.ndarray:
        """Log-rate signals on the simulation window (n, n_sim) filtered, then cut to the
        segment: (n, n_seg)."""
        return self.filter.apply(x, self.fs)[:, self.segment]

    def simulated(self, n_model: int, fs_model: float) -> Comparison:
        """The operator taking simulated outputs (n, n_model samples at fs_model Hz from the
        simulation window's start) to what :meth:`measured` gives of a log (DataError, key
        model.dt, when the simulation is shorter than the window)."""
        return Comparison(n_model, fs_model, self.fs, self.n_sim, self.segment, self.filter)

    def band_hz(self) -> tuple[float, float]:
        """The filter's pass band (Hz): its high-pass (else 0) to its low-pass (else 0.8 of
        Nyquist)."""
        flt = self.filter
        return (flt.highpass_hz or 0.0, flt.lowpass_hz or 0.8 * 0.5 * self.fs)

    def io(
        self,
        sensors: Sequence[Sensor],
        y: np.ndarray,
        inputs: Sequence[Load],
        u: np.ndarray,
        band_hz: tuple[float, float] | None = None,
    ) -> MeasuredIO:
        """The compared sensors' signals y and the measured excitation u (each on the
        simulation window, at fs) as a linear system on the segment, in ``band_hz`` (None:
        :meth:`band_hz`)."""
        y = self.measured(y)
        u = self.measured(u) if inputs else np.zeros((0, y.shape[1]))
        return MeasuredIO(tuple(sensors), y, tuple(inputs), u, self.fs,
                          band_hz or self.band_hz())  # fmt: skip
