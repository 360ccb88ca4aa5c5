"""Modal analysis: natural frequencies, mass-normalised mode shapes, energy shares."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .model import Model


def undamped_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circular frequencies ω (rad/s, ascending) and mass-normalised shapes Φ (Φᵀ M Φ = I).

    M must be diagonal (lumped masses). Tiny negative eigenvalues of rigid-body modes are
    clipped to 0.
    """
    m = np.diag(M)
    s = 1.0 / np.sqrt(m)
    w2, v = np.linalg.eigh(K * np.outer(s, s))
    w2 = np.where(w2 < 0, 0.0, w2)
    return np.sqrt(w2), v * s[:, None]


@dataclass(frozen=True)
class Modes:
    """Result of :func:`modal_analysis` (n modes of an n-DOF model)."""

    dof_names: tuple[str, ...]
    frequencies_hz: np.ndarray  # (n,)
    shapes: np.ndarray  # (n_dofs, n) mass-normalised
    damping_ratios: np.ndarray  # (n,) diagonal of Φᵀ C Φ / 2ω (classical part)
    kinetic_shares: dict[str, np.ndarray]  # body -> (n,) share of modal kinetic energy
    strain_shares: dict[str, np.ndarray]  # spring -> (n,) share of modal strain energy
    dominant_dof: tuple[str, ...]

    def table(self) -> list[dict]:
        """One dict per mode: index, frequency_hz, damping_ratio, dominant_dof, shares."""
        rows = []
        for j, f in enumerate(self.frequencies_hz):
            kin = {b: float(v[j]) for b, v in self.kinetic_shares.items()}
            strain = {s: float(v[j]) for s, v in self.strain_shares.items()}
            rows.append(
                {
                    "index": j + 1,
                    "frequency_hz": float(f),
                    "damping_ratio": float(self.damping_ratios[j]),
                    "dominant_dof": self.dominant_dof[j],
                    "dominant_body": max(kin, key=kin.get),
                    "dominant_spring": max(strain, key=strain.get) if strain else None,
                    "kinetic_energy_shares": kin,
                    "strain_energy_shares": strain,
                }
            )
        return rows


def modal_analysis(model: Model) -> Modes:
    """Modes of the linearised model (nominal mesh stiffness, backlash closed)."""
    M, C, K = model.matrices()
    w, phi = undamped_modes(M, K)
    m = np.diag(M)
    kin_dof = m[:, None] * phi**2  # columns sum to 1 (mass-normalised)
    names = model.dof_names
    kinetic: dict[str, np.ndarray] = {}
    start = 0
    for b in model.bodies:
        kinetic[b.name] = kin_dof[start : start + len(b.dofs)].sum(axis=0)
        start += len(b.dofs)
    G = model.gauge_matrix()
    k = np.array([s.k for s in model.springs])
    strain = k[:, None] * (G @ phi) ** 2
    total = strain.sum(axis=0)
    total = np.where(total > 0, total, 1.0)
    strain_shares = {s.name: strain[i] / total for i, s in enumerate(model.springs)}
    cdiag = np.einsum("ij,ik,kj->j", phi, C, phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(w > 0, cdiag / (2 * w), 0.0)
    dominant = tuple(names[i] for i in np.argmax(kin_dof, axis=0))
    return Modes(names, w / (2 * np.pi), phi, zeta, kinetic, strain_shares, dominant)
