"""The test tiers: the default `pytest` leaves out `slow` and `bench`; .ci/run runs all three
(and fails when a tier collects nothing); README's test commands are .ci/run's."""

from __future__ import annotations

import re
import tomllib

from _helpers import ROOT

TIERS = ["pytest -q -n 2", "pytest -q -m slow", "pytest -q -m bench"]


def _ci_pytest_lines() -> list[str]:
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    return [ln.split("#")[0].strip() for ln in lines if ln.strip().startswith("pytest")]


def test_the_default_tier_leaves_out_slow_and_bench():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-m 'not slow and not bench'" in cfg["addopts"]
    assert {m.split(":")[0] for m in cfg["markers"]} == {"slow", "bench"}


def test_ci_runs_every_tier_and_fails_on_exit_code_5():
    ci = (ROOT / ".ci" / "run").read_text()
    assert _ci_pytest_lines() == TIERS
    assert "set -euo pipefail" in ci  # pytest's 5 (no tests collected) stops the run
    assert not re.search(r"pytest[^\n]*(\|\| *true|; *true|--suppress-no-test-exit-code)", ci)


def test_readme_tells_the_tiers_as_ci_runs_them():
    readme = (ROOT / "README.md").read_text()
    block = readme[readme.index("run the lint and the tests as `.ci/run` does") :]
    block = block[block.index("```sh") : block.index("```", block.index("```sh") + 5)]
    got = [ln.split("#")[0].strip() for ln in block.splitlines() if ln.strip().startswith("pytest")]
    assert got == TIERS
