"""Build a :class:`Model` from the config's ``model:`` section (read by :mod:`.model_spec`)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._validate import as_float, suggestion
from ..exceptions import ConfigError, RigidBodyModeWarning
from .model import DIRECTIONS, GROUND, Body, Damping, Mesh, MeshError, Model, Spring
from .model_spec import DampingSpec, NewmarkSpec, SpringSpec, read_model


def build_model(spec: Mapping[str, Any], *, key: str = "model", check: bool = True) -> Model:
    """Read ``spec`` (the ``model:`` mapping, :func:`.model_spec.read_model`) and return a
    :class:`Model`.

    A ``template`` is expanded to the explicit form first (its ``parameters`` overriding the
    template's defaults). With ``check`` a DOF without a stiffness path to ground raises a
    :class:`RigidBodyModeWarning`.
    """
    ms = read_model(spec, key)
    bodies = tuple(
        Body(name=b.name, mass=b.mass, inertia=dict(b.inertia), dofs=b.dofs)
        for b in ms.bodies or ()
    )
    dofs = {f"{b.name}.{d}" for b in bodies for d in b.dofs}
    springs = tuple(
        _spring(s, f"{key}.springs[{i}]", bodies, dofs) for i, s in enumerate(ms.springs or ())
    )
    d = ms.damping or DampingSpec()
    newmark = ms.newmark or NewmarkSpec()
    model = Model(
        bodies=bodies,
        springs=springs,
        damping=Damping(d.rayleigh.alpha, d.rayleigh.beta, d.modal_zeta),
        dt=ms.dt,
        beta=newmark.beta,
        gamma=newmark.gamma,
        duration_s=ms.duration_s,
        template=ms.template,
        parameters=dict(ms.parameters),
        integrator=ms.integrator or "exact",
    )
    if check:
        warn_rigid_body_modes(model)
    return model


def _dof(ref: Any, key: str, bodies: Sequence[Body], dofs: set[str]) -> str:
    if ref == GROUND:
        return GROUND
    if not isinstance(ref, str) or "." not in ref:
        raise ConfigError(f"expected 'body.direction' or 'ground', found {ref!r}", key=key)
    body, direction = ref.split(".", 1)
    names = [b.name for b in bodies]
    if body not in names:
        raise ConfigError(f"unknown body '{body}'; {suggestion(body, names)}", key=key)
    if ref not in dofs:
        has = next(b.dofs for b in bodies if b.name == body)
        if direction not in DIRECTIONS:
            hint = suggestion(direction, DIRECTIONS)
            raise ConfigError(f"unknown direction '{direction}'; {hint}", key=key)
        raise ConfigError(
            f"body '{body}' has no DOF '{direction}' (it has {', '.join(has)})", key=key
        )
    return ref


def model_gauge(
    model: Model, dof: Any, gauge: Mapping[Any, Any] | None, key: str
) -> dict[str, float]:
    """The {DOF: coefficient} of a config entry on ``model``: its ``dof`` (coefficient 1) or
    its ``gauge`` {dof: coefficient}; each DOF checked (body, direction, or ``ground``), errors
    naming ``key.dof`` / ``key.gauge.DOF``."""
    bodies, dofs = list(model.bodies), set(model.dof_names)
    if dof is not None:
        return {_dof(dof, f"{key}.dof", bodies, dofs): 1.0}
    return {
        _dof(d, f"{key}.gauge.{d}", bodies, dofs): as_float(c, f"{key}.gauge.{d}")
        for d, c in (gauge or {}).items()
    }


def _spring(s: SpringSpec, key: str, bodies: Sequence[Body], dofs: set[str]) -> Spring:
    """The spring of ``s`` at ``key``, its DOF references checked against the bodies."""
    if s.between is not None:
        a = _dof(s.between[0], f"{key}.between[0]", bodies, dofs)
        b = _dof(s.between[1], f"{key}.between[1]", bodies, dofs)
        if a == b:
            raise ConfigError(f"a spring between '{a}' and itself", key=f"{key}.between")
        gauge = {d: c for d, c in ((a, 1.0), (b, -1.0)) if d != GROUND}
    else:
        gauge = {}
        for ref, coef in (s.gauge or {}).items():
            d = _dof(ref, f"{key}.gauge.{ref}", bodies, dofs)
            if d != GROUND:
                gauge[d] = gauge.get(d, 0.0) + coef
    if not any(c != 0.0 for c in gauge.values()):
        raise ConfigError(
            "the gauge is all zero (the spring would do nothing)",
            key=f"{key}.between" if s.between is not None else f"{key}.gauge",
        )
    m = s.mesh
    mesh = None
    if m is not None:
        errors = tuple(MeshError(e.amplitude, e.frequency_hz, e.phase_deg) for e in m.errors)
        mesh = Mesh(m.eps, m.frequency_hz, m.phase_deg, errors)
    return Spring(s.name, gauge, s.k, s.c, s.backlash, mesh)


def rigid_body_dofs(model: Model) -> list[list[str]]:
    """DOF groups that move freely: one list of dominant DOFs per zero-stiffness mode.

    Structural: the null space of the springs' gauges with k > 0 (each spring at unit
    stiffness), so a very stiff spring or a very light body does not hide a path to ground
    (that is an ill-conditioned model, :func:`check_conditioning`)."""
    G = model.gauge_matrix()
    k = np.array([s.k for s in model.springs], dtype=float)
    active = G[k > 0] if len(k) else np.zeros((0, model.n_dofs))
    w2, v = np.linalg.eigh(active.T @ active)
    scale = max(float(np.max(np.abs(w2))), 1.0) if w2.size else 1.0
    m = model.mass_diagonal()
    names = model.dof_names
    groups = []
    for j in np.flatnonzero(w2 < 1e-10 * scale):
        share = (np.sqrt(m) * v[:, j]) ** 2
        groups.append([names[i] for i in np.flatnonzero(share > 0.1 * share.max())])
    return groups


#: eigenvalues of M^-1/2 K M^-1/2 below this fraction of the largest cannot be told from zero
_RELATIVE_ZERO = 1e-10


def check_conditioning(model: Model, key: str = "model") -> None:
    """ConfigError when the stiffness-to-mass ratios span so many orders of magnitude that the
    lowest (flexible) modes cannot be told from a rigid-body mode (k = 1e30 N/m, a 1e-30 kg
    body): naming the most extreme value, a likely typo."""
    K, _ = model.stiffness_damping()
    m = model.mass_diagonal()
    w2 = np.linalg.eigvalsh(K / np.sqrt(np.outer(m, m)))
    scale = max(float(np.max(np.abs(w2))), 1.0)
    numeric = int(np.sum(w2 < _RELATIVE_ZERO * scale))
    if numeric <= len(rigid_body_dofs(model)):
        return
    values: list[tuple[str, float, str]] = []
    explicit = model.template is None
    for i, s in enumerate(model.springs):
        if s.k > 0:
            where = f"{key}.springs[{i}].k" if explicit else f"{key} (spring '{s.name}'.k)"
            values.append((where, s.k, "N/m"))
    for i, b in enumerate(model.bodies):
        where = f"{key}.bodies[{i}].mass" if explicit else f"{key} (body '{b.name}'.mass)"
        values.append((where, b.mass, "kg"))
        for d, j in sorted(b.inertia.items()):
            if j and j > 0:
                w = f"{key}.bodies[{i}].inertia.{d}" if explicit else f"{key} (body '{b.name}')"
                values.append((w, float(j), "kg·m²"))
    by_unit: dict[str, list[float]] = {}
    for _, v, u in values:
        by_unit.setdefault(u, []).append(np.log10(v))
    med = {u: float(np.median(x)) for u, x in by_unit.items()}
    # what makes a mode too fast to resolve: a stiffness far above the others, a mass far below
    sign = {"N/m": 1.0, "kg": -1.0, "kg·m²": -1.0}
    where, v, u = max(values, key=lambda t: sign[t[2]] * (np.log10(t[1]) - med[t[2]]))
    others = [10**x for x in by_unit[u]]
    span = np.log10(scale / max(float(np.min(w2[w2 > 0])) if np.any(w2 > 0) else 1e-300, 1e-300))
    raise ConfigError(
        f"the model is numerically ill-conditioned: its stiffness/mass ratios span about "
        f"{span:.0f} orders of magnitude, so its lowest modes cannot be told from a rigid-body "
        f"mode; the most extreme value is {v:g} {u}"
        + ("" if explicit else f" ({where.split(' (', 1)[1]}")
        + f" (the model's values in {u} range "
        f"{min(others):g} .. {max(others):g}); is it mistyped?",
        key=where if explicit else f"{key}.parameters",
    )


def warn_rigid_body_modes(model: Model) -> None:
    check_conditioning(model)
    for group in rigid_body_dofs(model):
        warnings.warn(
            f"no stiffness path to ground for {', '.join(group)}: the model has a "
            "rigid-body (zero-frequency) mode",
            RigidBodyModeWarning,
            stacklevel=3,
        )
