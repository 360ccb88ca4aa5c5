"""One progress line on a terminal (stderr) for long work; silent in pipes and under --quiet."""

from __future__ import annotations

import sys
import time


class Progress:
    """``label: done/total unit, note, rate, ETA`` rewritten in place at most 5 times a second.

    enabled: None = only when stderr is a terminal. ``fresh`` in :meth:`update` is how many of
    ``done`` were worked on in this run (a resumed fit replays the rest); the rate and ETA use it.
    """

    def __init__(self, label: str, total: int, unit: str, enabled: bool | None = None):
        self.label, self.unit = label, unit
        self.total = max(int(total), 1)
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self.t0 = time.monotonic()
        self.last = -1.0
        self.shown = False

    def update(self, done: int, note: str = "", fresh: int | None = None) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.2 and done < self.total:
            return
        self.last = now
        elapsed = max(now - self.t0, 1e-9)
        rate = (done if fresh is None else fresh) / elapsed
        eta = f"{(self.total - done) / rate:.0f} s" if rate > 0 else "?"
        note = f", {note}" if note else ""
        sys.stderr.write(
            f"\r{self.label}: {done}/{self.total} {self.unit}{note}, {elapsed:.0f} s, ETA {eta}   "
        )
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()
