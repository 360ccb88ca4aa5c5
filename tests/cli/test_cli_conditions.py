"""A config with several measurements (operating conditions) in check, simulate and modal."""

from __future__ import annotations

import pandas as pd
import yaml
from _helpers import CONFIGS, ROOT

from tbmcal.cli import main

LOGS = ROOT / "measurements" / "batch_demo"


def _config(tmp_path):
    data = yaml.safe_load((CONFIGS / "synthetic_recovery.yaml").read_text())
    base = {k: v for k, v in data["measurement"].items() if k not in ("file", "segment")}
    data["measurement"] = [
        {**base, "file": str(LOGS / "2026-12-01T0800_synthetic_truth.csv")},
        {**base, "file": str(LOGS / "2026-12-05T0800_synthetic_k2drift25pct.csv")},
    ]
    path = tmp_path / "two_conditions.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_check_validates_every_condition(tmp_path, capsys):
    cfg = _config(tmp_path)
    assert main(["check", str(cfg), "--json"]) == 0
    quality = pd.DataFrame(yaml.safe_load(capsys.readouterr().out)["quality"])
    assert sorted(set(quality["condition"])) == [1, 2]

    data = yaml.safe_load(cfg.read_text())
    data["measurement"][1]["file"] = str(tmp_path / "missing.csv")
    cfg.write_text(yaml.safe_dump(data))
    assert main(["check", str(cfg)]) == 1
    assert "missing.csv" in capsys.readouterr().err


def test_simulate_one_condition_and_modal(tmp_path, capsys):
    cfg = _config(tmp_path)
    rms = {}
    for n in (1, 2):
        out = tmp_path / f"c{n}"
        assert main(["simulate", str(cfg), "--condition", str(n), "--out", str(out)]) == 0
        rms[n] = pd.read_csv(out / "rms.csv").set_index("sensor")["rms"]
    assert not rms[1].equals(rms[2])  # each condition has its own measured forces
    assert main(["simulate", str(cfg), "--condition", "3", "--out", str(tmp_path / "x")]) == 1
    assert "--condition: condition 3 does not exist" in capsys.readouterr().err
    params = tmp_path / "p.yaml"
    params.write_text("k1: 4.0e6\n")
    assert main(["modal", str(cfg), "--params", str(params), "--out", str(tmp_path / "m")]) == 0
