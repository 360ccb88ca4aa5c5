"""Shared helpers for the integrator tests: small models and closed-form responses."""

from __future__ import annotations

import types

import numpy as np
import pytest

from tbmcal.model import build_model


@pytest.fixture(scope="session")
def h():
    """This module's helpers, so that tests call them as ``h.sdof(...)`` (taken from globals():
    several test folders have a conftest, so sys.modules["conftest"] may be another one)."""
    return types.SimpleNamespace(**{k: v for k, v in globals().items() if not k.startswith("_")})


def sdof(m=2.0, k=800.0, c=0.0, dt=1e-3, beta=0.25, gamma=0.5, integrator="exact", **spring):
    """A one-DOF oscillator a.x on a spring to ground (beta, gamma: with integrator newmark)."""
    spec = {
        "bodies": [{"name": "a", "mass": m, "dofs": ["x"]}],
        "springs": [{"name": "k1", "between": ["a.x", "ground"], "k": k, "c": c, **spring}],
        "dt": dt,
        "integrator": integrator,
    }
    if integrator == "newmark":
        spec["newmark"] = {"beta": beta, "gamma": gamma}
    return build_model(spec)


def two_dof(m1=3.0, m2=1.0, k1=3000.0, k2=1000.0, dt=1e-3, damping=None):
    """ground –k1– a –k2– b, both along x."""
    spec = {
        "bodies": [
            {"name": "a", "mass": m1, "dofs": ["x"]},
            {"name": "b", "mass": m2, "dofs": ["x"]},
        ],
        "springs": [
            {"name": "k1", "between": ["a.x", "ground"], "k": k1},
            {"name": "k2", "between": ["b.x", "a.x"], "k": k2},
        ],
        "dt": dt,
    }
    if damping:
        spec["damping"] = damping
    return build_model(spec)


def two_dof_modes(m1, m2, k1, k2):
    """Closed-form ω (ascending) and mass-normalised shapes (columns) of :func:`two_dof`."""
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    disc = np.sqrt(b * b - 4 * a * c)
    w2 = np.array([(-b - disc) / (2 * a), (-b + disc) / (2 * a)])
    shapes = np.array([[1.0, 1.0], (k1 + k2 - w2 * m1) / k2])
    norm = np.sqrt(m1 * shapes[0] ** 2 + m2 * shapes[1] ** 2)
    return np.sqrt(w2), shapes / norm


def step_response(t, w, zeta, static):
    """Response from rest to a constant load applied at t = 0 (free vibration about static)."""
    wd = w * np.sqrt(1 - zeta**2)
    env = np.exp(-zeta * w * t)
    return static * (1 - env * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))


def harmonic_response(t, w, zeta, k, p0, omega):
    """Response from rest to p0·sin(Ω t), transient included (Chopra eq. 3.2.2–3.2.4)."""
    r = omega / w
    den = (1 - r**2) ** 2 + (2 * zeta * r) ** 2
    cs = p0 / k * (1 - r**2) / den
    cc = p0 / k * (-2 * zeta * r) / den
    wd = w * np.sqrt(1 - zeta**2)
    a = -cc
    b = (zeta * w * a - omega * cs) / wd
    tr = np.exp(-zeta * w * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))
    return tr + cs * np.sin(omega * t) + cc * np.cos(omega * t)


def period_error_bound(w, dt, duration, amplitude):
    """Bound on Newmark's (average acceleration) error from its period elongation (ω dt)²/12."""
    return 2.0 * w * duration * (w * dt) ** 2 / 12.0 * amplitude


def chain_spec(n=6, damping=None, dt=2e-3, extra_springs=()):
    """A 3-D chain of ``n`` bodies (x, y, rz) with cross-coupling gauges, for path tests."""
    rng = np.random.default_rng(7)
    bodies, springs = [], []
    for i in range(n):
        bodies.append(
            {"name": f"b{i}", "mass": float(rng.uniform(1, 4)),
             "inertia": {"rz": float(rng.uniform(0.2, 0.8))}, "dofs": ["x", "y", "rz"]}
        )  # fmt: skip
        prev = f"b{i - 1}" if i else "ground"
        for d in ("x", "y", "rz"):
            other = f"{prev}.{d}" if i else "ground"
            springs.append(
                {"name": f"k{i}{d}", "between": [f"b{i}.{d}", other],
                 "k": float(rng.uniform(2e3, 8e3))}
            )  # fmt: skip
        springs.append(
            {"name": f"g{i}", "gauge": {f"b{i}.x": 1.0, f"b{i}.rz": 0.3, f"b{i}.y": -0.2},
             "k": float(rng.uniform(5e2, 2e3))}
        )  # fmt: skip
    springs += list(extra_springs)
    spec = {"bodies": bodies, "springs": springs, "dt": dt}
    if damping:
        spec["damping"] = damping
    return spec
