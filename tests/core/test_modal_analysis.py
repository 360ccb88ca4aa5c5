"""Modal analysis: frequencies, normalisation, energy shares, dominant DOF, rigid-body warning."""

from __future__ import annotations

import numpy as np
import pytest

from tbmcal.exceptions import RigidBodyModeWarning
from tbmcal.model import build_model, modal_analysis, rigid_body_dofs


def test_two_dof_frequencies_and_shapes_closed_form(h):
    m1, m2, k1, k2 = 3.0, 1.0, 3000.0, 1000.0
    w, phi = h.two_dof_modes(m1, m2, k1, k2)
    modes = modal_analysis(h.two_dof(m1, m2, k1, k2))
    np.testing.assert_allclose(modes.frequencies_hz, w / (2 * np.pi), rtol=1e-12)
    shapes = modes.shapes * np.sign(modes.shapes[0])  # sign convention: a positive
    np.testing.assert_allclose(shapes, phi * np.sign(phi[0]), rtol=1e-10)


def test_mass_normalisation_and_energy_shares(h):
    model = build_model(h.chain_spec(n=5, damping={"modal_zeta": 0.03}))
    modes = modal_analysis(model)
    M, _, K = model.matrices()
    phi = modes.shapes
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(model.n_dofs), atol=1e-12)
    w2 = (2 * np.pi * modes.frequencies_hz) ** 2
    np.testing.assert_allclose(phi.T @ K @ phi, np.diag(w2), atol=1e-8 * w2.max())
    kin = np.array(list(modes.kinetic_shares.values()))
    np.testing.assert_allclose(kin.sum(axis=0), 1.0, rtol=1e-12)
    strain = np.array(list(modes.strain_shares.values()))
    np.testing.assert_allclose(strain.sum(axis=0), 1.0, rtol=1e-12)
    assert np.all(kin >= 0) and np.all(strain >= -1e-15)
    np.testing.assert_allclose(modes.damping_ratios, 0.03, rtol=1e-10)
    assert np.all(np.diff(modes.frequencies_hz) >= 0)
    rows = modes.table()
    assert [r["index"] for r in rows] == list(range(1, model.n_dofs + 1))


def test_dominant_dof_is_the_moving_body():
    # heavy stiffly grounded a; light b on a soft spring: mode 1 moves b, mode 2 moves a
    model = build_model(
        {
            "bodies": [{"name": "a", "mass": 100.0, "dofs": ["x"]},
                       {"name": "b", "mass": 1.0, "dofs": ["x"]}],
            "springs": [{"name": "ka", "between": ["a.x", "ground"], "k": 1e6},
                        {"name": "kb", "between": ["b.x", "a.x"], "k": 100.0}],
        }
    )  # fmt: skip
    modes = modal_analysis(model)
    assert modes.dominant_dof == ("b.x", "a.x")
    rows = modes.table()
    assert rows[0]["dominant_body"] == "b" and rows[0]["dominant_spring"] == "kb"
    assert rows[1]["dominant_spring"] == "ka"
    assert modes.frequencies_hz[0] == pytest.approx(10.0 / (2 * np.pi), rel=1e-3)


def test_rigid_body_mode_warning_for_a_free_dof():
    spec = {
        "bodies": [{"name": "a", "mass": 1.0, "dofs": ["x", "y"]},
                   {"name": "b", "mass": 2.0, "dofs": ["x"]}],
        "springs": [{"name": "k1", "between": ["a.x", "ground"], "k": 1e3},
                    {"name": "k2", "between": ["a.y", "ground"], "k": 1e3}],
    }  # fmt: skip
    with pytest.warns(RigidBodyModeWarning, match="b.x"):
        model = build_model(spec)
    assert rigid_body_dofs(model) == [["b.x"]]
    assert modal_analysis(model).frequencies_hz[0] == 0.0
    # two free bodies tied together: one group with both
    spec["springs"].append({"name": "k3", "between": ["b.x", "a.y"], "k": 10.0})
    spec["bodies"].append({"name": "c", "mass": 1.0, "dofs": ["z"]})
    spec["bodies"].append({"name": "d", "mass": 1.0, "dofs": ["z"]})
    spec["springs"].append({"name": "k4", "between": ["c.z", "d.z"], "k": 10.0})
    with pytest.warns(RigidBodyModeWarning, match="c.z, d.z"):
        build_model(spec)


def test_no_warning_for_a_grounded_model(h, recwarn):
    h.two_dof()
    assert not [w for w in recwarn if issubclass(w.category, RigidBodyModeWarning)]
