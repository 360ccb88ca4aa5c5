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
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import TimeStepWarning
from ..kernels import exact as ek
from ..kernels import foh
from ..kernels import newmark as nk
from ..model.modal import undamped_modes
from ..model.model import INTEGRATORS, Model
from .excitation import Load, load_matrix, load_series
from .sensors import Sensor, output_matrices

STATUS = {nk.OK: "ok", nk.DIVERGED: "diverged", nk.NONLINEAR_FAILED: "nonlinear_failed"}
CLASSICAL_TOL = 1e-8
#: most input steps per model step (a load sampled finer is interpolated onto that grid)
MAX_INPUT_SUBSTEPS = 64
#: complex modes with an eigenvector matrix worse conditioned than this: Newmark dense instead
MAX_EIGVEC_COND = 1e10
#: blocks whose coupling to the nonlinear springs is below this (relative) leave their recurrence
NL_COUPLING_TOL = 1e-12
#: modal damping terms c_ij below this × √(c_ii c_jj) do not couple modes i and j
DAMPING_COUPLING_TOL = 1e-10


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


@dataclass
class _Arrays:
    """Kernel inputs of one parameter set."""

    path: str
    args: dict = field(default_factory=dict)
    integrator: str = "newmark"


def stability_limit(beta: float, gamma: float) -> float:
    """Largest stable ω·dt of Newmark (inf when unconditionally stable: 2β ≥ γ ≥ ½)."""
    if 2 * beta >= gamma:
        return float("inf")
    return 1.0 / np.sqrt(gamma / 2 - beta)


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
    def _prepare(self, model: Model, load_scale: float) -> _Arrays:
        if self.integrator == "exact":
            prepared = self._prepare_exact(model, load_scale)
            if prepared is not None:
                return prepared
        return self._prepare_newmark(model, load_scale)

    def _classical(self, model: Model):
        """(w, Φ, modal damping diag, M, C, K) when the damping is classical and the path
        allows the modal coordinates, else (w, Φ, None, M, C, K)."""
        d = model.damping
        if self.path != "dense" and not any(s.c for s in model.springs):
            M = np.diag(model.mass_diagonal())
            K = model.stiffness_damping()[0]
            w, phi = undamped_modes(M, K)
            cq = 2.0 * (d.modal_zeta or 0.0) * w + d.rayleigh_alpha + d.rayleigh_beta * w**2
            return w, phi, cq, M, None, K
        M, C, K = model.matrices()
        w, phi = undamped_modes(M, K)
        if self.path == "dense":
            return w, phi, None, M, C, K
        Cq = phi.T @ C @ phi
        diag = np.diag(Cq).copy()
        off = Cq - np.diag(diag)
        ref = max(float(np.max(np.abs(diag), initial=0.0)), 1e-300)
        classical = float(np.max(np.abs(off), initial=0.0)) <= CLASSICAL_TOL * ref
        if self.path == "modal" and not classical:
            raise ValueError("path 'modal' needs classical damping (Φᵀ C Φ diagonal)")
        return w, phi, (diag if classical else None), M, C, K

    def _prepare_exact(self, model: Model, load_scale: float) -> _Arrays | None:
        """Kernel inputs of :func:`tbmcal.kernels.exact.exact_run` (None: complex modes too
        ill-conditioned, take Newmark dense instead)."""
        B = load_matrix(model, self.loads, load_scale)
        S, kind, D = output_matrices(model, self.sensors, self.loads)
        nl = model.nonlinear_springs()
        dt, n_sub = model.dt, self.input_substeps
        h = dt / n_sub
        w, phi, cq, M, C, K = self._classical(model)
        G = nl.gauges
        nn = G.shape[0]
        acc, vel, dis = kind == 0, kind == 1, kind == 2
        common = dict(
            kind=kind,
            nl_k=nl.k,
            nl_eps=nl.eps,
            nl_omega=nl.omega,
            nl_phase=nl.phase,
            nl_b=nl.backlash,
            limit_exceeded=False,
        )
        if cq is not None:  # classical: modes (q, q̇), one force per block
            keep = slice(None)
            if self.max_mode_hz is not None:
                keep = w / (2 * np.pi) <= self.max_mode_hz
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
            return _Arrays("modal", _compact_nonlinear(args), "exact")
        return self._prepare_complex(w, phi, C, B, S, kind, D, G, common, h, dt, n_sub)

    def _prepare_complex(self, w, phi, C, B, S, kind, D, G, common, h, dt, n_sub):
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
        if self.max_mode_hz is not None:
            keep = w / (2 * np.pi) <= self.max_mode_hz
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
        return _Arrays("dense", _compact_nonlinear(args), "exact")

    def _prepare_newmark(self, model: Model, load_scale: float) -> _Arrays:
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

    def _run_exact(self, prepared: list[_Arrays], path: str, y, status) -> list[SimulationResult]:
        """One call of :func:`tbmcal.kernels.exact.exact_run_batch` for every set."""
        _pad_blocks(prepared)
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


def _coupled_groups(adjacent: np.ndarray) -> list[np.ndarray]:
    """The connected components (index arrays, ascending) of a symmetric boolean matrix."""
    from scipy.sparse.csgraph import connected_components

    n, labels = connected_components(adjacent, directed=False)
    return [np.flatnonzero(labels == k) for k in range(n)]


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


def _pad_blocks(prepared: list[_Arrays]) -> None:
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
