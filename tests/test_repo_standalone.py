"""A clone of the repository is all a user needs.

Every example config passes ``tbmcal check`` with nothing but the repository (its logs are in
``measurements/``, the shake-table records included), run from the clone's top folder as the
README does, and reads no file outside the clone; no user-facing file (README, docs, configs,
measurements, the package) points at notes or data outside the repository.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest
import yaml
from _helpers import CONFIGS, ROOT, run_cli

CONFIG_FILES = sorted(CONFIGS.glob("*.yaml"))

#: what a user-facing file must not mention: the folder beside the repository and the
#: developers' notes kept there
FORBIDDEN = re.compile(r"\.\./shared|/work/shared|\bDOMAIN\b|\bDESIGN\b")
SCANNED = ("README.md", "docs", "configs", "measurements", "tbmcal")
SKIPPED_DIRS = {"__pycache__", ".pytest_cache", ".ruff_cache"}


def test_there_are_example_configs():
    assert len(CONFIG_FILES) >= 7, CONFIG_FILES


@pytest.mark.parametrize("config", CONFIG_FILES, ids=lambda p: p.name)
def test_every_config_checks_from_a_clone(config):
    """``tbmcal check configs/X.yaml`` exits 0 from the clone's top folder."""
    r = run_cli("check", config.relative_to(ROOT), "--quiet", cwd=ROOT)
    assert r.returncode == 0, f"tbmcal check {config.name}: exit {r.returncode}\n{r.stderr}"


def _paths(node: object, key: str = "") -> Iterator[tuple[str, str]]:
    """(key path, value) of every file a config names: ``file`` keys, at any depth."""
    if isinstance(node, Mapping):
        for k, v in node.items():
            sub = f"{key}.{k}" if key else str(k)
            if k == "file" and isinstance(v, str):
                yield sub, v
            elif k == "file" and isinstance(v, Mapping):
                yield from ((f"{sub}.{p}", f) for p, f in v.items() if isinstance(f, str))
            else:
                yield from _paths(v, sub)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, f"{key}[{i}]")


@pytest.mark.parametrize("config", CONFIG_FILES, ids=lambda p: p.name)
def test_config_files_are_inside_the_repository(config):
    """Every file a config reads exists and lies inside the repository (a relative path is
    looked up as tbmcal does: beside the config, else in the working directory, here the
    clone's top folder)."""
    data = yaml.safe_load(config.read_text(encoding="utf-8"))
    root = ROOT.resolve()
    for key, value in _paths(data):
        near = (config.parent / value).resolve()
        path = near if near.exists() else (ROOT / value).resolve()
        assert path.is_file(), f"{config.name}: {key}: {value} does not exist"
        assert path.is_relative_to(root), f"{config.name}: {key}: {value} is outside the repo"


def _text_files() -> Iterator[Path]:
    for entry in SCANNED:
        top = ROOT / entry
        files = [top] if top.is_file() else sorted(top.rglob("*"))
        for f in files:
            if not f.is_file() or SKIPPED_DIRS.intersection(f.relative_to(ROOT).parts):
                continue
            with open(f, "rb") as fh:
                if b"\0" in fh.read(8192):  # binary: images, compiled caches
                    continue
            yield f


def test_no_reference_outside_the_repository():
    """README, docs, configs, measurements and the package cite only the repository's own
    files: no ``../shared``, no DOMAIN.md or DESIGN.md (docs/references.md lists the sources,
    docs/config.md the config keys)."""
    hits = []
    for f in _text_files():
        text = f.read_text(encoding="utf-8", errors="replace")
        for n, line in enumerate(text.splitlines(), 1):
            if FORBIDDEN.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "references outside the repository:\n" + "\n".join(hits)


def test_the_shake_table_logs_are_in_the_repository():
    """The six Berkeley logs, their README and their licence (BSD 2-Clause) travel together."""
    folder = ROOT / "measurements" / "real" / "berkeley_shake_table"
    logs = sorted(p.name for p in folder.glob("*.csv"))
    assert len(logs) == 6, logs
    licence = (folder / "LICENSE.txt").read_text(encoding="utf-8")
    assert licence.startswith("BSD 2-Clause License") and "Chrystal Chern" in licence
    assert (folder / "README.md").is_file()
