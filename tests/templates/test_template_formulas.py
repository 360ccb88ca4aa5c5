"""Stiffness formulas against the published figures of DOMAIN.md §2 ([D])."""

import math

import pytest

from tbmcal.model import formulas


def test_cylinder_from_d_figures():
    # [D]: 0.3 -> 1.9 m stroke gives 6.10e8 -> 1.34e8 N/m; invert k = beta*A/(L + x)
    bore, dead = formulas.cylinder_from_two_points(0.3, 6.10e8, 1.9, 1.34e8)
    # by hand: (L + 1.9)/(L + 0.3) = 6.10/1.34 -> L = (1.34*1.9 - 6.10*0.3)/(6.10 - 1.34)
    dead_hand = (1.34 * 1.9 - 6.10 * 0.3) / (6.10 - 1.34)
    area_hand = 6.10e8 * (dead_hand + 0.3) / 1.4e9
    assert dead == pytest.approx(dead_hand, rel=1e-12)
    assert dead == pytest.approx(0.1504, abs=1e-4)
    assert formulas.piston_area(bore) == pytest.approx(area_hand, rel=1e-12)
    assert bore == pytest.approx(0.500, abs=1e-3)  # a 500 mm bore
    assert formulas.cylinder_stiffness(0.5, 0.3, 0.15) == pytest.approx(6.10e8, rel=0.01)
    assert formulas.cylinder_stiffness(0.5, 1.9, 0.15) == pytest.approx(1.34e8, rel=0.01)


def test_cylinder_bore_study():
    # [D]: bore 300 -> 700 mm gives 8.61e7 -> 4.67e8 N/m; with L = 0.15 m at 1.0 m stroke
    assert formulas.cylinder_stiffness(0.3, 1.0, 0.15) == pytest.approx(8.61e7, rel=0.01)
    assert formulas.cylinder_stiffness(0.7, 1.0, 0.15) == pytest.approx(4.67e8, rel=0.01)


def test_hertz_coefficient_by_hand():
    # steel sphere R = 0.1 m on a flat steel plate (R2 -> infinity)
    h = (1 - 0.3**2) / 2.1e11
    expected = 4 / (3 * 2 * h) * math.sqrt(0.1)
    assert formulas.hertz_coefficient(0.1, 1e15) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    ("force", "r_eff", "k_target"),
    [(8e5, 0.01373, 5.49e8), (1.2e6, 0.2100, 1.56e9)],
)
def test_hertz_shield_consistency(force, r_eff, k_target):
    # docs/templates.md: steel shield on granite (E 60 GPa, nu 0.25) with these effective
    # radii reproduces [D]'s shield figures as tangent stiffness at the support force
    k = formulas.hertz_stiffness(force, r_eff, 1e15, e2=6.0e10, nu2=0.25)
    assert k == pytest.approx(k_target, rel=0.01)


def test_hertz_tangent_is_derivative():
    kk = formulas.hertz_coefficient(0.05, 1e15, e2=6e10, nu2=0.25)
    f0 = 1e6
    d0 = (f0 / kk) ** (2 / 3)
    dd = 1e-9
    slope = kk * ((d0 + dd) ** 1.5 - (d0 - dd) ** 1.5) / (2 * dd)
    k = formulas.hertz_stiffness(f0, 0.05, 1e15, e2=6e10, nu2=0.25)
    assert k == pytest.approx(slope, rel=1e-5)


def test_torsion_series_damping():
    k = formulas.shaft_torsion(0.2, 0.6, shear_modulus=8.0e10)
    assert k == pytest.approx(8.0e10 * math.pi * 0.2**4 / 32 / 0.6)
    assert formulas.series(2.0, 2.0) == pytest.approx(1.0)
    assert formulas.damping_coefficient(0.02, 4.0e8, 1.0e4) == pytest.approx(
        2 * 0.02 * math.sqrt(4.0e12)
    )
    # [D] beam front damping is zeta ~ 0.02 of its stiffness and mass
    c = formulas.damping_coefficient(0.021, 1.19e10, 6.61e4)
    assert c == pytest.approx(1.18e6, rel=0.05)


def test_gear_geometry():
    r, rb = formulas.gear_geometry(174, 0.022, 20.0)
    assert r == pytest.approx(1.914)
    assert rb == pytest.approx(1.914 * math.cos(math.radians(20)))
