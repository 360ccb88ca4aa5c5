"""One progress line on a terminal (stderr) for long work; silent in pipes and under --quiet."""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping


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

    def update(
        self,
        done: int,
        note: str = "",
        fresh: int | None = None,
        *,
        total: int | None = None,
        eta: str = "",
        bound: bool = False,
    ) -> None:
        """Show ``done`` of the total (``total`` replaces it: the work left changed). eta: the
        caller's estimate as text (StageClock.eta_text), or "" for (total - done) / rate;
        bound: the total is a budget the work may stop short of (shown ``≤``)."""
        if total is not None:
            self.total = max(int(total), 1)
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.2 and done < self.total:
            return
        self.last = now
        elapsed = max(now - self.t0, 1e-9)
        le = "≤" if bound else ""
        if not eta:
            rate = (done if fresh is None else fresh) / elapsed
            eta = f"{le}{(self.total - done) / rate:.0f} s" if rate > 0 else "?"
        note = f", {note}" if note else ""
        self.write(
            f"\r{self.label}: {done}/{le}{self.total} {self.unit}{note}, {elapsed:.0f} s, "
            f"ETA {eta}   "
        )

    def status(self, text: str) -> None:
        """``label: text, elapsed`` in place, for work without a count known ahead."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.2:
            return
        self.last = now
        self.write(f"\r{self.label}: {text}, {now - self.t0:.0f} s\x1b[K")

    def say(self, text: str) -> None:
        """One line of its own (on a terminal, like the progress line): what happens next."""
        if self.enabled:
            if self.shown:
                self.write("\n")
                self.shown = False
            self.write(f"{self.label}: {text}\n")
            self.shown = False

    def write(self, text: str) -> None:
        sys.stderr.write(text)
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


class StageClock:
    """The work left of stages run one after another, each within a budget of evaluations
    and timed on its own (a stand-in's evaluation costs no simulation, the target's do).

    A stage is finished once a later one has started: its budget then counts as what it used.
    A stage's time per evaluation is measured after its first batch (which may hold a one-time
    compile); the ETA is None until every stage with work left has been timed, or borrowed
    the time of the stage before it.
    """

    def __init__(self, budgets: Mapping[str, int], done: Mapping[str, int] | None = None):
        self.order = list(budgets)
        self.budget = {k: max(int(v), 0) for k, v in budgets.items()}
        self.done = {k: int((done or {}).get(k, 0)) for k in self.order}
        self.started: dict[str, tuple[float, int]] = {}  # end of the first batch: (time, done)
        self.latest: dict[str, float] = {}
        self.current = -1

    def record(self, stage: str, n: int) -> None:
        """``n`` evaluations of ``stage`` finished now."""
        now = time.monotonic()
        self.done[stage] = self.done.get(stage, 0) + int(n)
        if stage not in self.order:
            self.order.append(stage)
            self.budget[stage] = 0
        self.current = max(self.current, self.order.index(stage))
        if stage not in self.started:
            self.started[stage] = (now, self.done[stage])
        self.latest[stage] = now

    def _left(self, k: int) -> int:
        name = self.order[k]
        return 0 if k < self.current else max(self.budget[name] - self.done[name], 0)

    @property
    def total_done(self) -> int:
        return sum(self.done.values())

    @property
    def total(self) -> int:
        """Evaluations done plus the most the stages may still take."""
        return self.total_done + sum(self._left(k) for k in range(len(self.order)))

    def seconds_per_evaluation(self, stage: str) -> float | None:
        if stage not in self.started:
            return None
        t1, n1 = self.started[stage]
        n = self.done[stage] - n1
        return (self.latest[stage] - t1) / n if n > 0 else None

    def eta(self) -> tuple[float, list[str]]:
        """(seconds the timed stages' budgets left take at their measured rates, the stages
        with work left that are not timed yet)."""
        eta, untimed = 0.0, []
        for k, name in enumerate(self.order):
            left = self._left(k)
            spe = self.seconds_per_evaluation(name)
            if left and spe is None:
                untimed.append(name)
            elif left:
                eta += left * float(spe or 0.0)
        return eta, untimed

    def eta_text(self) -> str:
        """``≤95 s`` (a budget may not be used up), ``≤12 s + target ?`` while a stage with
        work left is not timed yet, ``?`` when none is."""
        eta, untimed = self.eta()
        if not untimed:
            return f"≤{eta:.0f} s"
        rest = " + ".join(f"{n} ?" for n in untimed)
        return f"≤{eta:.0f} s + {rest}" if eta > 0 else "?"
