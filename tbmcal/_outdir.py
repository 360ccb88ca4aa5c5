"""Which folders tbmcal may write into: its own, new or empty ones, never over the user's files.

A folder tbmcal writes outputs into (a run directory, a batch directory, the folder ``--out``
names) gets a marker file, ``.tbmcal`` (one JSON line: ``{"tbmcal": VERSION, "command": ...}``),
when tbmcal first claims it. :func:`claim` accepts a folder that does not exist yet, is empty,
holds the marker, or is a run directory of an earlier tbmcal without the marker (its fit.json
carries ``tbmcal_version``). It refuses, with a ConfigError naming the option or key the folder
came from:

- a folder holding files tbmcal did not write (``errors.md`` of the user's own, photos, ...);
- the folder of one of the command's inputs (the config, a measurement log, a load file): a
  fit's ``signals.csv`` or ``history.csv`` would replace a log of the same name;

unless the user says so (``--overwrite`` on the command line, :func:`allow_overwrite` in
Python). Even then a file that *is* one of the inputs is never written over.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

from .exceptions import ConfigError

__all__ = ["MARKER", "allow_overwrite", "claim", "is_tbmcal_dir", "mark", "overwrite_allowed"]

MARKER = ".tbmcal"
#: files a folder may hold and still count as empty (editors', file managers' and tbmcal's lock)
_IGNORED = {".lock", ".DS_Store", "Thumbs.db", "desktop.ini"}

#: what a fit writes into its run directory
FIT_OUTPUTS = frozenset({
    "fit.json", "errors.csv", "errors.md", "history.csv", "history_residuals.bin", "signals.csv",
    "calibrated.yaml", "optimizer_state.json", "study.db", "mcmc_state.npz",
})  # fmt: skip
#: every file name tbmcal writes into an output folder (the other commands', reports, batches)
OUTPUTS = FIT_OUTPUTS | {
    "simulated.csv", "rms.csv", "loads.csv", "modes.csv", "measured_modes.csv", "sweep.csv",
    "sweep.png", "report.html", "report.md", "summary.csv", "drift.csv", "drift.png",
}  # fmt: skip

_overwrite: ContextVar[bool] = ContextVar("tbmcal_overwrite", default=False)


def overwrite_allowed() -> bool:
    """True inside :func:`allow_overwrite` (the command line's ``--overwrite``)."""
    return _overwrite.get()


@contextmanager
def allow_overwrite(on: bool = True) -> Iterator[None]:
    """Within the block, :func:`claim` writes into foreign folders and the inputs' folders."""
    token = _overwrite.set(bool(on))
    try:
        yield
    finally:
        _overwrite.reset(token)


def is_tbmcal_dir(path: str | os.PathLike) -> bool:
    """The folder holds tbmcal's marker, or is a run directory of an earlier tbmcal (a fit.json
    object with ``tbmcal_version``)."""
    p = Path(path)
    if (p / MARKER).is_file():
        return True
    try:
        fit = json.loads((p / "fit.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(fit, dict) and "tbmcal_version" in fit


def _foreign(p: Path) -> list[str]:
    try:
        names = sorted(os.listdir(p))
    except OSError:
        return []
    return [n for n in names if n not in _IGNORED and not n.startswith(f".{MARKER}")]


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def claim(
    path: str | os.PathLike,
    *,
    key: str,
    file: str | None = None,
    inputs: Iterable[str | os.PathLike] = (),
    input_dirs: Iterable[str | os.PathLike] = (),
    command: str = "tbmcal",
    create: bool = True,
    writes: Iterable[str] = OUTPUTS,
) -> Path:
    """Make ``path`` tbmcal's folder (created, marker written) or raise ConfigError naming
    ``key`` (``--out``, ``output.dir``, ``name``) and the config ``file``; see the module
    docstring. inputs: the files the command reads (one named as a file the command writes,
    ``writes``, is refused even with ``--overwrite``; the folder of an input is refused unless
    it is tbmcal's own: ``tbmcal simulate reports/x/calibrated.yaml`` may write beside it);
    input_dirs: folders the command reads as a whole (a batch's DATA_DIR); create=False only
    checks."""
    p = Path(path)
    inputs = [Path(i) for i in inputs]
    hint = "give another folder (a new or empty one), or --overwrite to write there anyway"
    in_dir = [i for i in inputs if i.parent.exists() and p.exists() and _same(i.parent, p)]
    for d in input_dirs:
        if p.exists() and _same(Path(d), p):
            raise ConfigError(
                f"{p}: expected a folder for the outputs, found the data folder this command "
                "reads its logs from (the outputs would be read back as logs); give another "
                "folder (a subfolder is fine)",
                key=key,
                file=file,
            )
    writes = set(writes)
    for i in in_dir:
        if i.name in writes:
            raise ConfigError(
                f"{p}: refusing to write {i.name} there: it is an input of this run ({i}); "
                "give another folder",
                key=key,
                file=file,
            )
    if p.exists() and not overwrite_allowed() and not is_tbmcal_dir(p):
        if in_dir:
            names = ", ".join(sorted({i.name for i in in_dir}))
            raise ConfigError(
                f"{p}: expected a folder for the outputs, found the folder of this run's inputs "
                f"({names}); {hint}",
                key=key,
                file=file,
            )
        foreign = _foreign(p)
        if foreign:
            shown = ", ".join(foreign[:4]) + (", ..." if len(foreign) > 4 else "")
            raise ConfigError(
                f"{p}: expected a new, empty or tbmcal run folder, found {len(foreign)} "
                f"entries tbmcal did not write ({shown}); {hint}",
                key=key,
                file=file,
            )
    if not create:
        return p
    try:
        return mark(p, command)
    except OSError as exc:
        raise ConfigError(
            f"{p}: cannot write there: {exc.strerror or exc}", key=key, file=file
        ) from None


def mark(path: str | os.PathLike, command: str = "tbmcal") -> Path:
    """Create the folder (and its parents) and write tbmcal's marker into it, unless there."""
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    marker = p / MARKER
    if not marker.exists():
        from . import __version__

        marker.write_text(json.dumps({"tbmcal": __version__, "command": command}) + "\n")
    return p
