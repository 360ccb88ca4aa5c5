"""File checks and hashes shared by the log readers (and the batch's change detection)."""

from __future__ import annotations

import hashlib
import stat
from pathlib import Path

from ..exceptions import DataError


def excerpt(value: object, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters with the full length said: a message quotes
    a short excerpt of bad bytes, never a whole binary cell or header."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(str(value))} characters)"


def names_excerpt(names: list[str], limit: int = 12) -> str:
    """The first ``limit`` names, each cut by :func:`excerpt` (a column list in a message)."""
    shown = [n if len(n) <= 40 else excerpt(n) for n in names[:limit]]
    more = f", ... ({len(names)} in all)" if len(names) > limit else ""
    return ", ".join(shown) + more


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def check_file(path: Path) -> None:
    """DataError unless ``path`` is an existing, non-empty file."""
    src = str(path)
    if not path.exists():
        raise DataError("file not found", file=src)
    if path.is_dir():
        raise DataError("expected a file, found a directory", file=src)
    mode = path.stat().st_mode
    if not stat.S_ISREG(mode):
        kind = ("a character device" if stat.S_ISCHR(mode) else "a block device"
                if stat.S_ISBLK(mode) else "a named pipe (FIFO)" if stat.S_ISFIFO(mode)
                else "a socket" if stat.S_ISSOCK(mode) else "a special file")  # fmt: skip
        raise DataError(f"not a regular file: found {kind}; give the log file itself", file=src)
    if path.stat().st_size == 0:
        raise DataError("the file is empty (0 bytes)", file=src)
