"""``tbmcal identify``: the config layer and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from _helpers import CONFIGS, run_cli
from chain_logs import chain_config, write_chain_log
from identify_cases import FREQ_TOL, ZETA_TOL, match

from tbmcal.app.identify import identify
from tbmcal.config.schema import config_from_dict

THREE_STORY_HZ = (8.1, 25.2, 38.9)


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    d = tmp_path_factory.mktemp("chain")
    log = write_chain_log(d / "log.csv", seed=0)
    return d, log


def _write(d, cfg) -> str:
    path = d / "chain.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def test_config_layer_input_output_and_output_only(chain, tmp_path):
    d, log = chain
    cfg = config_from_dict(chain_config(log), base_dir=d)
    modes = identify(cfg, out=tmp_path, fmax=60.0)
    assert modes.method == "po-moesp" and modes.sensors == ("a1", "a3", "a4")
    df, dz = match(log.frequencies_hz, modes)
    assert np.all(np.abs(df) < FREQ_TOL) and np.all(np.abs(dz) < ZETA_TOL)
    text = (tmp_path / "measured_modes.csv").read_text().splitlines()
    cols = "index,kind,frequency_hz,damping_ratio,quality,method,shape_a1,shape_a3,shape_a4"
    assert text[0] == cols
    assert len(text) == 1 + len(modes)
    oo = identify(cfg, out=tmp_path, output_only=True, fmax=60.0, write=False)
    assert oo.method == "ssi-cov"
    unmeasured = chain_config(log, measured_force=False)  # the force is not in the log
    unmeasured["excitation"] = [{"dof": "m1.x", "sine": {"amplitude": 1.0, "frequency_hz": 5.0}}]
    no_force = config_from_dict(unmeasured, base_dir=d)
    assert identify(no_force, fmax=60.0, write=False).method == "ssi-cov"


def test_cli_json(chain, tmp_path):
    d, log = chain
    cfg = _write(d, chain_config(log))
    r = run_cli("identify", cfg, "--json", "--fmax", "60", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["modes"]
    assert [row["index"] for row in rows] == [1, 2, 3, 4]
    assert set(rows[0]["shape"]) == {"a1", "a3", "a4"}
    f = np.array([row["frequency_hz"] for row in rows])
    assert np.allclose(f, log.frequencies_hz, rtol=FREQ_TOL)
    assert (tmp_path / "measured_modes.csv").is_file()
    r = run_cli("identify", cfg, "--fmax", "60", "--out", tmp_path, "--output-only")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ssi-cov") and "zeta [%]" in r.stdout


def test_no_sensor_channel_is_exit_1(chain, tmp_path):
    d, log = chain
    cfg = chain_config(log)
    for s in cfg["sensors"]:
        del s["channel"]
    r = run_cli("identify", _write(d, cfg), "--out", tmp_path)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "chain.yaml" in lines[0] and "sensors" in lines[0], r.stderr


@pytest.mark.parametrize("band", [("--fmin", "30", "--fmax", "20"), ("--fmin", "5", "--fmax", "5")])
def test_empty_band_is_exit_1(chain, tmp_path, band):
    d, log = chain
    r = run_cli("identify", _write(d, chain_config(log)), *band, "--out", tmp_path)
    assert r.returncode == 1
    assert "--fmin" in r.stderr and "fmin < fmax" in r.stderr, r.stderr


def test_shake_table_three_peaks(tmp_path):
    r = run_cli("identify", CONFIGS / "berkeley_three_story.yaml", "--json", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["modes"]
    f = np.array([row["frequency_hz"] for row in rows])
    print("shake table:", np.round(f, 3), [round(100 * row["damping_ratio"], 2) for row in rows])
    for peak in THREE_STORY_HZ:
        assert np.min(np.abs(f / peak - 1)) < 0.02, (peak, f)
