"""What both integrators' preparations share: the kernel inputs of a parameter set, and
whether its damping is classical (the modal coordinates) or not."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.modal import undamped_modes
from ..model.model import Model, NonlinearSprings

#: off-diagonal modal damping below this × the largest diagonal term counts as classical
CLASSICAL_TOL = 1e-8


@dataclass
class KernelArgs:
    """Kernel inputs of one parameter set: the path (modal or dense), the arrays by the
    kernel's argument names, and the integrator they are for."""

    path: str
    args: dict = field(default_factory=dict)
    integrator: str = "newmark"


def spring_args(kind: np.ndarray, nl: NonlinearSprings) -> dict:
    """The kernel inputs both integrators take alike: the sensors' kinds and the nonlinear
    springs' k (N/m), mesh variation eps, omega (rad/s), phase (rad) and backlash (m)."""
    return dict(kind=kind, nl_k=nl.k, nl_eps=nl.eps, nl_omega=nl.omega, nl_phase=nl.phase,
                nl_b=nl.backlash)  # fmt: skip


def classical_modes(model: Model, path: str):
    """(w, Φ, modal damping diag, M, C, K) when the damping is classical and ``path`` (auto,
    modal, dense) allows the modal coordinates, else (w, Φ, None, M, C, K); C is None when
    there are no spring dampers (modal ζ and Rayleigh only: Φᵀ C Φ = diag(2ζω + α + βω²))."""
    d = model.damping
    if path != "dense" and not any(s.c for s in model.springs):
        M = np.diag(model.mass_diagonal())
        K = model.stiffness_damping()[0]
        w, phi = undamped_modes(M, K)
        cq = 2.0 * (d.modal_zeta or 0.0) * w + d.rayleigh_alpha + d.rayleigh_beta * w**2
        return w, phi, cq, M, None, K
    M, C, K = model.matrices()
    w, phi = undamped_modes(M, K)
    if path == "dense":
        return w, phi, None, M, C, K
    Cq = phi.T @ C @ phi
    diag = np.diag(Cq).copy()
    off = Cq - np.diag(diag)
    ref = max(float(np.max(np.abs(diag), initial=0.0)), 1e-300)
    classical = float(np.max(np.abs(off), initial=0.0)) <= CLASSICAL_TOL * ref
    if path == "modal" and not classical:
        raise ValueError("path 'modal' needs classical damping (Φᵀ C Φ diagonal)")
    return w, phi, (diag if classical else None), M, C, K
