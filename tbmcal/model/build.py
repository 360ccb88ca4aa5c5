"""Build a :class:`Model` from the config's ``model:`` section, validating every key."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._validate import as_float, as_str, check_keys, suggestion
from ..exceptions import ConfigError, RigidBodyModeWarning
from .model import (
    DIRECTIONS,
    GROUND,
    INTEGRATORS,
    ROTATIONS,
    Body,
    Damping,
    Mesh,
    MeshError,
    Model,
    Spring,
)

MODEL_KEYS = (
    "template",
    "parameters",
    "bodies",
    "springs",
    "damping",
    "dt",
    "newmark",
    "integrator",
    "duration_s",
)
BODY_KEYS = ("name", "mass", "inertia", "dofs")
SPRING_KEYS = ("name", "between", "gauge", "k", "c", "backlash", "mesh")
MESH_KEYS = ("eps", "frequency_hz", "phase_deg", "errors")
MESH_ERROR_KEYS = ("amplitude", "frequency_hz", "phase_deg")


def build_model(spec: Mapping[str, Any], *, key: str = "model", check: bool = True) -> Model:
    """Validate ``spec`` (the ``model:`` mapping) and return a :class:`Model`.

    A ``template`` is expanded to the explicit form first (its ``parameters`` overriding the
    template's defaults). With ``check`` a DOF without a stiffness path to ground raises a
    :class:`RigidBodyModeWarning`.
    """
    check_keys(spec, key, MODEL_KEYS)
    template = spec.get("template")
    parameters = dict(spec.get("parameters") or {})
    if template is not None:
        from . import templates

        if "bodies" in spec or "springs" in spec:
            raise ConfigError(
                "give either a template or explicit bodies/springs, not both", key=key
            )
        explicit = templates.expand(as_str(template, f"{key}.template"), parameters, key=key)
        spec = {
            **explicit,
            **{k: v for k, v in spec.items() if k not in ("template", "parameters")},
        }
        if "damping" not in spec and "damping" in explicit:
            spec["damping"] = explicit["damping"]
    elif parameters:
        raise ConfigError("'parameters' needs a 'template'", key=f"{key}.parameters")
    if "bodies" not in spec:
        raise ConfigError("missing 'bodies' (or a 'template')", key=key)

    bodies = _bodies(spec["bodies"], f"{key}.bodies")
    dofs = {f"{b.name}.{d}" for b in bodies for d in b.dofs}
    springs = _springs(spec.get("springs") or [], f"{key}.springs", bodies, dofs)
    damping = _damping(spec.get("damping"), f"{key}.damping")
    dt = as_float(spec.get("dt", 0.005), f"{key}.dt", positive=True)
    nm = spec.get("newmark") or {}
    check_keys(nm, f"{key}.newmark", ("beta", "gamma"))
    beta = as_float(nm.get("beta", 0.25), f"{key}.newmark.beta", nonnegative=True)
    gamma = as_float(nm.get("gamma", 0.5), f"{key}.newmark.gamma", positive=True)
    if beta > 0.5 or gamma < 0.5:
        raise ConfigError(
            f"need 0 <= beta <= 0.5 and gamma >= 0.5 (found beta={beta}, gamma={gamma}); "
            "gamma < 0.5 adds negative numerical damping",
            key=f"{key}.newmark",
        )
    integrator = as_str(spec.get("integrator", "exact"), f"{key}.integrator")
    if integrator not in INTEGRATORS:
        raise ConfigError(
            f"unknown integrator '{integrator}'; {suggestion(integrator, INTEGRATORS)}",
            key=f"{key}.integrator",
        )
    if spec.get("newmark") is not None and integrator != "newmark":
        raise ConfigError(
            f"beta and gamma apply to integrator newmark, and the integrator is {integrator}"
            f"{' (the default)' if 'integrator' not in spec else ''}: add integrator: newmark "
            "to use them, or remove this key",
            key=f"{key}.newmark",
        )
    duration = spec.get("duration_s")
    if duration is not None:
        duration = as_float(duration, f"{key}.duration_s", positive=True)
    model = Model(
        bodies=tuple(bodies),
        springs=tuple(springs),
        damping=damping,
        dt=dt,
        beta=beta,
        gamma=gamma,
        duration_s=duration,
        template=template,
        parameters=parameters,
        integrator=integrator,
    )
    if check:
        warn_rigid_body_modes(model)
    return model


def _bodies(items: Any, key: str) -> list[Body]:
    if not isinstance(items, list) or not items:
        raise ConfigError("expected a non-empty list of bodies", key=key)
    bodies: list[Body] = []
    seen: set[str] = set()
    for i, b in enumerate(items):
        k = f"{key}[{i}]"
        check_keys(b, k, BODY_KEYS, required=("name", "mass", "dofs"))
        name = as_str(b["name"], f"{k}.name")
        if name == GROUND or "." in name:
            raise ConfigError(
                f"invalid body name '{name}' ('ground' is reserved, no dots)", key=f"{k}.name"
            )
        if name in seen:
            raise ConfigError(f"duplicate body name '{name}'", key=f"{k}.name")
        seen.add(name)
        mass = as_float(b["mass"], f"{k}.mass")
        if mass <= 0:
            raise ConfigError(f"mass must be > 0 kg, found {b['mass']!r}", key=f"{k}.mass")
        dofs = b["dofs"]
        if not isinstance(dofs, list) or not dofs:
            raise ConfigError("expected a non-empty list of directions", key=f"{k}.dofs")
        for d in dofs:
            if d not in DIRECTIONS:
                raise ConfigError(
                    f"unknown direction '{d}'; {suggestion(str(d), DIRECTIONS)}", key=f"{k}.dofs"
                )
        if len(set(dofs)) != len(dofs):
            raise ConfigError("repeated direction", key=f"{k}.dofs")
        inertia_in = b.get("inertia") or {}
        check_keys(inertia_in, f"{k}.inertia", ROTATIONS)
        inertia = {}
        for d in ROTATIONS:
            if d in inertia_in:
                inertia[d] = as_float(inertia_in[d], f"{k}.inertia.{d}")
        for d in dofs:
            if d in ROTATIONS and inertia.get(d, 0.0) <= 0:
                raise ConfigError(
                    f"rotational DOF '{d}' needs an inertia > 0 kg·m² "
                    f"(found {inertia_in.get(d)!r})",
                    key=f"{k}.inertia.{d}",
                )
        bodies.append(Body(name=name, mass=mass, inertia=inertia, dofs=tuple(dofs)))
    return bodies


def _dof(ref: Any, key: str, bodies: list[Body], dofs: set[str]) -> str:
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


def _springs(items: Any, key: str, bodies: list[Body], dofs: set[str]) -> list[Spring]:
    if not isinstance(items, list):
        raise ConfigError("expected a list of springs", key=key)
    springs: list[Spring] = []
    seen: set[str] = set()
    for i, s in enumerate(items):
        k = f"{key}[{i}]"
        check_keys(s, k, SPRING_KEYS, required=("name", "k"))
        name = as_str(s["name"], f"{k}.name")
        if name in seen:
            raise ConfigError(f"duplicate spring name '{name}'", key=f"{k}.name")
        seen.add(name)
        if ("between" in s) == ("gauge" in s):
            raise ConfigError("give exactly one of 'between' or 'gauge'", key=k)
        if "between" in s:
            pair = s["between"]
            if not isinstance(pair, list) or len(pair) != 2:
                raise ConfigError(f"expected [dof_a, dof_b], found {pair!r}", key=f"{k}.between")
            a = _dof(pair[0], f"{k}.between[0]", bodies, dofs)
            b = _dof(pair[1], f"{k}.between[1]", bodies, dofs)
            if a == b:
                raise ConfigError(f"a spring between '{a}' and itself", key=f"{k}.between")
            gauge = {d: c for d, c in ((a, 1.0), (b, -1.0)) if d != GROUND}
        else:
            g = s["gauge"]
            if not isinstance(g, Mapping) or not g:
                raise ConfigError("expected a mapping {dof: coefficient}", key=f"{k}.gauge")
            gauge = {}
            for dof, coef in g.items():
                d = _dof(dof, f"{k}.gauge.{dof}", bodies, dofs)
                if d != GROUND:
                    gauge[d] = gauge.get(d, 0.0) + as_float(coef, f"{k}.gauge.{dof}")
        if not any(c != 0.0 for c in gauge.values()):
            raise ConfigError(
                "the gauge is all zero (the spring would do nothing)",
                key=f"{k}.gauge" if "gauge" in s else f"{k}.between",
            )
        kk = as_float(s["k"], f"{k}.k", nonnegative=True)
        c = as_float(s.get("c", 0.0), f"{k}.c", nonnegative=True)
        backlash = s.get("backlash")
        if backlash is not None:
            backlash = as_float(backlash, f"{k}.backlash", nonnegative=True)
        mesh = _mesh(s.get("mesh"), f"{k}.mesh")
        springs.append(Spring(name, gauge, kk, c, backlash, mesh))
    return springs


def _mesh(m: Any, key: str) -> Mesh | None:
    if m is None:
        return None
    check_keys(m, key, MESH_KEYS)
    eps = as_float(m.get("eps", 0.0), f"{key}.eps", nonnegative=True)
    if eps >= 1.0:
        raise ConfigError(
            f"eps must be < 1 (stiffness stays positive), found {eps}", key=f"{key}.eps"
        )
    f = as_float(m.get("frequency_hz", 0.0), f"{key}.frequency_hz", nonnegative=True)
    if eps > 0 and f == 0:
        raise ConfigError(
            "a varying mesh stiffness needs frequency_hz > 0", key=f"{key}.frequency_hz"
        )
    phase = as_float(m.get("phase_deg", 0.0), f"{key}.phase_deg")
    errors = []
    for i, e in enumerate(m.get("errors") or []):
        ek = f"{key}.errors[{i}]"
        check_keys(e, ek, MESH_ERROR_KEYS, required=("amplitude", "frequency_hz"))
        errors.append(
            MeshError(
                as_float(e["amplitude"], f"{ek}.amplitude"),
                as_float(e["frequency_hz"], f"{ek}.frequency_hz", nonnegative=True),
                as_float(e.get("phase_deg", 0.0), f"{ek}.phase_deg"),
            )
        )
    return Mesh(eps, f, phase, tuple(errors))


def _damping(d: Any, key: str) -> Damping:
    if d is None:
        return Damping()
    check_keys(d, key, ("rayleigh", "modal_zeta"))
    alpha = beta = 0.0
    if "rayleigh" in d:
        r = d["rayleigh"]
        check_keys(r, f"{key}.rayleigh", ("alpha", "beta"))
        alpha = as_float(r.get("alpha", 0.0), f"{key}.rayleigh.alpha", nonnegative=True)
        beta = as_float(r.get("beta", 0.0), f"{key}.rayleigh.beta", nonnegative=True)
    zeta = None
    if "modal_zeta" in d:
        zeta = as_float(d["modal_zeta"], f"{key}.modal_zeta", nonnegative=True)
        if zeta >= 1.0:
            raise ConfigError(f"modal_zeta must be < 1, found {zeta}", key=f"{key}.modal_zeta")
    return Damping(alpha, beta, zeta)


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
