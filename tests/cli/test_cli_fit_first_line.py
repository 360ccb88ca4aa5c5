"""`tbmcal fit` says what it does from its first moment: one line on a terminal's stderr before
the options are checked and the fit (config, data, numba) is imported and loaded, nothing in a
pipe or under --quiet."""

from __future__ import annotations

import io

import pytest

import tbmcal.app.fitting as fitting
from tbmcal import cli


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def stderr_at_start(monkeypatch):
    """Runs ``tbmcal fit`` with a terminal (or not) as stderr; returns what stderr held when
    the option check and the fit began, and the exit code."""

    def run(argv: list[str], tty: bool = True) -> tuple[dict[str, str], int]:
        err = _Terminal() if tty else io.StringIO()
        monkeypatch.setattr("sys.stderr", err)
        seen: dict[str, str] = {}
        check = cli._check_args

        def checking(args):
            seen["check"] = err.getvalue()
            check(args)

        def fake_fit(config, **kwargs):
            seen["fit"] = err.getvalue()
            raise fitting.FitInterrupted("stopped by the test")

        monkeypatch.setattr(cli, "_check_args", checking)
        monkeypatch.setattr(fitting, "fit", fake_fit)
        return seen, cli.main(argv)

    return run


def test_the_first_line_comes_before_the_option_check_and_the_load(stderr_at_start, tmp_path):
    seen, code = stderr_at_start(["fit", "configs/two_mass.yaml", "--out", str(tmp_path / "o")])
    first = "fit: loading configs/two_mass.yaml (config, data, model) …\n"
    assert seen["check"] == first and seen["fit"] == first
    assert code == cli.EXIT_FAILED  # (the fake fit's interruption)


def test_no_first_line_in_a_pipe_or_under_quiet(stderr_at_start, tmp_path):
    seen, _ = stderr_at_start(["fit", "configs/two_mass.yaml"], tty=False)
    assert seen["fit"] == ""
    seen, _ = stderr_at_start(["fit", "configs/two_mass.yaml", "--quiet"])
    assert seen["fit"] == ""
