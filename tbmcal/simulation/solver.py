"""The time integrator: exact (first-order hold, default) or Newmark; modal or general path.

``model.integrator`` chooses the scheme. ``exact`` (the default) discretises the linear part
exactly for loads that are piecewise linear between their own samples
(:mod:`tbmcal.kernels.exact`): in mass-normalised modal coordinates for classical damping, in
the complex modes of the first-order system otherwise; there is no period error at any step,
and the loads are integrated on their own sample grid (``input_substeps`` input steps per model
step when a load is sampled finer than ``model.dt``), so a coarse model step loses nothing of a
finely sampled load. The nonlinear springs' correction forces are held piecewise linear over
the model step and solved implicitly (exact while no backlash contact changes and the mesh
stiffness is constant; in that recurrence only, modes with |λ|·dt > 1.5 take the trapezoidal
coefficients, see :mod:`tbmcal.kernels.foh`). ``newmark`` is the average-acceleration (or
any β, γ) Newmark scheme on the model grid, described below; it has the period error
(ω·dt)²/12.

Newmark:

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
from dataclasses import dataclass

import numpy as np

from ..exceptions import TimeStepWarning
from ..kernels import exact as ek
from ..kernels import newmark as nk
from ..model.model import INTEGRATORS, Model
from .exact_args import exact_args, pad_blocks
from .excitation import Load, load_series
from .kernel_args import KernelArgs
from .newmark_args import newmark_args, pad_modes
from .sensors import Sensor

STATUS = {nk.OK: "ok", nk.DIVERGED: "diverged", nk.NONLINEAR_FAILED: "nonlinear_failed"}
#: most input steps per model step (a load sampled finer is interpolated onto that grid)
MAX_INPUT_SUBSTEPS = 64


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
    integrator: str = "exact"
    input_substeps: int = 1

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def output(self, name: str) -> np.ndarray:
        return self.outputs[self.names.index(name)]


def check_time_step(
    frequencies_hz: np.ndarray, dt: float, band_hz: float, *, integrator: str
) -> None:
    """Warn when the step is too coarse for the modes inside the analysis band (≤ band_hz).

    ``newmark``: the highest such mode has ω·dt > 0.3 (period error > ~0.7 %). ``exact`` (the
    default) has no period error at any step; it warns only when such a mode lies above the
    output grid's Nyquist frequency 1/(2 dt), where the sampled outputs alias it.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, found {integrator!r}")
    inside = frequencies_hz[(frequencies_hz > 0) & (frequencies_hz <= band_hz)]
    if not inside.size:
        return
    f = float(inside.max())
    if integrator == "exact":
        if f > 0.5 / dt:
            warnings.warn(
                f"time step dt = {dt:g} s samples the outputs at {1 / dt:.4g} Hz: the {f:.3g} Hz "
                f"mode inside the analysis band is above the Nyquist frequency "
                f"{0.5 / dt:.4g} Hz and aliases (the exact integrator itself has no period "
                f"error); use dt <= {0.5 / f:.3g} s",
                TimeStepWarning,
                stacklevel=3,
            )
        return
    wdt = 2 * np.pi * f * dt
    if wdt > 0.3:
        warnings.warn(
            f"time step dt = {dt:g} s is coarse for the {f:.3g} Hz mode inside "
            f"the analysis band (ω·dt = {wdt:.2f} > 0.3): Newmark's period error exceeds "
            f"~0.7 %; use dt <= {0.3 / (2 * np.pi * f):.3g} s or model.integrator: exact",
            TimeStepWarning,
            stacklevel=3,
        )


def input_substeps(loads: Sequence[Load], t: np.ndarray) -> int:
    """Input steps per model step for the exact integrator: the model step over the finest
    sample step of any load inside the simulated span (rounded up; 1 when every load is as
    coarse as the grid; at most MAX_INPUT_SUBSTEPS)."""
    dt = float(t[1] - t[0])
    finest = dt
    for ld in loads:
        times = np.asarray(ld.times, dtype=float)
        if times.size < 2:
            continue
        i0 = max(int(np.searchsorted(times, t[0], side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(times, t[-1], side="left")) + 1, times.size)
        steps = np.diff(times[i0:i1])
        steps = steps[steps > 0]
        if steps.size:
            finest = min(finest, float(steps.min()))
    n = int(np.ceil(dt / finest * (1.0 - 1e-6)))
    return int(min(max(n, 1), MAX_INPUT_SUBSTEPS))


class Solver:
    """Simulate one model structure (same DOFs, loads, sensors) for any parameter values.

    ``t`` is the model time grid (uniform, step = model.dt); the outputs are on it. Newmark
    takes the loads interpolated onto it; the exact integrator takes them on an input grid of
    step dt / ``input_substeps`` (the loads' own finest sample step), so that it integrates
    the piecewise-linear loads as given. ``path`` is ``auto`` (modal when classically damped,
    else dense), ``modal`` or ``dense`` (non-classical damping: complex modes of the
    first-order system for ``exact``, physical coordinates for ``newmark``). ``integrator``
    overrides ``model.integrator`` (``exact`` or ``newmark``).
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
        integrator: str | None = None,
    ):
        if path not in ("auto", "modal", "dense"):
            raise ValueError(f"path must be auto, modal or dense, found {path!r}")
        integrator = integrator or model.integrator
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, found {integrator!r}")
        self.integrator = integrator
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
        self.input_substeps = 1
        self.p_in = self.p
        if integrator == "exact":
            self.input_substeps = n = input_substeps(self.loads, self.t)
            if n > 1:
                t_in = self.t[0] + (model.dt / n) * np.arange((self.t.size - 1) * n + 1)
                self.p_in = np.ascontiguousarray(load_series(self.loads, t_in))

    def integrator_info(self) -> dict:
        """What integrates this solver's simulations, for fit.json and the report."""
        m = self.model
        info: dict = {"integrator": self.integrator, "dt_s": m.dt}
        if self.integrator == "exact":
            info["input_substeps"] = self.input_substeps
            info["input_step_s"] = m.dt / self.input_substeps
            info["note"] = (
                "exact first-order-hold discretisation of the linear part (no period error); "
                "nonlinear springs' correction forces held linear over dt"
                if self.n_nonlinear
                else "exact first-order-hold discretisation (no period error)"
            )
        else:
            info["beta"], info["gamma"] = m.beta, m.gamma
            info["note"] = "Newmark-beta on the model grid (period error (omega*dt)^2/12)"
        return info

    # -- preparation ---------------------------------------------------------------------
    def _prepare(self, model: Model, load_scale: float) -> KernelArgs:
        if self.integrator == "exact":
            prepared = exact_args(model, self.loads, self.sensors, path=self.path,
                                  max_mode_hz=self.max_mode_hz, n_sub=self.input_substeps,
                                  load_scale=load_scale)  # fmt: skip
            if prepared is not None:
                return prepared
        return self._prepare_newmark(model, load_scale)

    def _prepare_newmark(self, model: Model, load_scale: float) -> KernelArgs:
        return newmark_args(model, self.loads, self.sensors, path=self.path,
                            max_mode_hz=self.max_mode_hz, load_scale=load_scale)  # fmt: skip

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
        if len({a.integrator for a in prepared}) > 1:  # an exact set fell back to Newmark
            prepared = [
                self._prepare_newmark(m, s) for m, s in zip(models, load_scales, strict=True)
            ]
        path = prepared[0].path
        n_sets, nt, ny = len(models), self.t.size, len(self.sensors)
        y = np.zeros((n_sets, nt, ny))
        status = np.zeros((n_sets, 2), dtype=np.int64)
        if prepared[0].integrator == "exact":
            return self._run_exact(prepared, path, y, status)
        if path == "modal":
            pad_modes(prepared)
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
            st = STATUS[code]
            failed, msg = self._failure(code, step)
            if code != nk.OK:
                if a.args["limit_exceeded"]:
                    msg += (
                        f"; ω_max·dt = {a.args['wdt']:.3g} exceeds Newmark's stability limit "
                        f"{a.args['limit']:.3g} for beta={model0.beta}, gamma={model0.gamma}"
                    )
            if self.integrator == "exact":
                msg = (msg + "; " if msg else "") + (
                    "complex modes too ill-conditioned for the exact integrator: Newmark "
                    f"(beta={model0.beta}, gamma={model0.gamma}) on the model grid instead"
                )
            results.append(
                SimulationResult(
                    self.t, names_out, y[i].T.copy(), st, msg, path, failed, "newmark", 1
                )
            )
        return results

    def _failure(self, code: int, step: int) -> tuple[float | None, str]:
        """(time s, message) of a kernel status (both kernels share the codes); (None, "")
        for OK."""
        if code == nk.OK:
            return None, ""
        t = float(self.t[min(step, self.t.size - 1)])
        if code == nk.DIVERGED:
            return t, f"the response diverged (non-finite or > {nk.BLOWUP:g}) at t = {t:.4g} s"
        return t, f"the nonlinear spring solve did not converge at t = {t:.4g} s"

    def _run_exact(
        self, prepared: list[KernelArgs], path: str, y, status
    ) -> list[SimulationResult]:
        """One call of :func:`tbmcal.kernels.exact.exact_run_batch` for every set."""
        pad_blocks(prepared)
        names = ("coef", "coefN", "nl_idx", "Ba", "Bb", "Gx", "Ga", "Gb", "Cx", "Dp", "Dn")
        names += ("nl_k", "nl_eps", "nl_omega", "nl_phase", "nl_b")
        st = {k: np.ascontiguousarray(np.stack([a.args[k] for a in prepared])) for k in names}
        ek.exact_run_batch(
            st["coef"],
            st["Ba"],
            st["Bb"],
            self.p_in,
            self.input_substeps,
            st["coefN"],
            st["nl_idx"],
            st["Gx"],
            st["Ga"],
            st["Gb"],
            st["nl_k"],
            st["nl_eps"],
            st["nl_omega"],
            st["nl_phase"],
            st["nl_b"],
            self.nl_err,
            float(self.t[0]),
            self.model.dt,
            st["Cx"],
            st["Dp"],
            st["Dn"],
            y,
            status,
        )
        names_out = tuple(s.name for s in self.sensors)
        results = []
        for i in range(len(prepared)):
            code, step = int(status[i, 0]), int(status[i, 1])
            failed, msg = self._failure(code, step)
            results.append(
                SimulationResult(
                    self.t,
                    names_out,
                    y[i].T.copy(),
                    STATUS[code],
                    msg,
                    path,
                    failed,
                    "exact",
                    self.input_substeps,
                )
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
