"""Smoke tests of the real entry points in fresh processes (the other CLI tests call
tbmcal.cli.main in the test process): the console script, exit codes, stdout and stderr."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from _helpers import CONFIGS, run_cli


def test_the_console_script_runs_a_simulation(tmp_path):
    exe = shutil.which("tbmcal")
    if exe is None:
        pytest.skip("the tbmcal console script is not on PATH (pip install -e .)")
    out = tmp_path / "out"
    proc = subprocess.run([exe, "simulate", str(CONFIGS / "two_mass.yaml"), "--out", str(out),
                           "--quiet"], capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out / "simulated.csv").is_file() and (out / "rms.csv").is_file()


def test_python_m_tbmcal_cli_exit_codes_and_streams(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nmodel: {bodies: []}\n")
    proc = run_cli("check", bad, isolated=True)
    assert proc.returncode == 1 and proc.stderr.startswith("tbmcal: error:"), proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    proc = run_cli("frobnicate", isolated=True)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def test_in_process_and_subprocess_runs_agree(tmp_path):
    """run_cli's in-process mode gives what a fresh process gives: code, stdout, stderr."""
    args = ("check", CONFIGS / "two_mass.yaml")
    a, b = run_cli(*args), run_cli(*args, isolated=True)
    assert (a.returncode, a.stdout, a.stderr) == (b.returncode, b.stdout, b.stderr)
