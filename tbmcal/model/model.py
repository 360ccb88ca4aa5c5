"""The lumped-parameter model: rigid bodies joined by springs, assembled into M, C, K.

A DOF is ``body.direction`` with directions x, y, z (translations, m) and rx, ry, rz (rotations,
rad); ``ground`` is fixed. A spring has a gauge, a linear map from the DOFs to its deformation
(``between: [a, b]`` is the gauge ``{a: 1, b: -1}``); its force k·δ + c·δ̇ acts on every DOF
through the same gauge, so K = Σ k g gᵀ and C = Σ c g gᵀ. A spring may have a backlash (half
clearance b, m) and a time-varying mesh stiffness k(t) = k·(1 + eps·cos(2π f t + phase)) with a
mesh error e(t) = Σ A·sin(2π f t + phase) entering the deformation as δ = g·u − e(t); such springs
contribute their nominal k to the linear K and the difference to the nonlinear path.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

TRANSLATIONS = ("x", "y", "z")
ROTATIONS = ("rx", "ry", "rz")
DIRECTIONS = TRANSLATIONS + ROTATIONS
GROUND = "ground"
#: time integrators (``model.integrator``): exact first-order-hold discretisation (default) or
#: Newmark-β with ``model.newmark: {beta, gamma}``
INTEGRATORS = ("exact", "newmark")


@dataclass(frozen=True)
class Body:
    """A rigid body: mass (kg), inertias about its axes (kg·m²) and the DOFs it has."""

    name: str
    mass: float
    inertia: Mapping[str, float]
    dofs: tuple[str, ...]

    def dof_mass(self, direction: str) -> float:
        return self.mass if direction in TRANSLATIONS else float(self.inertia[direction])


@dataclass(frozen=True)
class MeshError:
    """One sinusoidal mesh-error component: amplitude (m), frequency (Hz), phase (deg)."""

    amplitude: float
    frequency_hz: float
    phase_deg: float = 0.0


@dataclass(frozen=True)
class Mesh:
    """Time-varying mesh stiffness k(t) = k·(1 + eps·cos(2π f t + phase)) and mesh errors."""

    eps: float = 0.0
    frequency_hz: float = 0.0
    phase_deg: float = 0.0
    errors: tuple[MeshError, ...] = ()


@dataclass(frozen=True)
class Spring:
    """A spring-damper on a gauge (deformation = Σ coefficient × DOF): k in N/m, c in N·s/m.

    For a rotational DOF the coefficient carries metres so that the deformation is a length;
    a spring between two rotations has k in N·m/rad.
    """

    name: str
    gauge: Mapping[str, float]
    k: float
    c: float = 0.0
    backlash: float | None = None
    mesh: Mesh | None = None

    @property
    def nonlinear(self) -> bool:
        """True for springs that need the nonlinear (implicit) path."""
        return self.backlash is not None or (self.mesh is not None and self.mesh.eps != 0.0)

    @property
    def has_error(self) -> bool:
        return self.mesh is not None and bool(self.mesh.errors)


@dataclass(frozen=True)
class Damping:
    """Global damping added to the springs' own c: Rayleigh (C += αM + βK) or modal ζ."""

    rayleigh_alpha: float = 0.0
    rayleigh_beta: float = 0.0
    modal_zeta: float | None = None


@dataclass(frozen=True)
class NonlinearSprings:
    """The nonlinear springs as arrays for the kernels (n_nl springs, n DOFs)."""

    names: tuple[str, ...]
    gauges: np.ndarray  # (n_nl, n)
    k: np.ndarray  # nominal stiffness, N/m
    eps: np.ndarray
    omega: np.ndarray  # mesh circular frequency, rad/s
    phase: np.ndarray  # rad
    backlash: np.ndarray  # half clearance, m (0 for none)
    errors: tuple[tuple[MeshError, ...], ...]

    @property
    def count(self) -> int:
        return len(self.names)

    def error_series(self, t: np.ndarray) -> np.ndarray:
        """Mesh error e_j(t) (n_nl, len(t)) in m."""
        e = np.zeros((self.count, t.size))
        for j, comps in enumerate(self.errors):
            for c in comps:
                e[j] += c.amplitude * np.sin(
                    2 * np.pi * c.frequency_hz * t + np.radians(c.phase_deg)
                )
        return e


@dataclass(frozen=True)
class Model:
    """A validated lumped-parameter model. Build one with :func:`tbmcal.model.build_model`."""

    bodies: tuple[Body, ...]
    springs: tuple[Spring, ...]
    damping: Damping = field(default_factory=Damping)
    dt: float = 0.005
    beta: float = 0.25
    gamma: float = 0.5
    duration_s: float | None = None
    template: str | None = None
    parameters: Mapping[str, Any] = field(default_factory=dict)
    integrator: str = "exact"

    # -- DOFs -------------------------------------------------------------------------------
    # The DOFs and the spring gauges (the structure) never change in values.apply, which hands
    # this cache on: a calibration's thousands of models share one.
    @cached_property
    def _structure(self) -> tuple[tuple[str, ...], dict[str, int], np.ndarray]:
        names = tuple(f"{b.name}.{d}" for b in self.bodies for d in b.dofs)
        idx = {name: i for i, name in enumerate(names)}
        G = np.zeros((len(self.springs), len(names)))
        for i, s in enumerate(self.springs):
            G[i] = self._gauge_row(s.gauge, idx)
        G.setflags(write=False)
        return names, idx, G

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self._structure[0]

    @property
    def n_dofs(self) -> int:
        return len(self._structure[0])

    def dof_index(self) -> dict[str, int]:
        return dict(self._structure[1])

    def gauge_vector(self, gauge: Mapping[str, float]) -> np.ndarray:
        """The row vector g (n,) of a gauge {dof: coefficient}; ground terms drop out."""
        return self._gauge_row(gauge, self.dof_index())

    def _gauge_row(self, gauge: Mapping[str, float], idx: Mapping[str, int]) -> np.ndarray:
        g = np.zeros(len(idx))
        for dof, coef in gauge.items():
            if dof != GROUND:
                g[idx[dof]] += coef
        return g

    def spring(self, name: str) -> Spring:
        for s in self.springs:
            if s.name == name:
                return s
        raise KeyError(name)

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    # -- matrices ---------------------------------------------------------------------------
    def mass_diagonal(self) -> np.ndarray:
        """Diagonal of M (kg or kg·m²)."""
        return np.array([b.dof_mass(d) for b in self.bodies for d in b.dofs], dtype=float)

    def gauge_matrix(self) -> np.ndarray:
        """G (n_springs, n): one gauge row per spring (read-only)."""
        return self._structure[2]

    def stiffness_damping(self) -> tuple[np.ndarray, np.ndarray]:
        """K and the springs' own C (no global damping), nominal k for nonlinear springs."""
        G = self.gauge_matrix()
        k = np.array([s.k for s in self.springs], dtype=float)
        c = np.array([s.c for s in self.springs], dtype=float)
        return (G.T * k) @ G, (G.T * c) @ G

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, C, K (SI) of the linearised model (nominal mesh stiffness, no backlash).

        C holds the springs' c, plus Rayleigh αM + βK, plus modal damping
        C = M Φ diag(2ζω) Φᵀ M (mass-normalised Φ of the undamped model) when modal_zeta is set.
        """
        M = np.diag(self.mass_diagonal())
        K, C = self.stiffness_damping()
        d = self.damping
        if d.rayleigh_alpha or d.rayleigh_beta:
            C = C + d.rayleigh_alpha * M + d.rayleigh_beta * K
        if d.modal_zeta:
            from .modal import undamped_modes

            w, phi = undamped_modes(M, K)
            MPhi = M @ phi
            C = C + (MPhi * (2.0 * d.modal_zeta * w)) @ MPhi.T
        return M, C, K

    def nonlinear_springs(self) -> NonlinearSprings:
        """The springs the kernels treat implicitly: backlash, varying mesh k or a mesh error."""
        nl = [s for s in self.springs if s.nonlinear or s.has_error]
        n = self.n_dofs
        G = np.zeros((len(nl), n))
        idx = self.dof_index()
        for j, s in enumerate(nl):
            G[j] = self._gauge_row(s.gauge, idx)
        mesh = [s.mesh or Mesh() for s in nl]
        return NonlinearSprings(
            names=tuple(s.name for s in nl),
            gauges=G,
            k=np.array([s.k for s in nl], dtype=float),
            eps=np.array([m.eps for m in mesh], dtype=float),
            omega=np.array([2 * np.pi * m.frequency_hz for m in mesh], dtype=float),
            phase=np.radians([m.phase_deg for m in mesh]).astype(float),
            backlash=np.array([s.backlash or 0.0 for s in nl], dtype=float),
            errors=tuple(m.errors for m in mesh),
        )

    @property
    def is_nonlinear(self) -> bool:
        return any(s.nonlinear or s.has_error for s in self.springs)
