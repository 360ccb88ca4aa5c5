"""The lock of a run directory: one live ``tbmcal fit`` (or ``batch``) at a time.

``<run dir>/.lock`` is created with ``O_CREAT | O_EXCL`` and holds a JSON line with the holder's
pid, host, process start time, command and start time (UTC). The holder also keeps an exclusive
``flock`` on it for its lifetime: the kernel drops that lock when the process ends, however it
ends (a ``kill -9`` included), so a lock left behind by a dead run is recognised as stale and
taken over (with a warning), never stuck; the same holds across hosts on a file system that
shares locks (NFSv4). Where ``flock`` is not available the pid decides: a lock of this host
whose pid is not alive (or now belongs to another process) is stale, a lock of another host is
respected (the message says which file to delete when that run is gone).

:func:`holder` reads a lock without touching it, by its pid (``tbmcal report`` uses it to tell
a running fit from a killed one; a lock of another host counts as held).
"""

from __future__ import annotations

import json
import os
import socket
import time
import warnings
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .exceptions import ConfigError, TbmcalWarning

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_NAME", "RunLock", "RunLocked", "holder", "read_lock"]

LOCK_NAME = ".lock"
_RETRY_S = 0.5  # a lock file just created: how long its creator may take to flock and fill it


class RunLocked(ConfigError):
    """The run directory is held by another live run."""


def _host() -> str:
    return socket.gethostname()


def _proc_start(pid: int) -> str | None:
    """The start time of process pid (Linux /proc, clock ticks since boot), or None."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    try:
        return stat.rsplit(")", 1)[1].split()[19]
    except IndexError:
        return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    except OSError:
        return False
    return True


def read_lock(path: str | os.PathLike) -> dict[str, Any] | None:
    """The lock file's content (pid, host, ...), {} when unreadable or empty, None when absent."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError:
        return {}
    try:
        info = json.loads(text)
    except ValueError:
        return {}
    return info if isinstance(info, dict) else {}


def _alive_by_pid(info: dict[str, Any]) -> bool | None:
    """True/False when the lock's holder can be checked from this host, else None."""
    pid = info.get("pid")
    if not isinstance(pid, int) or info.get("host") != _host():
        return None
    if not _pid_alive(pid):
        return False
    start = info.get("proc_start")
    now = _proc_start(pid)
    if start and now and start != now:  # the pid was reused by another process
        return False
    return True


def holder(run_dir: str | os.PathLike) -> dict[str, Any] | None:
    """The lock of run_dir when a live process holds it (as far as this host can tell: a lock
    of another host counts as live), else None. Reads only."""
    info = read_lock(Path(run_dir) / LOCK_NAME)
    if not info:
        return None
    return None if _alive_by_pid(info) is False else info


def _describe(info: dict[str, Any]) -> str:
    what = info.get("command") or "tbmcal"
    pid = info.get("pid", "?")
    host = info.get("host", "?")
    since = info.get("started_utc", "?")
    return f"{what} (pid {pid} on host {host}, started {since})"


class RunLock:
    """``with RunLock(run_dir, "tbmcal fit"):`` holds run_dir/.lock (see the module docstring).

    Raises RunLocked (exit 1 on the command line), naming the lock file and the holder's pid,
    when a live run holds the directory.
    """

    def __init__(self, run_dir: str | os.PathLike, command: str = "tbmcal fit"):
        self.path = Path(run_dir) / LOCK_NAME
        self.command = command
        self._fd: int | None = None

    # -- acquire / release ---------------------------------------------------------------------
    def acquire(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        deadline = time.monotonic() + _RETRY_S
        while True:
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
            except FileExistsError:
                got = self._take_over(deadline)
                if got:
                    return self
                time.sleep(0.02)
                continue
            if self._flock(fd):
                self._own(fd)
                return self
            os.close(fd)  # someone took it between our create and our flock: theirs now
            if time.monotonic() > deadline:
                self._refuse(read_lock(self.path) or {})
            time.sleep(0.02)

    def _take_over(self, deadline: float) -> bool:
        """Take an existing lock file when its holder is gone; refuse when it is alive.

        False: look again (the file went away, or its creator has not written it yet)."""
        info = read_lock(self.path)
        if info is None:
            return False
        try:
            fd = os.open(self.path, os.O_RDWR)
        except FileNotFoundError:
            return False
        try:
            if fcntl is not None:
                alive = not self._flock(fd)  # the holder's flock lasts as long as its process
            else:  # pragma: no cover - no flock: the pid decides
                alive = _alive_by_pid(info) is not False
            if alive:
                if not info.get("pid") and time.monotonic() <= deadline:
                    os.close(fd)
                    return False  # just created: its creator is still writing it
                self._refuse(info)
            if not self._same_file(fd):
                os.close(fd)
                return False  # released and created again meanwhile
            if info.get("pid"):
                warnings.warn(
                    f"{self.path}: took over the lock of {_describe(info)}, which is no "
                    "longer running",
                    TbmcalWarning,
                    stacklevel=4,
                )
            self._own(fd)
            return True
        except BaseException:
            if self._fd != fd:
                os.close(fd)
            raise

    def release(self) -> None:
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if self._same_file(fd):
                os.unlink(self.path)
        except OSError:
            pass
        finally:
            os.close(fd)  # drops the flock

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()

    # -- internals --------------------------------------------------------------------------------
    @staticmethod
    def _flock(fd: int) -> bool:
        if fcntl is None:  # pragma: no cover
            return True
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        except OSError:  # a file system without flock: the pid decides
            return True
        return True

    def _same_file(self, fd: int) -> bool:
        try:
            a, b = os.fstat(fd), os.stat(self.path)
        except OSError:
            return False
        return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)

    def _own(self, fd: int) -> None:
        pid = os.getpid()
        info = {
            "pid": pid,
            "host": _host(),
            "proc_start": _proc_start(pid),
            "command": self.command,
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        os.set_inheritable(fd, False)
        self._fd = fd

    def _refuse(self, info: dict[str, Any]) -> None:
        if info.get("host") not in (None, _host()):
            hint = f"; if that run is gone, delete {self.path}"
        else:
            hint = ""
        raise RunLocked(
            f"this run directory is in use by {_describe(info)}: wait for it to finish, stop "
            f"it, or use another --out{hint}",
            file=str(self.path),
        )
