"""File checks and hashes shared by the log readers (and the batch's change detection)."""

from __future__ import annotations

import hashlib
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
    if path.stat().st_size == 0:
        raise DataError("the file is empty (0 bytes)", file=src)
