"""Template ``two_mass_chain``: ground - k1 - m1 - k2 - m2, along x."""

from __future__ import annotations

from typing import Any

from tbmcal.model.templates._common import Param

PARAMETERS = {p.name: p for p in (
    Param("m1", 100.0, "kg", "first mass"),
    Param("m2", 50.0, "kg", "second mass"),
    Param("k1", 1.0e6, "N/m", "ground to m1"),
    Param("k2", 5.0e5, "N/m", "m1 to m2"),
)}  # fmt: skip


def build(v: dict[str, Any], key: str) -> dict[str, Any]:
    """The explicit form: two bodies with one DOF each and two springs."""
    bodies = [{"name": m, "mass": v[m], "dofs": ["x"]} for m in ("m1", "m2")]
    springs = [{"name": "k1", "between": ["m1.x", "ground"], "k": v["k1"], "c": 0.0},
               {"name": "k2", "between": ["m2.x", "m1.x"], "k": v["k2"], "c": 0.0}]  # fmt: skip
    return {"bodies": bodies, "springs": springs}


NAME, DESCRIPTION = "two_mass_chain", "two masses in a chain along x"
