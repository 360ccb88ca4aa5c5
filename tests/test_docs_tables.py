"""docs/real_data.md's results table is docs/make_tables.py's: between the script's markers,
with the rows the script writes (the figures themselves come from running it: `python
docs/make_tables.py --write`)."""

from __future__ import annotations

import importlib.util

import pandas as pd
from _helpers import ROOT


def _script():
    spec = importlib.util.spec_from_file_location("make_tables", ROOT / "docs" / "make_tables.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _measured(mt, name: str, ks: list[str], sensors: list[str]) -> dict:
    """What the script reads from the commands' files, with made-up figures."""
    n = len(mt.PUBLISHED[name])
    params = {k: {"value": 3000.0, "unit": "N/m"} for k in ks}
    params["modal_zeta"] = {"value": 0.008, "unit": "-"}
    fit = {"parameters": params, "objective_before": 1.5, "objective_after": 0.5, "nfev": 90,
           "nfev_total": 900, "nfev_stand_ins": {"frf": 400, "modal": 410}, "wall_time_s": 9.0,
           "verdict": {"status": "good", "reasons": []}}  # fmt: skip
    errors = pd.DataFrame({"sensor": sensors, "error_before_pct": [150.0] * len(sensors),
                           "error_after_pct": [50.0] * len(sensors)})  # fmt: skip
    modes = pd.DataFrame({"frequency_hz": mt.PUBLISHED[name]})
    ident = pd.DataFrame({"frequency_hz": mt.PUBLISHED[name], "damping_ratio": [0.005] * n})
    config = {"model": {"springs": [{"name": k, "k": "2.0e3"} for k in ks]}}
    return {"config": config, "fit": fit, "errors": errors, "before": modes, "after": modes,
            "identified": ident, "load": (1.0, 1.0)}  # fmt: skip


def test_the_real_data_table_is_the_scripts():
    mt = _script()
    made = mt.table({"one_story": _measured(mt, "one_story", ["k_story"], ["top_x"]),
                     "three_story": _measured(mt, "three_story", ["k1", "k2", "k3"],
                                              ["floor1_x", "floor2_x", "roof_x"])})  # fmt: skip
    doc = (ROOT / "docs" / "real_data.md").read_text(encoding="utf-8")
    block = doc[doc.index(mt.BEGIN) + len(mt.BEGIN) : doc.index(mt.END)].strip().splitlines()

    def first_cells(lines: list[str]) -> list[str]:
        return [ln.split("|")[1].strip() for ln in lines]

    assert first_cells(block) == first_cells(made.splitlines())
    # "before" is the config's model (its k, YAML 2.0e3), "after" against the data's README
    assert "| 1-story f [Hz] | 21.90 (k = 2000) |" in made and "21.9 (+0.0 %)" in made
    assert "(equal k = 2000)" in made and "900 (frf 400, modal 410, target 90)" in made
