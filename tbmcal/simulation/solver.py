"""The Newmark driver: chooses the modal fast path or the dense path and runs the kernels.

Classically damped models (Φᵀ C Φ diagonal: Rayleigh, modal ζ, or proportional spring damping)
integrate in mass-normalised modal coordinates: only the loaded DOFs are projected in (Φᵀ B) and
only the sensor outputs out (S Φ). With all modes kept this is exactly Newmark on the full
system (the same recurrence in another basis). ``max_mode_hz`` drops the modes above a
frequency; the truncation error is then the quasi-static response of the dropped modes
(of order (f_load / f_cut)² of their static share), so keep the cut well above the analysis
band. Non-classical damping takes the dense path in physical coordinates. Both paths solve the
few nonlinear springs (backlash, time-varying mesh stiffness) implicitly at every step.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import TimeStepWarning
from ..kernels import newmark as nk
from ..model.modal import undamped_modes
from ..model.model import Model
from .excitation import Load, load_matrix, load_series
from .sensors import Sensor, output_matrices

STATUS = {nk.OK: "ok", nk.DIVERGED: "diverged", nk.NONLINEAR_FAILED: "nonlinear_failed"}
CLASSICAL_TOL = 1e-8


@dataclass(frozen=True)
class SimulationResult:
    """One simulation: outputs (n_out, n_steps) in SI on ``time`` (s); status and message."""

    time: np.ndarray
    names: tuple[str, ...]
    outputs: np.ndarray
    status: str = "ok"
    message: str = ""
    path: str = "modal"
    failed_at_s: float | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def output(self, name: str) -> np.ndarray:
        return self.outputs[self.names.index(name)]


@dataclass
class _Arrays:
    """Kernel inputs of one parameter set."""

    path: str
    args: dict = field(default_factory=dict)


def stability_limit(beta: float, gamma: float) -> float:
    """Largest stable ω·dt of Newmark (inf when unconditionally stable: 2β ≥ γ ≥ ½)."""
    if 2 * beta >= gamma:
        return float("inf")
    return 1.0 / np.sqrt(gamma / 2 - beta)


def check_time_step(frequencies_hz: np.ndarray, dt: float, band_hz: float) -> None:
    """Warn when the highest mode below ``band_hz`` has ω·dt > 0.3 (period error > ~0.7 %)."""
    inside = frequencies_hz[(frequencies_hz > 0) & (frequencies_hz <= band_hz)]
    if inside.size:
        wdt = 2 * np.pi * inside.max() * dt
        if wdt > 0.3:
            warnings.warn(
                f"time step dt = {dt:g} s is coarse for the {inside.max():.3g} Hz mode inside "
                f"the analysis band (ω·dt = {wdt:.2f} > 0.3): Newmark's period error exceeds "
                f"~0.7 %; use dt <= {0.3 / (2 * np.pi * inside.max()):.3g} s",
                TimeStepWarning,
                stacklevel=3,
            )


class Solver:
    """Simulate one model structure (same DOFs, loads, sensors) for any parameter values.

    ``t`` is the model time grid (uniform, step = model.dt); loads are interpolated onto it.
    ``path`` is ``auto`` (modal when classically damped, else dense), ``modal`` or ``dense``.
    """

    def __init__(
        self,
        model: Model,
        loads: Sequence[Load],
        sensors: Sequence[Sensor],
        t: np.ndarray,
        *,
        path: str = "auto",
        max_mode_hz: float | None = None,
    ):
        if path not in ("auto", "modal", "dense"):
            raise ValueError(f"path must be auto, modal or dense, found {path!r}")
        self.model = model
        self.loads = tuple(loads)
        self.sensors = tuple(sensors)
        self.t = np.asarray(t, dtype=float)
        if self.t.ndim != 1 or self.t.size < 2:
            raise ValueError("t must be a 1-D grid of at least two times")
        steps = np.diff(self.t)
        if not np.allclose(steps, model.dt, rtol=1e-6, atol=0.0):
            raise ValueError(
                f"t must be uniform with step model.dt = {model.dt:g} s, found steps "
                f"{steps.min():g} to {steps.max():g} s (use time_grid(model.dt, …))"
            )
        self.path = path
        self.max_mode_hz = max_mode_hz
        self.p = np.ascontiguousarray(load_series(self.loads, self.t))
        self.n_nonlinear = model.nonlinear_springs().count
        nl = model.nonlinear_springs()
        self.nl_err = np.ascontiguousarray(nl.error_series(self.t).T)  # (n_steps, n_nl)

    # -- preparation ---------------------------------------------------------------------
    def _prepare(self, model: Model, load_scale: float) -> _Arrays:
        B = load_matrix(model, self.loads, load_scale)
        S, kind, D = output_matrices(model, self.sensors, self.loads)
        nl = model.nonlinear_springs()
        dt, beta, gamma = model.dt, model.beta, model.gamma
        d = model.damping
        if self.path != "dense" and not any(s.c for s in model.springs):
            # only modal and Rayleigh damping: classical by construction, and with Φ
            # mass-normalised Φᵀ C Φ = diag(2ζω + α + βω²); no C, one eigen-decomposition
            M = np.diag(model.mass_diagonal())
            K = model.stiffness_damping()[0]
            w, phi = undamped_modes(M, K)
            C = None
            cq_modal = 2.0 * (d.modal_zeta or 0.0) * w + d.rayleigh_alpha + d.rayleigh_beta * w**2
        else:
            M, C, K = model.matrices()
            w, phi = undamped_modes(M, K)
            cq_modal = None
        limit = stability_limit(beta, gamma)
        common = dict(
            kind=kind,
            Dy=D,
            nl_k=nl.k,
            nl_eps=nl.eps,
            nl_omega=nl.omega,
            nl_phase=nl.phase,
            nl_b=nl.backlash,
            limit_exceeded=bool(w.max() * dt > limit),
            wdt=float(w.max() * dt),
            limit=limit,
        )
        path = self.path
        if cq_modal is not None:
            diag, path = cq_modal, "modal"
        elif path != "dense":
            Cq = phi.T @ C @ phi
            diag = np.diag(Cq).copy()
            off = Cq - np.diag(diag)
            ref = max(float(np.max(np.abs(diag), initial=0.0)), 1e-300)
            classical = float(np.max(np.abs(off), initial=0.0)) <= CLASSICAL_TOL * ref
            if path == "auto":
                path = "modal" if classical else "dense"
            elif not classical:
                raise ValueError("path 'modal' needs classical damping (Φᵀ C Φ diagonal)")
        if path == "modal":
            keep = slice(None)
            if self.max_mode_hz is not None:
                keep = w / (2 * np.pi) <= self.max_mode_hz
            ph = phi[:, keep]
            return _Arrays(
                "modal",
                dict(
                    common,
                    kq=w[keep] ** 2,
                    cq=diag[keep],
                    Bq=ph.T @ B,
                    Cy=S @ ph,
                    Gq=nl.gauges @ ph,
                ),
            )
        Smat = M + gamma * dt * C + beta * dt * dt * K
        lu = np.linalg.inv(Smat)
        m = np.diag(M)
        W = lu @ nl.gauges.T
        return _Arrays(
            "dense",
            dict(
                common,
                SK=lu @ K,
                SC=lu @ C,
                SB=lu @ B,
                MB=B / m[:, None],
                MG=nl.gauges.T / m[:, None],
                Cy=S,
                G=nl.gauges,
                W=W,
                H=beta * dt * dt * nl.gauges @ W,
            ),
        )

    def path_for(self, model: Model | None = None) -> str:
        """The path (``modal`` or ``dense``) this solver takes for ``model``."""
        return self._prepare(model or self.model, 1.0).path

    # -- running -------------------------------------------------------------------------
    def run(self, model: Model | None = None, *, load_scale: float = 1.0) -> SimulationResult:
        """Simulate ``model`` (default: the solver's own) from rest over the grid."""
        return self.run_batch([model or self.model], load_scales=[load_scale])[0]

    def run_batch(
        self, models: Sequence[Model], *, load_scales: Sequence[float] | None = None
    ) -> list[SimulationResult]:
        """Simulate many parameter sets of the same structure in one parallel kernel call."""
        with _single_threaded_blas():
            return self._run_batch(models, load_scales)

    def _run_batch(
        self, models: Sequence[Model], load_scales: Sequence[float] | None
    ) -> list[SimulationResult]:
        if load_scales is None:
            load_scales = [1.0] * len(models)
        model0 = models[0]
        for i, m in enumerate(models):
            if m.dt != self.model.dt or (m.beta, m.gamma) != (model0.beta, model0.gamma):
                raise ValueError(
                    f"every set of a batch needs the solver's dt = {self.model.dt} and one "
                    f"beta, gamma; set {i} has dt={m.dt}, beta={m.beta}, gamma={m.gamma}, "
                    f"set 0 beta={model0.beta}, gamma={model0.gamma}"
                )
        prepared = [self._prepare(m, s) for m, s in zip(models, load_scales, strict=True)]
        paths = {a.path for a in prepared}
        if len(paths) > 1:  # mixed damping classes: dense for all, one kernel call
            saved, self.path = self.path, "dense"
            try:
                prepared = [self._prepare(m, s) for m, s in zip(models, load_scales, strict=True)]
            finally:
                self.path = saved
        path = prepared[0].path
        n_sets, nt, ny = len(models), self.t.size, len(self.sensors)
        y = np.zeros((n_sets, nt, ny))
        status = np.zeros((n_sets, 2), dtype=np.int64)
        if path == "modal":
            _pad_modes(prepared)
        names = (
            ("kq", "cq", "Bq", "Cy", "Dy", "Gq", "nl_k", "nl_eps", "nl_omega", "nl_phase", "nl_b")
            if path == "modal"
            else (
                "SK",
                "SC",
                "SB",
                "MB",
                "MG",
                "Cy",
                "Dy",
                "G",
                "W",
                "H",
                "nl_k",
                "nl_eps",
                "nl_omega",
                "nl_phase",
                "nl_b",
            )
        )
        stacked = {k: np.ascontiguousarray(np.stack([a.args[k] for a in prepared])) for k in names}
        kind = prepared[0].args["kind"]
        scalars = (float(self.t[0]), model0.dt, model0.beta, model0.gamma)
        if path == "modal" and self.n_nonlinear == 0:
            nk.newmark_modal_linear_batch(
                stacked["kq"],
                stacked["cq"],
                stacked["Bq"],
                self.p,
                stacked["Cy"],
                kind,
                stacked["Dy"],
                model0.dt,
                model0.beta,
                model0.gamma,
                y,
                status,
            )
        elif path == "modal":
            nk.newmark_modal_batch(
                stacked["kq"],
                stacked["cq"],
                stacked["Bq"],
                self.p,
                stacked["Cy"],
                kind,
                stacked["Dy"],
                stacked["Gq"],
                stacked["nl_k"],
                stacked["nl_eps"],
                stacked["nl_omega"],
                stacked["nl_phase"],
                stacked["nl_b"],
                self.nl_err,
                *scalars,
                y,
                status,
            )
        else:
            nk.newmark_dense_batch(
                stacked["SK"],
                stacked["SC"],
                stacked["SB"],
                stacked["MB"],
                stacked["MG"],
                self.p,
                stacked["Cy"],
                kind,
                stacked["Dy"],
                stacked["G"],
                stacked["W"],
                stacked["H"],
                stacked["nl_k"],
                stacked["nl_eps"],
                stacked["nl_omega"],
                stacked["nl_phase"],
                stacked["nl_b"],
                self.nl_err,
                *scalars,
                y,
                status,
            )
        names_out = tuple(s.name for s in self.sensors)
        results = []
        for i, a in enumerate(prepared):
            code, step = int(status[i, 0]), int(status[i, 1])
            st, msg, failed = STATUS[code], "", None
            if code != nk.OK:
                failed = float(self.t[min(step, nt - 1)])
                msg = {
                    nk.DIVERGED: f"the response diverged (non-finite or > {nk.BLOWUP:g}) "
                    f"at t = {failed:.4g} s",
                    nk.NONLINEAR_FAILED: f"the nonlinear spring solve did not converge at "
                    f"t = {failed:.4g} s",
                }[code]
                if a.args["limit_exceeded"]:
                    msg += (
                        f"; ω_max·dt = {a.args['wdt']:.3g} exceeds Newmark's stability limit "
                        f"{a.args['limit']:.3g} for beta={model0.beta}, gamma={model0.gamma}"
                    )
            results.append(
                SimulationResult(self.t, names_out, y[i].T.copy(), st, msg, path, failed)
            )
        return results


_BLAS_CONTROLLER = None


def _single_threaded_blas():
    """A context in which BLAS runs on one thread. The kernels are parallel over parameter
    sets themselves, and their products are small (6000×6 by 6×54): waking a BLAS thread pool
    for each costs more than the product (a 54-DOF run took 16 ms instead of 2.4 ms with
    OpenBLAS on 2 threads here)."""
    global _BLAS_CONTROLLER
    if _BLAS_CONTROLLER is None:
        import scipy.linalg  # noqa: F401 - loads scipy's BLAS, the one numba's np.dot calls
        from threadpoolctl import ThreadpoolController

        _BLAS_CONTROLLER = ThreadpoolController()
    return _BLAS_CONTROLLER.limit(limits=1, user_api="blas")


def _pad_modes(prepared: list[_Arrays]) -> None:
    """Give every set the same number of modes (``max_mode_hz`` may keep different counts).

    A padded mode has zero stiffness, damping, load, output and nonlinear gauge, so it stays
    at rest and changes nothing.
    """
    n = max(a.args["kq"].size for a in prepared)
    for a in prepared:
        extra = n - a.args["kq"].size
        if extra:
            g = a.args
            g["kq"] = np.concatenate([g["kq"], np.zeros(extra)])
            g["cq"] = np.concatenate([g["cq"], np.zeros(extra)])
            g["Bq"] = np.vstack([g["Bq"], np.zeros((extra, g["Bq"].shape[1]))])
            g["Cy"] = np.hstack([g["Cy"], np.zeros((g["Cy"].shape[0], extra))])
            g["Gq"] = np.hstack([g["Gq"], np.zeros((g["Gq"].shape[0], extra))])
