"""Issue 21's hostile cases (docs/make_hostile_table.py holds them): each one run as a user
would type it, its exit code, the key words of its one error line, every input file unchanged
(sha256 before and after) and what it leaves on disk; and docs/hostile_cases.md is what the
cases produce."""

from __future__ import annotations

import importlib.util
import sys

import pytest
from _helpers import ROOT

_spec = importlib.util.spec_from_file_location("make_hostile_table",
                                               ROOT / "docs" / "make_hostile_table.py")  # fmt: skip
assert _spec is not None and _spec.loader is not None
table = importlib.util.module_from_spec(_spec)
sys.modules["make_hostile_table"] = table
_spec.loader.exec_module(table)

CASES = [
    pytest.param(c, id=c.name, marks=[pytest.mark.slow] if c.slow else []) for c in table.CASES
]


@pytest.mark.parametrize("case", CASES)
def test_hostile_case(case, tmp_path):
    seen, problems = table.run_case(case, tmp_path)
    assert not problems, f"{problems}\nstderr:\n{seen.err}"
    assert seen.code == case.code


def test_the_committed_table_lists_every_case_as_expected():
    """Every case has its row (case and expected as the script words them) and the committed
    run saw each as expected; the slow test below regenerates the whole table."""
    rows = [r for r in table.TABLE.read_text().splitlines() if r.startswith("| ") and
            not r.startswith("| case |")]  # fmt: skip
    assert len(rows) == len(table.CASES)
    for case, row in zip(table.CASES, rows, strict=True):
        assert row.startswith(f"| {case.name} | {case.expected} | exit {case.code}"), row
        assert row.endswith("(as expected) |"), row


@pytest.mark.slow
def test_the_committed_table_is_what_the_cases_produce(capsys):
    assert table.main(["--check"]) == 0, capsys.readouterr().out
