"""``tbm_reduced``: the shared structure (:mod:`._structure`) alone, the drive train (ring,
pinions, motors) lumped into the cutterhead and shell; no torsion."""

from __future__ import annotations

from typing import Any

from ._common import Param, check_positive
from ._structure import POSITIVE_DERIVED, STRUCTURE, damping, explicit, structure

NAME = "tbm_reduced"
DESCRIPTION = (
    "cutterhead, shield, main beam front and middle, gripper: axial, lateral, vertical "
    "and overturning DOFs (20), for test beds and quick studies"
)

P = Param

REDUCED_PARAMS: dict[str, Param] = {
    p.name: p
    for p in [
        *STRUCTURE,
        P("cutterhead.mass", 1.68e5, "kg", "cutterhead + ring gear (est.)"),
        P("cutterhead.inertia.rx", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
        P("cutterhead.inertia.ry", 7.6e5, "kg·m²", "disc R 4.265 m, 1.5 m thick"),
    ]
}
REDUCED_PARAMS["shield.mass"] = P("shield.mass", 1.42e5, "kg", "shell + drive units (est.)")


def build_reduced(v: dict[str, Any], key: str) -> dict[str, Any]:
    """Explicit form of ``tbm_reduced`` (no drive train, no torsion) from resolved ``v``."""
    check_positive(v, POSITIVE_DERIVED, key)
    bodies, springs = structure(v, ["x", "y", "z", "rx", "ry"], drive=False)
    return explicit(bodies, springs, damping(v))


#: what the registry takes (tbmcal/model/templates/__init__.py)
build, PARAMS = build_reduced, REDUCED_PARAMS


__all__ = ["REDUCED_PARAMS", "build_reduced"]
