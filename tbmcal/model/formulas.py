"""Stiffness and damping formulas users compute before calibrating ([C], [D]; docs/references.md).

Plain functions of floats, SI units throughout. The templates use them to turn physical
parameters (cylinder bore and stroke, shaft diameter, damping ratio) into spring constants.
"""

from __future__ import annotations

import math

BETA_OIL = 1.4e9
"""Bulk modulus of hydraulic oil, Pa ([D])."""

STEEL_E = 2.1e11
"""Young's modulus of steel, Pa."""
STEEL_NU = 0.3
"""Poisson's ratio of steel."""
STEEL_G = STEEL_E / (2.0 * (1.0 + STEEL_NU))
"""Shear modulus of steel, Pa (≈ 8.08e10)."""


def piston_area(bore: float) -> float:
    """Piston area (m²) of a cylinder of bore diameter ``bore`` (m)."""
    return math.pi * bore**2 / 4.0


def cylinder_stiffness(
    bore: float, stroke: float, dead_length: float, beta_oil: float = BETA_OIL
) -> float:
    """Hydraulic cylinder stiffness k = β_oil·A / (L + x), N/m ([D] eq. 1).

    ``bore`` piston diameter (m), ``stroke`` working stroke x (m), ``dead_length`` the initial
    oil column L (m), ``beta_oil`` the oil bulk modulus (Pa). [D]'s cylinder is bore 0.50 m,
    L = 0.150 m: 0.3 → 1.9 m stroke gives 6.10e8 → 1.34e8 N/m.
    """
    return beta_oil * piston_area(bore) / (dead_length + stroke)


def cylinder_from_two_points(
    x1: float, k1: float, x2: float, k2: float, beta_oil: float = BETA_OIL
) -> tuple[float, float]:
    """Bore (m) and dead length L (m) of the cylinder with k(x1) = k1 and k(x2) = k2.

    Inverts k = β·A/(L + x): L = (k2·x2 − k1·x1)/(k1 − k2), A = k1·(L + x1)/β.
    """
    dead = (k2 * x2 - k1 * x1) / (k1 - k2)
    area = k1 * (dead + x1) / beta_oil
    return math.sqrt(4.0 * area / math.pi), dead


def hertz_coefficient(
    r1: float,
    r2: float,
    e1: float = STEEL_E,
    e2: float = STEEL_E,
    nu1: float = STEEL_NU,
    nu2: float = STEEL_NU,
) -> float:
    """Hertz contact coefficient K = 4/(3(h1 + h2))·sqrt(R1·R2/(R1 + R2)), h = (1 − ν²)/E.

    The expression of [D] eq. 2. Radii in m (a concave surface has a negative radius), moduli
    in Pa. Strictly K is the constant of the Hertz law F = K·δ^(3/2), so its unit is N/m^1.5;
    :func:`hertz_stiffness` gives the tangent stiffness (N/m) at a contact force.
    """
    h1 = (1.0 - nu1**2) / e1
    h2 = (1.0 - nu2**2) / e2
    r_eff = r1 * r2 / (r1 + r2)
    if r_eff <= 0:
        raise ValueError(f"effective radius must be > 0, found {r_eff} m")
    return 4.0 / (3.0 * (h1 + h2)) * math.sqrt(r_eff)


def hertz_stiffness(
    force: float,
    r1: float,
    r2: float,
    e1: float = STEEL_E,
    e2: float = STEEL_E,
    nu1: float = STEEL_NU,
    nu2: float = STEEL_NU,
) -> float:
    """Tangent Hertz contact stiffness dF/dδ = 1.5·K^(2/3)·F^(1/3), N/m, at contact force F (N).

    K from :func:`hertz_coefficient`. This is the linear stiffness of the contact about the
    operating point (support force of a shield, gripping force of a gripper shoe).
    """
    k = hertz_coefficient(r1, r2, e1, e2, nu1, nu2)
    return 1.5 * k ** (2.0 / 3.0) * force ** (1.0 / 3.0)


def shaft_torsion(diameter: float, length: float, shear_modulus: float = STEEL_G) -> float:
    """Torsional stiffness G·J/l of a solid round shaft, N·m/rad (J = π d⁴/32)."""
    return shear_modulus * math.pi * diameter**4 / 32.0 / length


def series(*stiffnesses: float) -> float:
    """Stiffness of springs in series, 1/Σ(1/k_i) (same unit as the inputs)."""
    return 1.0 / sum(1.0 / k for k in stiffnesses)


def damping_coefficient(zeta: float, k: float, m: float) -> float:
    """Viscous damping c = 2ζ·sqrt(m·k) (N·s/m for N/m and kg; N·m·s/rad for rotations)."""
    return 2.0 * zeta * math.sqrt(m * k)


def gear_geometry(teeth: int, module: float, pressure_angle_deg: float) -> tuple[float, float]:
    """Pitch radius and base radius (m) of a spur gear: r = m·z/2, r_b = r·cos α."""
    r = module * teeth / 2.0
    return r, r * math.cos(math.radians(pressure_angle_deg))
