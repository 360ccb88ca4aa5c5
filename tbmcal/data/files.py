"""File checks and hashes shared by the log readers (and the batch's change detection)."""

from __future__ import annotations

import hashlib
import stat
from pathlib import Path

from ..exceptions import DataError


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
