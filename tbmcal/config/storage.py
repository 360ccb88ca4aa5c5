"""Where an optuna study is kept: ``journal:PATH`` or ``sqlite:///PATH`` (files tbmcal checks
before the fit starts), or another database URL (checked by its driver).

A relative path in the config's ``calibrate.optimizer.storage`` is taken from the config's
folder, like every other path of a config; ``--storage`` on the command line from the working
directory.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from ..exceptions import ConfigError

__all__ = ["check_storage_file", "resolve_storage", "storage_file"]

_SQLITE = "sqlite:///"
_JOURNAL = "journal:"


def storage_file(url: str) -> Path | None:
    """The file of a journal: or sqlite:/// storage (None for other URLs or in-memory)."""
    if url.startswith(_JOURNAL):
        return Path(url[len(_JOURNAL) :])
    if url.startswith(_SQLITE):
        rest = url[len(_SQLITE) :].split("?", 1)[0]
        return Path(rest) if rest and rest != ":memory:" else None
    return None


def resolve_storage(url: str | None, base_dir: Path) -> str | None:
    """url with a relative journal:/sqlite:/// path made absolute from base_dir."""
    if not url:
        return url
    f = storage_file(url)
    if f is None or f.is_absolute():
        return url
    prefix = _JOURNAL if url.startswith(_JOURNAL) else _SQLITE
    query = url[len(_SQLITE) :].split("?", 1)[1:] if prefix == _SQLITE else []
    return prefix + str(base_dir / f) + ("?" + query[0] if query else "")


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    return "a special file"


def check_storage_file(url: str, key: str, file: str | None = None) -> None:
    """ConfigError naming ``key`` when the storage's file cannot hold a study: it is a
    directory or a device, or its folder is missing or cannot be written (a read-only mount)."""
    f = storage_file(url)
    if f is None:
        return
    if f.exists():
        mode = f.stat().st_mode
        if not stat.S_ISREG(mode):
            raise ConfigError(
                f"{f}: expected a regular file (or a new one) for the optuna study, found "
                f"{_kind(mode)}",
                key=key,
                file=file,
            )
    folder = f.parent if str(f.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(
            f"{f}: cannot create the study there: the folder {folder} does not exist",
            key=key,
            file=file,
        )
    try:  # os.access says yes to root on a read-only mount or a virtual file system
        fd, tmp = tempfile.mkstemp(prefix=".tbmcal-probe-", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise ConfigError(
            f"{f}: cannot write the study there: {folder} is not writable ({exc.strerror or exc})",
            key=key,
            file=file,
        ) from None
