"""Every fenced ``python`` block of the README and docs/*.md runs as written, from a folder
holding the repository's configs and measurements (so nothing is written into the checkout).
A block that runs a fit is in the slow tier; the others run in the default one."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _blocks() -> list:
    out = []
    for doc in DOCS:
        for i, m in enumerate(FENCE.finditer(doc.read_text(encoding="utf-8"))):
            code = m.group(1)
            slow = "tbmcal.fit(" in code or "run_batch(" in code
            marks = [pytest.mark.slow] if slow else []
            out.append(pytest.param(doc.name, code, id=f"{doc.name}[{i}]", marks=marks))
    return out


def test_the_docs_have_python_examples():
    assert len(_blocks()) >= 2  # README's and docs/templates.md's


@pytest.mark.parametrize(("doc", "code"), _blocks())
def test_example_runs(doc, code, tmp_path):
    for name in ("configs", "measurements"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0, f"{doc}: {res.stderr[-2000:]}"
