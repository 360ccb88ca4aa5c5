"""Templates expand to a valid explicit model form; mesh gauges follow the line of action."""

import math

import numpy as np
import pytest

from tbmcal.exceptions import ConfigError
from tbmcal.model.templates import TEMPLATES, defaults, expand, mesh_gauge

DIRS = {"x", "y", "z", "rx", "ry", "rz"}


def _gauge(s):
    if "gauge" in s:
        return dict(s["gauge"])
    a, b = s["between"]
    return {d: c for d, c in ((a, 1.0), (b, -1.0)) if d != "ground"}


def _deformation(s, u):
    return sum(c * u.get(d, 0.0) for d, c in _gauge(s).items())


@pytest.mark.parametrize("name", sorted(TEMPLATES))
def test_expansion_is_valid_explicit_form(name):
    e = expand(name, {})
    assert set(e) <= {"bodies", "springs", "damping"}
    dofs = set()
    for b in e["bodies"]:
        assert b["mass"] > 0
        assert set(b["dofs"]) <= DIRS
        for d in b["dofs"]:
            if d.startswith("r"):
                assert b["inertia"][d] > 0
            dofs.add(f"{b['name']}.{d}")
    names = [s["name"] for s in e["springs"]]
    assert len(names) == len(set(names))
    for s in e["springs"]:
        assert s["k"] > 0 and s["c"] >= 0
        refs = s["between"] if "between" in s else list(s["gauge"])
        for r in refs:
            assert r == "ground" or r in dofs, (s["name"], r)
    n = len(dofs)
    if name == "tbm_main_drive":
        assert 50 <= n <= 60
        assert n == 56
    else:
        assert n == 20
    for calibrated in (
        "k_hdl1",
        "k_hl1l2",
        *[f"k_adl1_{j}" for j in range(1, 5)],
        *[f"k_al1l2_{j}" for j in range(1, 5)],
    ):
        assert calibrated in names


def test_reference_stiffness_defaults_and_split():
    d = defaults("tbm_main_drive")
    assert d["k_adl1_1"] == pytest.approx(7.55e8)
    assert d["k_al1l2_4"] == pytest.approx(7.25e8)
    assert d["k_hdl1"] == 1.40e9 and d["k_hl1l2"] == 1.44e9
    assert all(v is not None for v in d.values())
    springs = {s["name"]: s for s in expand("tbm_main_drive", {"k_adl1": 4.0e9})["springs"]}
    assert [springs[f"k_adl1_{j}"]["k"] for j in range(1, 5)] == [1.0e9] * 4
    springs = {
        s["name"]: s
        for s in expand("tbm_main_drive", {"k_adl1": 4.0e9, "k_adl1_2": 2.0e9})["springs"]
    }
    assert springs["k_adl1_2"]["k"] == 2.0e9 and springs["k_adl1_3"]["k"] == 1.0e9


def test_four_point_coupling_geometry():
    e = expand("tbm_main_drive", {"a_l1": 1.3, "a_lq": 1.1})
    s = {x["name"]: x for x in e["springs"]}
    # points lower, left, upper, right; u_z(point) = z + rx*py - ry*px
    assert s["k_adl1_1"]["gauge"] == {
        "shield.z": 1.0,
        "shield.rx": -1.3,
        "beam_front.z": -1.0,
        "beam_front.rx": 1.3,
    }
    assert s["k_adl1_4"]["gauge"] == {
        "shield.z": 1.0,
        "shield.ry": -1.1,
        "beam_front.z": -1.0,
        "beam_front.ry": 1.1,
    }
    # the four points together: axial stiffness k_total, overturning k_total/2 * a^2
    k = s["k_adl1_1"]["k"]
    krx = sum(
        x["k"] * x["gauge"].get("shield.rx", 0.0) ** 2
        for n, x in s.items()
        if n.startswith("k_adl1_")
    )
    assert krx == pytest.approx(2 * k * 1.3**2)


def test_spring_damping_from_zeta():
    v = defaults("tbm_main_drive")
    s = {x["name"]: x for x in expand("tbm_main_drive", {"zeta": 0.03})["springs"]}
    m1, m2 = v["shield.mass"], v["beam_front.mass"]
    me = m1 * m2 / (m1 + m2)
    assert s["k_hdl1"]["c"] == pytest.approx(2 * 0.03 * math.sqrt(1.40e9 * me))
    assert s["k_shield_rock_x"]["c"] == pytest.approx(
        2 * v["zeta_contact"] * math.sqrt(v["k_shield_rock"] * m1)
    )


def test_modal_damping_option_and_linear_mesh():
    e = expand(
        "tbm_main_drive",
        {
            "modal_zeta": 0.02,
            "backlash_m": 0.0,
            "mesh_eps": 0.0,
            "mesh_error_pinion_m": 0.0,
            "mesh_error_ring_m": 0.0,
            "mesh_error_profile_m": 0.0,
        },
    )
    assert e["damping"] == {"modal_zeta": 0.02}
    assert all(s["c"] == 0.0 for s in e["springs"])
    assert not any("mesh" in s or "backlash" in s for s in e["springs"])


def test_mesh_frequency_and_backlash():
    e = expand("tbm_main_drive", {"rpm": 6.0})
    m = next(s for s in e["springs"] if s["name"] == "mesh_1")
    assert m["mesh"]["frequency_hz"] == pytest.approx(174 * 6.0 / 60)
    assert m["backlash"] == defaults("tbm_main_drive")["backlash_m"]
    freqs = sorted(err["frequency_hz"] for err in m["mesh"]["errors"])
    assert freqs == pytest.approx([0.1, 0.1 * 174 / 14, 174 * 0.1])


def test_cylinder_stiffness_from_bore_and_stroke():
    d = defaults("tbm_main_drive")
    assert d["k_cyl"] == pytest.approx(1.4e9 * math.pi * 0.25**2 / (0.15 + 1.0))
    s = {x["name"]: x for x in expand("tbm_main_drive", {"cylinder_stroke_m": 1.9})["springs"]}
    assert s["k_cyl_left"]["k"] == pytest.approx(1.34e8, rel=0.01)
    s = {x["name"]: x for x in expand("tbm_main_drive", {"k_cyl": 5e8})["springs"]}
    assert s["k_cyl_right"]["k"] == 5e8
    # projection: lateral sin(beta), axial cos(beta)
    g = s["k_cyl_left"]["gauge"]
    assert g["beam_front.x"] == pytest.approx(math.sin(math.radians(15)))
    assert g["beam_front.z"] == pytest.approx(math.cos(math.radians(15)))


def test_rigid_drive_rotation_strains_only_the_speed_control():
    e = expand("tbm_main_drive", {})
    th = 1e-3
    g = 174 / 14
    u = {"cutterhead.rz": th, "ring.rz": th}
    for i in range(1, 9):
        u[f"pinion_{i}.rz"] = th * g
        u[f"motor_{i}.rz"] = th * g * 22
    for s in e["springs"]:
        d = _deformation(s, u)
        if s["name"].startswith(("motor_ctrl_", "k_rock_")):
            continue
        assert d == pytest.approx(0.0, abs=1e-12), s["name"]


# --- line of action ---------------------------------------------------------------------


def _contact_deformation(u, phi, alpha, r_p, r_r, internal):
    """Independent vector evaluation of the mesh deformation at the pitch point.

    n = cos(a) e_t + sin(a) e_phi is the line of action (the pitch point lies on it, so the
    rotation terms project with the base radii). Internal pair: delta = (u_P,p - u_P,r).n;
    external pair (pinion turns the other way, the other flank): delta = -(u_P,p - u_P,r).n.
    """
    e_phi = np.array([math.cos(phi), math.sin(phi), 0.0])
    e_t = np.array([-math.sin(phi), math.cos(phi), 0.0])
    zhat = np.array([0.0, 0.0, 1.0])
    c_p = (r_r - r_p if internal else r_r + r_p) * e_phi
    n = math.cos(alpha) * e_t + math.sin(alpha) * e_phi
    pitch = r_r * e_phi
    up = np.array([u["px"], u["py"], 0.0]) + u["pt"] * np.cross(zhat, pitch - c_p)
    ur = np.array([u["rx"], u["ry"], 0.0]) + u["rt"] * np.cross(zhat, pitch)
    d = float((up - ur) @ n)
    return d if internal else -d


def _gauge_value(g, u):
    return (
        g["p.x"] * u["px"]
        + g["p.y"] * u["py"]
        + g["p.rz"] * u["pt"]
        + g["r.x"] * u["rx"]
        + g["r.y"] * u["ry"]
        + g["r.rz"] * u["rt"]
    )


@pytest.mark.parametrize("internal", [True, False])
def test_mesh_gauge_matches_line_of_action(internal):
    rng = np.random.default_rng(3)
    r_p, r_r = 0.022 * 14 / 2, 0.022 * 174 / 2
    alpha = math.radians(20)
    for phi_deg in rng.uniform(0, 360, 5):
        phi = math.radians(phi_deg)
        g = mesh_gauge(phi_deg, 20.0, r_p * math.cos(alpha), r_r * math.cos(alpha), internal)
        for _ in range(4):
            u = dict(zip(("px", "py", "pt", "rx", "ry", "rt"), rng.normal(0, 1e-4, 6), strict=True))
            ref = _contact_deformation(u, phi, alpha, r_p, r_r, internal)
            assert _gauge_value(g, u) == pytest.approx(ref, rel=1e-9, abs=1e-15)


def test_external_mesh_equals_domain_formula_in_pinion_frame():
    # DOMAIN.md §2: delta = r_bp th_p + r_br th_r - y'_p sin a + x'_p cos a - x_r sin(phi - a)
    # + y_r cos(phi - a), pinion coordinates (x', y') in its frame rotated by phi - 90 deg
    rng = np.random.default_rng(5)
    a = math.radians(20)
    r_bp, r_br = 0.1447, 1.7986
    for phi_deg in (0.0, 37.0, 200.0):
        phi = math.radians(phi_deg)
        g = mesh_gauge(phi_deg, 20.0, r_bp, r_br, internal=False)
        px, py, pt, rx, ry, rt = rng.normal(0, 1e-4, 6)
        psi = phi - math.pi / 2
        xl = px * math.cos(psi) + py * math.sin(psi)
        yl = -px * math.sin(psi) + py * math.cos(psi)
        dom = (
            r_bp * pt
            + r_br * rt
            - yl * math.sin(a)
            + xl * math.cos(a)
            - rx * math.sin(phi - a)
            + ry * math.cos(phi - a)
        )
        u = {"px": px, "py": py, "pt": pt, "rx": rx, "ry": ry, "rt": rt}
        assert _gauge_value(g, u) == pytest.approx(dom, rel=1e-9)


@pytest.mark.parametrize("internal", [True, False])
def test_mesh_gauge_kinematics(internal):
    r_p, r_r, a = 0.154, 1.914, math.radians(20)
    r_bp, r_br = r_p * math.cos(a), r_r * math.cos(a)
    phi = math.radians(33.0)
    g = mesh_gauge(33.0, 20.0, r_bp, r_br, internal)
    th = 1e-3
    # rigid translation of both gears
    assert _gauge_value(
        g, {"px": 1e-3, "py": -2e-3, "pt": 0, "rx": 1e-3, "ry": -2e-3, "rt": 0}
    ) == pytest.approx(0, abs=1e-15)
    # conjugate rotation (internal: same direction; external: opposite)
    s = 1.0 if internal else -1.0
    assert _gauge_value(
        g, {"px": 0, "py": 0, "pt": th, "rx": 0, "ry": 0, "rt": s * th * r_p / r_r}
    ) == pytest.approx(0, abs=1e-15)
    # the whole pair turned as one body about the ring centre
    c = (r_r - r_p) if internal else (r_r + r_p)
    u = {
        "px": -c * th * math.sin(phi),
        "py": c * th * math.cos(phi),
        "pt": th,
        "rx": 0.0,
        "ry": 0.0,
        "rt": th,
    }
    assert _gauge_value(g, u) == pytest.approx(0, abs=1e-12)


def test_expanded_mesh_gauge_uses_the_azimuths():
    az = [10.0, 100.0, 190.0, 280.0]
    e = expand("tbm_main_drive", {"n_pinions": 4, "pinion_azimuths_deg": az})
    d = defaults("tbm_main_drive")
    a = math.radians(d["pressure_angle_deg"])
    r_bp, r_br = 0.154 * math.cos(a), 1.914 * math.cos(a)
    s = {x["name"]: x for x in e["springs"]}
    for i, phi in enumerate(az, start=1):
        ref = mesh_gauge(phi, 20.0, r_bp, r_br, True)
        gauge = s[f"mesh_{i}"]["gauge"]
        assert gauge[f"pinion_{i}.rz"] == pytest.approx(ref["p.rz"])
        assert gauge["ring.rz"] == pytest.approx(ref["r.rz"])
        assert gauge[f"pinion_{i}.x"] == pytest.approx(-math.sin(math.radians(phi) - a))
        assert gauge["ring.y"] == pytest.approx(-math.cos(math.radians(phi) - a))
    assert sum(len(b["dofs"]) for b in e["bodies"]) == 56 - 4 * 4


# --- bad parameters ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("params", "key", "text"),
    [
        ({"k_hdl": 1e9}, "model.parameters.k_hdl", "did you mean 'k_hdl1'"),
        ({"cutterhead.mass": -1.0}, "model.parameters.cutterhead.mass", "> 0"),
        ({"cutterhead.mass": 0}, "model.parameters.cutterhead.mass", "> 0"),
        ({"k_adl1_2": "stiff"}, "model.parameters.k_adl1_2", "expected a number"),
        ({"n_pinions": 2.5}, "model.parameters.n_pinions", "integer"),
        ({"internal_mesh": 1}, "model.parameters.internal_mesh", "true or false"),
        ({"mesh_eps": 1.2}, "model.parameters.mesh_eps", "[0, 1)"),
        ({"pinion_azimuths_deg": [0, 90]}, "model.parameters.pinion_azimuths_deg", "8"),
        ({"pressure_angle_deg": 60}, "model.parameters.pressure_angle_deg", "(0, 45)"),
    ],
)
def test_bad_parameters_name_the_key(params, key, text):
    with pytest.raises(ConfigError) as err:
        expand("tbm_main_drive", params)
    assert err.value.key == key
    assert text in str(err.value)
    assert str(err.value).startswith(key)


def test_unknown_template():
    with pytest.raises(ConfigError, match="did you mean 'tbm_reduced'") as err:
        expand("tbm_reduce", {})
    assert err.value.key == "model.template"
    with pytest.raises(ConfigError) as err:
        expand("tbm_reduced", {"ring_teeth": 100}, key="models[1]")
    assert err.value.key == "models[1].parameters.ring_teeth"
