"""Layer 3: bodies, springs and gauges → M, C, K and the nonlinear springs; modal analysis;
the names of calibrated values (:mod:`.values`)."""

from .build import build_model, rigid_body_dofs
from .modal import Modes, modal_analysis, undamped_modes
from .model import Body, Damping, Mesh, MeshError, Model, NonlinearSprings, Spring
from .values import ValueName

__all__ = [
    "Body",
    "Damping",
    "Mesh",
    "MeshError",
    "Model",
    "Modes",
    "NonlinearSprings",
    "Spring",
    "ValueName",
    "build_model",
    "modal_analysis",
    "rigid_body_dofs",
    "undamped_modes",
]
