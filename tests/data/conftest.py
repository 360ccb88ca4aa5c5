"""Shared fixtures for the measurements-layer tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
BERKELEY = REPO / "measurements" / "real" / "berkeley_shake_table"


@pytest.fixture
def berkeley() -> Path:
    """The real Xsens shake-table logs (in the repository, measurements/real/)."""
    return BERKELEY


@pytest.fixture
def signals():
    """A small multi-channel log: time (s), dict of channels, sample rate (Hz)."""
    fs = 200.0
    t = np.arange(2000) / fs
    rng = np.random.default_rng(3)
    ch = {
        "a1": 0.3 * np.sin(2 * np.pi * 5 * t) + 0.01 * rng.standard_normal(t.size),
        "a2": 0.2 * np.sin(2 * np.pi * 12 * t + 0.3) + 0.01 * rng.standard_normal(t.size),
        "f1": 1e3 * np.cos(2 * np.pi * 3 * t) + rng.standard_normal(t.size),
    }
    return t, ch, fs


@pytest.fixture
def write_csv():
    """The CSV writer helper below."""
    return _write_csv


def _write_csv(path: Path, t, ch, *, delimiter=",", header=True, pre=(), time_name="time"):
    """Write a CSV with optional metadata lines ``pre`` before the header."""
    names = [time_name, *ch]
    cols = np.column_stack([t, *ch.values()])
    with open(path, "w", encoding="utf-8") as f:
        for line in pre:
            f.write(line + "\n")
        if header:
            f.write(delimiter.join(names) + "\n")
        for row in cols:
            f.write(delimiter.join(repr(float(v)) for v in row) + "\n")
    return path
