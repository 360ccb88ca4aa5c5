"""A sensor's SI unit follows its quantity and whether it reads rotations (rad) or translations
(m), in rms.csv as in sweep.csv."""

from __future__ import annotations

import pandas as pd
import yaml
from _helpers import CONFIGS

from tbmcal.app.commands import simulate
from tbmcal.simulation.sensors import Sensor


def test_units_of_translations_rotations_and_quantities():
    assert Sensor("a", {"head.x": 1.0}).unit == "m/s2"
    assert Sensor("v", {"head.x": 1.0}, quantity="velocity").unit == "m/s"
    assert Sensor("t", {"ring.rz": 1.0}, quantity="displacement").unit == "rad"
    assert Sensor("w", {"ring.rz": 1.0, "head.rz": -1.0}, quantity="velocity").unit == "rad/s"
    assert Sensor("r", {"ring.rx": 1.0}).unit == "rad/s2"
    # a gauge mixing a translation and a rotation reads a translation (m)
    assert Sensor("mix", {"head.x": 1.0, "head.rz": 0.8}, quantity="displacement").unit == "m"


def test_rms_csv_labels_the_torsion_sensors_in_rad(tmp_path):
    data = yaml.safe_load((CONFIGS / "tbm_main_drive.yaml").read_text())
    data["model"]["duration_s"] = 2.0
    cfg = tmp_path / "short.yaml"
    cfg.write_text(yaml.safe_dump(data, sort_keys=False))
    simulate(cfg, out=tmp_path / "run")
    units = pd.read_csv(tmp_path / "run" / "rms.csv").set_index("sensor")["units"]
    for s in data["sensors"]:
        rot = all(
            str(d).endswith((".rx", ".ry", ".rz")) for d in (s.get("gauge") or {s.get("dof"): 1})
        )
        q = s.get("quantity", "acceleration")
        expect = {"acceleration": "m/s2", "velocity": "m/s", "displacement": "m"}[q]
        expect = expect.replace("m", "rad", 1) if rot else expect
        assert units[s["name"]] == expect, s
    assert (units == "rad").sum() >= 3  # pinion, ring and cutterhead torsion
