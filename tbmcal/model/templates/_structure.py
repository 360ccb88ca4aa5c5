"""The structure both gripper-TBM templates share: cutterhead, support shell, main beam
front and middle, gripper, and the springs between them and to the rock.

Directions: x lateral, y vertical, z axial (tunnelling direction); rx, ry overturning, rz
torsion about the machine axis (right-handed; the cutterhead turns in +rz). Defaults are the
reference machine of [A] ([A] table 3, [A] calibrated stiffnesses, [D] main beam and
cylinder; sources in docs/references.md); figures no study publishes are engineering
estimates, listed with their reasoning in docs/templates.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ...value_rules import Rule
from .. import formulas
from ._common import Param, body, dof_masses, four_point, prune, spring


def _split(total: str, parts: int = 4):
    return lambda v: v[total] / parts


def _points(total: str, what: str) -> list[Param]:
    """The stiffnesses (N/m) of the four points of ``total``, each total/4 by default."""
    return [
        Param(
            f"{total}_{j}",
            None,
            "N/m",
            f"{what} point {j} (default total/4)",
            derived=_split(total),
        )  # fmt: skip
        for j in range(1, 5)
    ]


def _k_cyl(v: dict[str, Any]) -> float:
    dead, stroke = v["cylinder_dead_length_m"], v["cylinder_stroke_m"]
    k = formulas.cylinder_stiffness(v["cylinder_bore_m"], stroke, dead, v["beta_oil_pa"])
    return v["cylinders_per_side"] * k


def _k_rock_axial(v: dict[str, Any]) -> float:
    return v["n_cutters"] * v["k_cutter_axial"]


def _k_rock_lateral(v: dict[str, Any]) -> float:
    return v["n_cutters"] * v["k_cutter_lateral"]


def _k_rock_tilt(v: dict[str, Any]) -> float:
    # cutters spread evenly over the face disc: Σ k_i·y_i² = k_total·R²/4
    return v["k_rock_axial"] * v["head_radius_m"] ** 2 / 4.0


P = Param

#: the parameters of the shared structure (from the cutterhead back to the gripper)
STRUCTURE = [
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
    P(
        "cylinder_stroke_m",
        1.0,
        "m",
        "working stroke x (mid stroke; [D] 0.3-1.9)",
        Rule.NONNEGATIVE,
    ),
    P("beta_oil_pa", formulas.BETA_OIL, "Pa", "oil bulk modulus ([D])"),
    P("cylinders_per_side", 1, "-", "thrust cylinders per side, in parallel", Rule.COUNT),
    P(
        "k_cyl",
        None,
        "N/m",
        "thrust cylinder stiffness per side (default β·A/(L+x))",
        derived=_k_cyl,
    ),
    P("k_mb_radial", 6.0e8, "N/m", "main bearing radial, x and y each ([B] 5-7e8)"),
    P("k_mb_axial", 1.0e10, "N/m", "main bearing axial, total of 4 points at a_r (est.)"),
    *_points("k_mb_axial", "main bearing axial"),
    P("k_adl1", 3.02e9, "N/m", "shell ↔ beam front axial, total of 4 points ([A] 4×7.55e8)"),
    *_points("k_adl1", "shell ↔ beam front axial"),
    P("k_hdl1", 1.40e9, "N/m", "shell ↔ beam front lateral ([A])"),
    P("k_vdl1", 1.40e9, "N/m", "shell ↔ beam front vertical (est. = k_hdl1)"),
    P("k_al1l2", 2.9e9, "N/m", "beam front ↔ middle axial, total of 4 points ([A] 4×7.25e8)"),
    *_points("k_al1l2", "beam front ↔ middle axial"),
    P("k_hl1l2", 1.44e9, "N/m", "beam front ↔ middle lateral ([A])"),
    P("k_vl1l2", 1.44e9, "N/m", "beam front ↔ middle vertical (est. = k_hl1l2)"),
    P("k_shield_rock", 1.0e9, "N/m", "shield-rock contact, x and y each ([D] 5.49e8-1.56e9)"),
    P(
        "n_cutters",
        55,
        "-",
        "disc cutters on the face (est. for 8.53 m, ~80 mm spacing)",
        Rule.COUNT,
    ),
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
        Rule.NONNEGATIVE,
    ),
    P("zeta_contact", 0.05, "-", "damping ratio of rock contacts (est.)", Rule.NONNEGATIVE),
    P("modal_zeta", 0.0, "-", "> 0: modal damping only, per-spring c = 0", Rule.FRACTION),
]


#: a spring adder: add(name, gauge, k, zeta, **extra) (see :func:`structure`)
Add = Callable[..., None]


def structure(v: dict[str, Any], head_dofs: list[str], drive: bool) -> tuple[list, list]:
    """Bodies and springs from the cutterhead back to the gripper (shared by both templates)."""
    bodies = _bodies(v, head_dofs, drive)
    masses = dof_masses(bodies)
    dofs = set(masses)
    z_s = 0.0 if v["modal_zeta"] > 0 else v["zeta"]
    z_c = 0.0 if v["modal_zeta"] > 0 else v["zeta_contact"]
    springs: list[dict[str, Any]] = []

    def add(name: str, gauge: dict[str, float], k: float, zeta: float, **extra: Any) -> None:
        springs.append(spring(name, prune(gauge, dofs), k, zeta, masses, **extra))

    _front(v, add, drive, z_s, z_c)
    _rear(v, add, z_s, z_c)
    return bodies, springs


def _bodies(v: dict[str, Any], head_dofs: list[str], drive: bool) -> list[dict[str, Any]]:
    """The cutterhead (with ``head_dofs``), the drive train's bodies when ``drive``, the shell,
    the main beam front and middle, the gripper."""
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
    return bodies


def _front(v: dict[str, Any], add: Add, drive: bool, z_s: float, z_c: float) -> None:
    """Cutter-rock contact, main bearing, shield-rock contact, shell ↔ beam front flange
    (``z_s``, ``z_c``: the structural and the contact damping ratios)."""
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


def _rear(v: dict[str, Any], add: Add, z_s: float, z_c: float) -> None:
    """Main beam front ↔ middle, thrust cylinders, saddle and gripper shoes."""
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


#: derived stiffnesses both templates check are > 0
POSITIVE_DERIVED = [
    "k_cyl",
    "k_rock_tilt",
    "k_rock_axial",
    "k_rock_lateral",
    *[f"k_{name}_{j}" for name in ("adl1", "al1l2", "mb_axial") for j in range(1, 5)],
]


def damping(v: dict[str, Any]) -> dict[str, Any] | None:
    return {"modal_zeta": v["modal_zeta"]} if v["modal_zeta"] > 0 else None


def explicit(bodies: list, springs: list, damping: dict | None) -> dict[str, Any]:
    out: dict[str, Any] = {"bodies": bodies, "springs": springs}
    if damping:
        out["damping"] = damping
    return out
