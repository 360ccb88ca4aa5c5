"""``tbm_main_drive`` and ``tbm_reduced``: lumped-mass models of a gripper-TBM main drive.

Directions: x lateral, y vertical, z axial (tunnelling direction); rx, ry overturning, rz
torsion about the machine axis (right-handed; the cutterhead turns in +rz). Defaults are the
reference machine of [A] ([A] table 3, [A] calibrated stiffnesses, [D] main beam and
cylinder; sources in docs/references.md); figures no study publishes are engineering
estimates, listed with their reasoning in docs/templates.md.
"""

from __future__ import annotations

import math
from typing import Any

from ...exceptions import ConfigError
from .. import formulas
from ._common import GROUND, Param, body, check_positive, dof_masses, four_point, prune, spring


def _split(total: str, parts: int = 4):
    return lambda v: v[total] / parts


def _equally_spaced(v: dict[str, Any]) -> list[float]:
    n = v["n_pinions"]
    return [v["pinion_azimuth_offset_deg"] + 360.0 * i / n for i in range(n)]


def _k_cyl(v: dict[str, Any]) -> float:
    dead, stroke = v["cylinder_dead_length_m"], v["cylinder_stroke_m"]
    k = formulas.cylinder_stiffness(v["cylinder_bore_m"], stroke, dead, v["beta_oil_pa"])
    return v["cylinders_per_side"] * k


def _k_shaft(v: dict[str, Any]) -> float:
    shaft = formulas.shaft_torsion(v["pinion_shaft_diameter_m"], v["pinion_shaft_length_m"])
    return formulas.series(shaft, v["k_reducer"])


def _k_rock_axial(v: dict[str, Any]) -> float:
    return v["n_cutters"] * v["k_cutter_axial"]


def _k_rock_lateral(v: dict[str, Any]) -> float:
    return v["n_cutters"] * v["k_cutter_lateral"]


def _k_rock_tilt(v: dict[str, Any]) -> float:
    # cutters spread evenly over the face disc: Σ k_i·y_i² = k_total·R²/4
    return v["k_rock_axial"] * v["head_radius_m"] ** 2 / 4.0


P = Param

# Parameters shared by both templates (structure from the cutterhead back to the gripper).
_STRUCTURE = [
    P("head_radius_m", 4.265, "m", "cutterhead radius (8.53 m diameter, [A] table 3)"),
    P("bearing_radius_m", 2.4, "m", "a_r: radius of the main bearing axial rollers (est.)"),
    P("a_l1", 1.25, "m", "shell-to-beam flange half-length (vertical arm of points 1, 3; est.)"),
    P("a_lq", 1.1, "m", "shell-to-beam flange half-width (lateral arm of points 2, 4; est.)"),
    P("a_l2", 1.0, "m", "beam front-to-middle joint, vertical arm (est.)"),
    P("a_l2q", 0.9, "m", "beam front-to-middle joint, lateral arm (est.)"),
    P("cylinder_angle_deg", 15.0, "deg", "β1: thrust cylinder angle to the tunnel axis ([D])"),
    P("cylinder_arm_m", 1.1, "m", "lateral offset of the cylinder heads on the beam (est.)"),
    P("cylinder_bore_m", 0.5, "m", "piston bore; [D]'s cylinder (from its 6.10e8/1.34e8)"),
    P("cylinder_dead_length_m", 0.15, "m", "initial oil column L ([D], derived)"),
    P("cylinder_stroke_m", 1.0, "m", "working stroke x (mid stroke; [D] 0.3-1.9)", "nonnegative"),
    P("beta_oil_pa", formulas.BETA_OIL, "Pa", "oil bulk modulus ([D])"),
    P("cylinders_per_side", 1, "-", "thrust cylinders per side, in parallel", "int"),
    P(
        "k_cyl",
        None,
        "N/m",
        "thrust cylinder stiffness per side (default β·A/(L+x))",
        derived=_k_cyl,
    ),
    P("k_mb_radial", 6.0e8, "N/m", "main bearing radial, x and y each ([B] 5-7e8)"),
    P("k_mb_axial", 1.0e10, "N/m", "main bearing axial, total of 4 points at a_r (est.)"),
    *[
        P(
            f"k_mb_axial_{j}",
            None,
            "N/m",
            f"main bearing axial point {j} (default total/4)",
            derived=_split("k_mb_axial"),
        )
        for j in range(1, 5)
    ],
    P("k_adl1", 3.02e9, "N/m", "shell ↔ beam front axial, total of 4 points ([A] 4×7.55e8)"),
    *[
        P(
            f"k_adl1_{j}",
            None,
            "N/m",
            f"shell ↔ beam front axial point {j} (default total/4)",
            derived=_split("k_adl1"),
        )
        for j in range(1, 5)
    ],
    P("k_hdl1", 1.40e9, "N/m", "shell ↔ beam front lateral ([A])"),
    P("k_vdl1", 1.40e9, "N/m", "shell ↔ beam front vertical (est. = k_hdl1)"),
    P("k_al1l2", 2.9e9, "N/m", "beam front ↔ middle axial, total of 4 points ([A] 4×7.25e8)"),
    *[
        P(
            f"k_al1l2_{j}",
            None,
            "N/m",
            f"beam front ↔ middle axial point {j} (default total/4)",
            derived=_split("k_al1l2"),
        )
        for j in range(1, 5)
    ],
    P("k_hl1l2", 1.44e9, "N/m", "beam front ↔ middle lateral ([A])"),
    P("k_vl1l2", 1.44e9, "N/m", "beam front ↔ middle vertical (est. = k_hl1l2)"),
    P("k_shield_rock", 1.0e9, "N/m", "shield-rock contact, x and y each ([D] 5.49e8-1.56e9)"),
    P("n_cutters", 55, "-", "disc cutters on the face (est. for 8.53 m, ~80 mm spacing)", "int"),
    P("k_cutter_axial", 5.0e8, "N/m", "one cutter assembly + rock contact, normal (est.)"),
    P("k_cutter_lateral", 2.0e7, "N/m", "one cutter held sideways in its kerf (est.)"),
    P(
        "k_rock_axial",
        None,
        "N/m",
        "cutter-rock contact, axial, all cutters (n·k_cutter_axial)",
        derived=_k_rock_axial,
    ),
    P(
        "k_rock_tilt",
        None,
        "N·m/rad",
        "cutter-rock contact, rx and ry (default k_axial·R²/4)",
        derived=_k_rock_tilt,
    ),
    P(
        "k_rock_lateral",
        None,
        "N/m",
        "cutters in their kerfs, x and y each (n·k_cutter_lateral)",
        derived=_k_rock_lateral,
    ),
    P("k_saddle_x", 1.0e9, "N/m", "saddle, beam middle ↔ gripper, lateral (est.)"),
    P("k_saddle_y", 1.0e9, "N/m", "saddle vertical support of the beam middle (est.)"),
    P("k_saddle_z", 1.0e8, "N/m", "saddle axial friction, beam middle ↔ gripper (est.)"),
    P("k_gripper_rock_x", 2.98e10, "N/m", "gripper shoe-rock contact, lateral ([D] at 14 MN)"),
    P("k_gripper_rock_z", 2.0e9, "N/m", "gripper shoe-rock shear (friction), axial (est.)"),
    P("shield.mass", 1.2e5, "kg", "support shell / shield (est.)"),
    P("shield.inertia.rx", 6.0e5, "kg·m²", "(est.)"),
    P("shield.inertia.ry", 6.0e5, "kg·m²", "(est.)"),
    P("beam_front.mass", 7.0e4, "kg", "main beam front ([D] 6.61e4-7.97e4)"),
    P("beam_front.inertia.rx", 2.9e5, "kg·m²", "m·L²/12, L = 7 m"),
    P("beam_front.inertia.ry", 2.9e5, "kg·m²", "m·L²/12, L = 7 m"),
    P("beam_middle.mass", 5.0e4, "kg", "main beam middle (est.)"),
    P("gripper.mass", 6.0e4, "kg", "saddle, gripper carrier and shoes (est.)"),
    P(
        "zeta",
        0.02,
        "-",
        "structural damping ratio per spring ([D] beam: ζ ≈ 0.021)",
        "nonnegative",
    ),
    P("zeta_contact", 0.05, "-", "damping ratio of rock contacts (est.)", "nonnegative"),
    P("modal_zeta", 0.0, "-", "> 0: modal damping only, per-spring c = 0", "fraction"),
]

_DRIVE = [
    P("n_pinions", 8, "-", "drive units (pinion + reducer + motor), [A]", "int"),
    P("ring_teeth", 174, "-", "ring gear teeth ([A])", "int"),
    P("pinion_teeth", 14, "-", "pinion teeth ([A])", "int"),
    P("module_m", 0.022, "m", "gear module ([A])"),
    P("pressure_angle_deg", 20.0, "deg", "pressure angle α ([A])"),
    P("internal_mesh", True, "-", "ring gear with internal teeth ([A])", "bool"),
    P("reducer_ratio", 22.0, "-", "motor : pinion speed ratio ([A])"),
    P("rpm", 5.0, "rev/min", "cutterhead speed, sets the mesh frequency ([A] 4-6)"),
    P("pinion_azimuth_offset_deg", 22.5, "deg", "azimuth of pinion 1 from +x toward +y", "float"),
    P(
        "pinion_azimuths_deg",
        None,
        "deg",
        "azimuth of every pinion (default equally spaced)",
        "angles",
        derived=_equally_spaced,
    ),
    P("k_mesh", 4.0e9, "N/m", "mean mesh stiffness k_m (est.: ISO 6336 cγ≈20 N/mm/µm, b=0.2)"),
    P("mesh_eps", 0.15, "-", "mesh stiffness variation ε (est.)", "fraction"),
    P("backlash_m", 2.5e-4, "m", "half clearance b along the line of action (est.)", "nonnegative"),
    P(
        "mesh_error_pinion_m",
        2.0e-5,
        "m",
        "pinion run-out error at pinion speed (est.)",
        "nonnegative",
    ),
    P("mesh_error_ring_m", 3.0e-5, "m", "ring run-out error at ring speed (est.)", "nonnegative"),
    P(
        "mesh_error_profile_m",
        5.0e-6,
        "m",
        "profile error at the mesh frequency (est.)",
        "nonnegative",
    ),
    P("zeta_mesh", 0.05, "-", "mesh damping ratio (est.)", "nonnegative"),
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
    P("drive_control_zeta", 0.7, "-", "speed-control damping ratio", "nonnegative"),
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

MAIN_DRIVE_PARAMS: dict[str, Param] = {p.name: p for p in _DRIVE + _STRUCTURE}

# tbm_reduced: the drive train (ring, pinions, motors) is lumped into the cutterhead and shell
REDUCED_PARAMS: dict[str, Param] = {
    p.name: p
    for p in [
        *_STRUCTURE,
        P("cutterhead.mass", 1.68e5, "kg", "cutterhead + ring gear (est.)"),
        P("cutterhead.inertia.rx", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
        P("cutterhead.inertia.ry", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
    ]
}
REDUCED_PARAMS["shield.mass"] = P("shield.mass", 1.42e5, "kg", "shell + drive units (est.)")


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


def _structure(v: dict[str, Any], head_dofs: list[str], drive: bool) -> tuple[list, list]:
    """Bodies and springs from the cutterhead back to the gripper (shared by both templates)."""
    bodies = [
        body(
            "cutterhead",
            v["cutterhead.mass"],
            head_dofs,
            rx=v["cutterhead.inertia.rx"],
            ry=v["cutterhead.inertia.ry"],
            rz=v.get("cutterhead.inertia.rz", 0.0),
        ),
    ]
    if drive:
        bodies.append(body("ring", v["ring.mass"], ["x", "y", "rz"], rz=v["ring.inertia.rz"]))
        for i in range(1, v["n_pinions"] + 1):
            bodies.append(
                body(f"pinion_{i}", v["pinion.mass"], ["x", "y", "rz"], rz=v["pinion.inertia.rz"])
            )
        for i in range(1, v["n_pinions"] + 1):
            bodies.append(body(f"motor_{i}", v["motor.mass"], ["rz"], rz=v["motor.inertia.rz"]))
    bodies += [
        body(
            "shield",
            v["shield.mass"],
            ["x", "y", "z", "rx", "ry"],
            rx=v["shield.inertia.rx"],
            ry=v["shield.inertia.ry"],
        ),
        body(
            "beam_front",
            v["beam_front.mass"],
            ["x", "y", "z", "rx", "ry"],
            rx=v["beam_front.inertia.rx"],
            ry=v["beam_front.inertia.ry"],
        ),
        body("beam_middle", v["beam_middle.mass"], ["x", "y", "z"]),
        body("gripper", v["gripper.mass"], ["x", "z"]),
    ]
    masses = dof_masses(bodies)
    dofs = set(masses)
    z_s = 0.0 if v["modal_zeta"] > 0 else v["zeta"]
    z_c = 0.0 if v["modal_zeta"] > 0 else v["zeta_contact"]
    springs: list[dict[str, Any]] = []

    def add(name: str, gauge: dict[str, float], k: float, zeta: float, **extra: Any) -> None:
        springs.append(spring(name, prune(gauge, dofs), k, zeta, masses, **extra))

    # cutter-rock contact at the face
    add("k_rock_axial", {"cutterhead.z": 1.0}, v["k_rock_axial"], z_c)
    add("k_rock_tilt_x", {"cutterhead.rx": 1.0}, v["k_rock_tilt"], z_c)
    add("k_rock_tilt_y", {"cutterhead.ry": 1.0}, v["k_rock_tilt"], z_c)
    add("k_rock_lateral_x", {"cutterhead.x": 1.0}, v["k_rock_lateral"], z_c)
    add("k_rock_lateral_y", {"cutterhead.y": 1.0}, v["k_rock_lateral"], z_c)
    # main bearing: radial through the ring gear (or directly), axial rollers at a_r
    radial_from = "ring" if drive else "cutterhead"
    for d in ("x", "y"):
        add(
            f"k_mb_radial_{d}",
            {f"{radial_from}.{d}": 1.0, f"shield.{d}": -1.0},
            v["k_mb_radial"],
            z_s,
        )
    ar = v["bearing_radius_m"]
    for j, g in enumerate(four_point("cutterhead", "shield", ar, ar), start=1):
        add(f"k_mb_axial_{j}", g, v[f"k_mb_axial_{j}"], z_s)
    # shield-rock contact
    for d in ("x", "y"):
        add(f"k_shield_rock_{d}", {f"shield.{d}": 1.0}, v["k_shield_rock"], z_c)
    # support shell ↔ main beam front: flange, four points + lateral / vertical
    for j, g in enumerate(four_point("shield", "beam_front", v["a_l1"], v["a_lq"]), start=1):
        add(f"k_adl1_{j}", g, v[f"k_adl1_{j}"], z_s)
    add("k_hdl1", {"shield.x": 1.0, "beam_front.x": -1.0}, v["k_hdl1"], z_s)
    add("k_vdl1", {"shield.y": 1.0, "beam_front.y": -1.0}, v["k_vdl1"], z_s)
    # main beam front ↔ middle
    for j, g in enumerate(four_point("beam_front", "beam_middle", v["a_l2"], v["a_l2q"]), 1):
        add(f"k_al1l2_{j}", g, v[f"k_al1l2_{j}"], z_s)
    add("k_hl1l2", {"beam_front.x": 1.0, "beam_middle.x": -1.0}, v["k_hl1l2"], z_s)
    add("k_vl1l2", {"beam_front.y": 1.0, "beam_middle.y": -1.0}, v["k_vl1l2"], z_s)
    # thrust cylinders, beam front (head at x = ∓arm) → gripper, axis at β1 to z, inward
    sb = math.sin(math.radians(v["cylinder_angle_deg"]))
    cb = math.cos(math.radians(v["cylinder_angle_deg"]))
    arm = v["cylinder_arm_m"]
    for side, sx in (("left", 1.0), ("right", -1.0)):
        g = {
            "beam_front.x": sx * sb,
            "beam_front.z": cb,
            "beam_front.ry": sx * arm * cb,
            "gripper.x": -sx * sb,
            "gripper.z": -cb,
        }
        add(f"k_cyl_{side}", g, v["k_cyl"], z_s)
    # saddle and gripper shoes
    add("k_saddle_x", {"beam_middle.x": 1.0, "gripper.x": -1.0}, v["k_saddle_x"], z_s)
    add("k_saddle_y", {"beam_middle.y": 1.0}, v["k_saddle_y"], z_s)
    add("k_saddle_z", {"beam_middle.z": 1.0, "gripper.z": -1.0}, v["k_saddle_z"], z_s)
    add("k_gripper_rock_x", {"gripper.x": 1.0}, v["k_gripper_rock_x"], z_c)
    add("k_gripper_rock_z", {"gripper.z": 1.0}, v["k_gripper_rock_z"], z_c)
    return bodies, springs


def _drive(v: dict[str, Any], bodies: list, springs: list, key: str) -> None:
    """Ring gear, pinions and motors: flange, meshes, bearings, shafts, speed control."""
    n = v["n_pinions"]
    az = v["pinion_azimuths_deg"]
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
        gauge = {
            f"{p}.x": g["p.x"],
            f"{p}.y": g["p.y"],
            f"{p}.rz": g["p.rz"],
            f"{r}.x": g["r.x"],
            f"{r}.y": g["r.y"],
            f"{r}.rz": g["r.rz"],
        }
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


_POSITIVE_DERIVED = [
    "k_cyl",
    "k_rock_tilt",
    "k_rock_axial",
    "k_rock_lateral",
    *[f"k_{name}_{j}" for name in ("adl1", "al1l2", "mb_axial") for j in range(1, 5)],
]


def _damping(v: dict[str, Any]) -> dict[str, Any] | None:
    return {"modal_zeta": v["modal_zeta"]} if v["modal_zeta"] > 0 else None


def build_main_drive(v: dict[str, Any], key: str) -> dict[str, Any]:
    """Explicit form of ``tbm_main_drive`` from resolved parameters ``v``."""
    check_positive(v, [*_POSITIVE_DERIVED, "k_shaft"], key)
    bodies, springs = _structure(v, ["x", "y", "z", "rx", "ry", "rz"], drive=True)
    _drive(v, bodies, springs, key)
    return _explicit(bodies, springs, _damping(v))


def build_reduced(v: dict[str, Any], key: str) -> dict[str, Any]:
    """Explicit form of ``tbm_reduced`` (no drive train, no torsion) from resolved ``v``."""
    check_positive(v, _POSITIVE_DERIVED, key)
    bodies, springs = _structure(v, ["x", "y", "z", "rx", "ry"], drive=False)
    return _explicit(bodies, springs, _damping(v))


def _explicit(bodies: list, springs: list, damping: dict | None) -> dict[str, Any]:
    out: dict[str, Any] = {"bodies": bodies, "springs": springs}
    if damping:
        out["damping"] = damping
    return out


__all__ = ["GROUND", "MAIN_DRIVE_PARAMS", "REDUCED_PARAMS", "build_main_drive", "mesh_gauge"]
