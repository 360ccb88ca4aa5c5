"""Templates through the model builder: no rigid-body modes, plausible natural frequencies."""

import math
import warnings

import numpy as np
import pytest

from tbmcal.exceptions import RigidBodyModeWarning
from tbmcal.model import build_model, modal_analysis, rigid_body_dofs
from tbmcal.model.templates import defaults


@pytest.mark.parametrize("name", ["tbm_main_drive", "tbm_reduced"])
def test_builds_without_rigid_body_modes(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RigidBodyModeWarning)
        model = build_model({"template": name})
    assert rigid_body_dofs(model) == []
    M, C, K = model.matrices()
    assert M.shape == K.shape == C.shape == (len(model.dof_names),) * 2
    np.testing.assert_allclose(K, K.T, rtol=1e-12, atol=1e-6 * np.abs(K).max())
    modes = modal_analysis(model)
    assert modes.frequencies_hz[0] > 0.5


def test_drive_rotation_is_held_by_the_speed_control():
    # the only otherwise-free motion (the whole drive train turning) sits at drive_control_hz
    for hz in (0.8, 1.5):
        modes = modal_analysis(
            build_model({"template": "tbm_main_drive", "parameters": {"drive_control_hz": hz}})
        )
        assert modes.frequencies_hz[0] == pytest.approx(hz, rel=0.05)
        assert modes.dominant_dof[0] == "cutterhead.rz"


def test_structural_modes_in_the_published_band():
    # sanity, not a fit: [B] reports 17.44 / 19.23 / 21.39 Hz (overturning with lateral
    # translation); the template's beam-front overturning pair must fall in 10-30 Hz
    modes = modal_analysis(build_model({"template": "tbm_main_drive"}))
    rows = [(f, d) for f, d in zip(modes.frequencies_hz, modes.dominant_dof, strict=True)]
    tilt = [f for f, d in rows if d in ("beam_front.rx", "beam_front.ry")]
    assert tilt and 10.0 < min(tilt) < 30.0
    # the axial mode of the cutterhead on the rock is above the lateral ones ([B])
    axial = max(f for f, d in rows if d == "cutterhead.z")
    lateral = min(f for f, d in rows if d in ("cutterhead.x", "cutterhead.y"))
    assert axial > lateral


def test_modal_damping_variant_is_classical():
    model = build_model({"template": "tbm_reduced", "parameters": {"modal_zeta": 0.03}})
    modes = modal_analysis(model)
    assert np.all(np.abs(modes.damping_ratios - 0.03) < 1e-6)


def test_per_spring_damping_ratio_near_zeta():
    modes = modal_analysis(build_model({"template": "tbm_reduced"}))
    z = defaults("tbm_reduced")
    assert np.all(modes.damping_ratios > 0.5 * z["zeta"])
    assert np.all(modes.damping_ratios < 2.0 * max(z["zeta"], z["zeta_contact"]))
    assert math.isfinite(float(modes.frequencies_hz[-1]))
