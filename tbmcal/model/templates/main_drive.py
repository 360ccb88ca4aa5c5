"""``tbm_main_drive``: the coupled main drive ([A], [B]; docs/templates.md): the shared
structure (:mod:`._structure`) with the ring gear, N pinions and motors.

Directions and sources: :mod:`._structure`.
"""

from __future__ import annotations

import math
from typing import Any

from ...exceptions import ConfigError
from ...value_rules import Rule
from .. import formulas
from ._common import GROUND, Param, check_positive, dof_masses, prune, spring
from ._structure import POSITIVE_DERIVED, STRUCTURE, damping, explicit, structure
from .reduced import REDUCED_PARAMS, build_reduced  # (their old import path)

NAME = "tbm_main_drive"
DESCRIPTION = (
    "coupled main drive ([A], [B]; docs/templates.md): cutterhead, ring gear, N pinions and "
    "motors, support shell, main beam front and middle, gripper; 56 DOFs for N = 8"
)


def _equally_spaced(v: dict[str, Any]) -> list[float]:
    n = v["n_pinions"]
    return [v["pinion_azimuth_offset_deg"] + 360.0 * i / n for i in range(n)]


def _k_shaft(v: dict[str, Any]) -> float:
    shaft = formulas.shaft_torsion(v["pinion_shaft_diameter_m"], v["pinion_shaft_length_m"])
    return formulas.series(shaft, v["k_reducer"])


P = Param

_DRIVE = [
    P("n_pinions", 8, "-", "drive units (pinion + reducer + motor), [A]", Rule.COUNT),
    P("ring_teeth", 174, "-", "ring gear teeth ([A])", Rule.COUNT),
    P("pinion_teeth", 14, "-", "pinion teeth ([A])", Rule.COUNT),
    P("module_m", 0.022, "m", "gear module ([A])"),
    P("pressure_angle_deg", 20.0, "deg", "pressure angle α ([A])"),
    P("internal_mesh", True, "-", "ring gear with internal teeth ([A])", "bool"),
    P("reducer_ratio", 22.0, "-", "motor : pinion speed ratio ([A])"),
    P("rpm", 5.0, "rev/min", "cutterhead speed, sets the mesh frequency ([A] 4-6)"),
    P(
        "pinion_azimuth_offset_deg",
        22.5,
        "deg",
        "azimuth of pinion 1 from +x toward +y",
        Rule.FINITE,
    ),
    P(
        "pinion_azimuths_deg",
        None,
        "deg",
        "azimuth of every pinion (default equally spaced)",
        "angles",
        derived=_equally_spaced,
    ),
    P("k_mesh", 4.0e9, "N/m", "mean mesh stiffness k_m (est.: ISO 6336 cγ≈20 N/mm/µm, b=0.2)"),
    P("mesh_eps", 0.15, "-", "mesh stiffness variation ε (est.)", Rule.FRACTION),
    P(
        "backlash_m",
        2.5e-4,
        "m",
        "half clearance b along the line of action (est.)",
        Rule.NONNEGATIVE,
    ),
    P(
        "mesh_error_pinion_m",
        2.0e-5,
        "m",
        "pinion run-out error at pinion speed (est.)",
        Rule.NONNEGATIVE,
    ),
    P(
        "mesh_error_ring_m",
        3.0e-5,
        "m",
        "ring run-out error at ring speed (est.)",
        Rule.NONNEGATIVE,
    ),
    P(
        "mesh_error_profile_m",
        5.0e-6,
        "m",
        "profile error at the mesh frequency (est.)",
        Rule.NONNEGATIVE,
    ),
    P("zeta_mesh", 0.05, "-", "mesh damping ratio (est.)", Rule.NONNEGATIVE),
    P("k_ch_ring", 5.0e9, "N/m", "cutterhead ↔ ring gear bolted flange, x and y (est.)"),
    P("k_ch_ring_rz", 5.0e10, "N·m/rad", "cutterhead ↔ ring gear flange torsion (est.)"),
    P("k_pinion_bearing", 2.0e9, "N/m", "pinion bearings in the shell, x and y (est.)"),
    P("pinion_shaft_diameter_m", 0.2, "m", "pinion shaft diameter (est.)"),
    P("pinion_shaft_length_m", 0.6, "m", "pinion shaft free length (est.)"),
    P("k_reducer", 3.0e7, "N·m/rad", "reducer torsion, output side (est.)"),
    P(
        "k_shaft",
        None,
        "N·m/rad",
        "motor ↔ pinion torsion, pinion side (default series of G·J/l and k_reducer)",
        derived=_k_shaft,
    ),
    P("drive_control_hz", 1.0, "Hz", "speed-control frequency of the drive-train rotation"),
    P("drive_control_zeta", 0.7, "-", "speed-control damping ratio", Rule.NONNEGATIVE),
    P("cutterhead.mass", 1.6e5, "kg", "cutterhead with flange (est.)"),
    P("cutterhead.inertia.rx", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
    P("cutterhead.inertia.ry", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
    P("cutterhead.inertia.rz", 1.46e6, "kg·m²", "m·R²/2"),
    P("ring.mass", 8.0e3, "kg", "ring gear + rotating bearing ring (est.)"),
    P("ring.inertia.rz", 3.2e4, "kg·m²", "m·r², r ≈ 2 m"),
    P("pinion.mass", 250.0, "kg", "each pinion with shaft (est.)"),
    P("pinion.inertia.rz", 3.0, "kg·m²", "each pinion + reducer output stage (est.)"),
    P("motor.mass", 2500.0, "kg", "each motor + reducer (est.; only rz is a DOF)"),
    P("motor.inertia.rz", 5.0, "kg·m²", "each motor rotor + reducer input (est.)"),
]

MAIN_DRIVE_PARAMS: dict[str, Param] = {p.name: p for p in _DRIVE + STRUCTURE}


def mesh_gauge(
    phi_deg: float, alpha_deg: float, r_bp: float, r_br: float, internal: bool
) -> dict[str, float]:
    """Line-of-action gauge of one pinion-ring mesh, global x-y frame, keys pinion/ring DOFs.

    Returns coefficients for ``p.x, p.y, p.rz, r.x, r.y, r.rz`` (pinion ``p``, ring ``r``;
    rotations in m). With n = (−sin(φ−α), cos(φ−α)) the line of action (direction of the
    force on the ring when the pinion drives it in +rz):

    - internal mesh: δ = r_bp·θ_p − r_br·θ_r + (u_p − u_r)·n
    - external mesh: δ = r_bp·θ_p + r_br·θ_r − (u_p − u_r)·n  ([A]'s mesh deformation with the
      pinion coordinates in the global frame; docs/templates.md, "Gear mesh")

    Both vanish for rigid translation, for conjugate rotation and (internal, centre distance
    r_r − r_p; external r_r + r_p) for rotation of the whole pair about the ring centre.
    """
    a = math.radians(phi_deg - alpha_deg)
    nx, ny = -math.sin(a), math.cos(a)
    s = 1.0 if internal else -1.0
    return {
        "p.x": s * nx,
        "p.y": s * ny,
        "p.rz": r_bp,
        "r.x": -s * nx,
        "r.y": -s * ny,
        "r.rz": -s * r_br,
    }


def _drive(v: dict[str, Any], bodies: list, springs: list, key: str) -> None:
    """Ring gear, pinions and motors: flange, meshes, bearings, shafts, speed control."""
    _check_drive(v, key)
    n = v["n_pinions"]
    az = v["pinion_azimuths_deg"]
    masses = dof_masses(bodies)
    dofs = set(masses)
    modal = v["modal_zeta"] > 0
    z_s = 0.0 if modal else v["zeta"]
    z_m = 0.0 if modal else v["zeta_mesh"]

    def add(name: str, gauge: dict[str, float], k: float, zeta: float, **extra: Any) -> None:
        springs.append(spring(name, prune(gauge, dofs), k, zeta, masses, **extra))

    for d in ("x", "y"):
        add(f"k_ch_ring_{d}", {f"cutterhead.{d}": 1.0, f"ring.{d}": -1.0}, v["k_ch_ring"], z_s)
    add("k_ch_ring_rz", {"cutterhead.rz": 1.0, "ring.rz": -1.0}, v["k_ch_ring_rz"], z_s)

    _, r_br = formulas.gear_geometry(v["ring_teeth"], v["module_m"], v["pressure_angle_deg"])
    _, r_bp = formulas.gear_geometry(v["pinion_teeth"], v["module_m"], v["pressure_angle_deg"])
    f_ring = v["rpm"] / 60.0
    f_pinion = f_ring * v["ring_teeth"] / v["pinion_teeth"]
    f_mesh = v["ring_teeth"] * f_ring
    ratio = v["reducer_ratio"]
    # drive-train rotation (cutterhead, ring, pinions, motors) reflected to one motor shaft
    g_total = ratio * v["ring_teeth"] / v["pinion_teeth"]
    j_ring_side = v["cutterhead.inertia.rz"] + v["ring.inertia.rz"]
    j_per_motor = (
        j_ring_side / (n * g_total**2) + v["pinion.inertia.rz"] / ratio**2 + v["motor.inertia.rz"]
    )
    w_ctrl = 2.0 * math.pi * v["drive_control_hz"]
    k_ctrl = j_per_motor * w_ctrl**2
    c_ctrl = 2.0 * v["drive_control_zeta"] * j_per_motor * w_ctrl

    for i, phi in enumerate(az, start=1):
        p, r = f"pinion_{i}", "ring"
        g = mesh_gauge(phi, v["pressure_angle_deg"], r_bp, r_br, v["internal_mesh"])
        gauge = {f"{p if d[0] == 'p' else r}.{d[2:]}": c for d, c in g.items()}  # p. → pinion_i
        extra = _mesh_extra(v, phi, f_ring, f_pinion, f_mesh)
        add(f"mesh_{i}", gauge, v["k_mesh"], z_m, **extra)
    for i in range(1, n + 1):
        p = f"pinion_{i}"
        for d in ("x", "y"):
            add(
                f"k_pinion_bearing_{i}_{d}",
                {f"{p}.{d}": 1.0, f"shield.{d}": -1.0},
                v["k_pinion_bearing"],
                z_s,
            )
        # torsion at the pinion side: δ = θ_motor/ratio − θ_pinion (rad), k in N·m/rad
        add(f"k_shaft_{i}", {f"motor_{i}.rz": 1.0 / ratio, f"{p}.rz": -1.0}, v["k_shaft"], z_s)
        ctrl = spring(f"motor_ctrl_{i}", {f"motor_{i}.rz": 1.0}, k_ctrl, 0.0, masses)
        ctrl["c"] = 0.0 if modal else float(c_ctrl)
        springs.append(ctrl)


def _mesh_extra(
    v: dict[str, Any], phi: float, f_ring: float, f_pinion: float, f_mesh: float
) -> dict[str, Any]:
    """Backlash and the varying stiffness and errors of the mesh of the pinion at azimuth
    ``phi`` (deg; the ring, pinion and mesh frequencies in Hz)."""
    extra: dict[str, Any] = {}
    if v["backlash_m"] > 0:
        extra["backlash"] = v["backlash_m"]
    # The ring turns in +rz past pinions fixed in the shell: a ring tooth (or the ring's
    # run-out) reaches the pinion at azimuth φ a time φ/Ω later, so that mesh lags by
    # z_r·φ in mesh phase (φ in ring phase). With 174 teeth and 8 pinions 45° apart the
    # meshes are staggered by 21.75 teeth (a quarter pitch): docs/templates.md, "Gear mesh".
    phase = (-v["ring_teeth"] * phi) % 360.0
    errors = [
        {"amplitude": v["mesh_error_pinion_m"], "frequency_hz": f_pinion, "phase_deg": 0.0},
        {
            "amplitude": v["mesh_error_ring_m"],
            "frequency_hz": f_ring,
            "phase_deg": -phi % 360.0,
        },
        {"amplitude": v["mesh_error_profile_m"], "frequency_hz": f_mesh, "phase_deg": phase},
    ]
    errors = [e for e in errors if e["amplitude"] > 0]
    if v["mesh_eps"] > 0 or errors:
        mesh: dict[str, Any] = {
            "eps": v["mesh_eps"],
            "frequency_hz": f_mesh,
            "phase_deg": phase,
        }
        if errors:
            mesh["errors"] = errors
        extra["mesh"] = mesh
    return extra


def _check_drive(v: dict[str, Any], key: str) -> None:
    """The drive train's rules between parameters (ConfigError naming the parameter)."""
    n, az = v["n_pinions"], v["pinion_azimuths_deg"]
    if len(az) != n:
        raise ConfigError(
            f"expected {n} azimuths (n_pinions), found {len(az)}",
            key=f"{key}.parameters.pinion_azimuths_deg",
        )
    if not 0.0 < v["pressure_angle_deg"] < 45.0:
        raise ConfigError(
            f"must be in (0, 45) degrees, found {v['pressure_angle_deg']}",
            key=f"{key}.parameters.pressure_angle_deg",
        )
    if v["internal_mesh"] and v["ring_teeth"] <= v["pinion_teeth"]:
        raise ConfigError(
            f"an internal ring gear needs more teeth than the pinion "
            f"({v['ring_teeth']} <= {v['pinion_teeth']})",
            key=f"{key}.parameters.ring_teeth",
        )


def build_main_drive(v: dict[str, Any], key: str) -> dict[str, Any]:
    """Explicit form of ``tbm_main_drive`` from resolved parameters ``v``."""
    check_positive(v, [*POSITIVE_DERIVED, "k_shaft"], key)
    bodies, springs = structure(v, ["x", "y", "z", "rx", "ry", "rz"], drive=True)
    _drive(v, bodies, springs, key)
    return explicit(bodies, springs, damping(v))


#: what the registry takes (tbmcal/model/templates/__init__.py)
build, PARAMS = build_main_drive, MAIN_DRIVE_PARAMS


__all__ = [
    "GROUND",
    "MAIN_DRIVE_PARAMS",
    "REDUCED_PARAMS",
    "build_main_drive",
    "build_reduced",
    "mesh_gauge",
]
