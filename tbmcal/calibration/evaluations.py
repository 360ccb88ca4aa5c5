"""The evaluation log: cache, ``history.csv`` and resume.

``Evaluations`` turns a batch objective on physical parameters into an optimizer problem on the
unit cube. Every evaluation becomes one row of ``history.csv``::

    index, batch, stage, <one column per calibrated parameter, config names>, objective,
    status, best, elapsed_s, unit.<free parameter>..., residuals

``index`` counts evaluations from 0 over the whole run (resumes included); ``stage`` is the
search's phase that asked for the point (:attr:`Evaluations.stage`, set by the optimizer's
tracker); a stand-in log :meth:`~Evaluations.attach`-ed to this one writes its rows into the
same file, stage ``<name>:<phase>`` and its own objective, so the file holds every evaluation
of every stage (a resume hands those rows back to the stand-in's cache); ``status`` is
``ok`` or ``failed`` (non-finite objective, or at least ``penalty``); ``best`` is 1 when the
row improved the best objective so far; ``elapsed_s`` is wall time since the run started (s);
``unit.*`` are the exact unit-cube coordinates (what resume reads back); ``residuals`` is the
residual vector, space separated, when the problem has one and it is short (at most
``HISTORY_RESIDUALS_MAX`` values). Longer ones, such as waveform residuals, are kept in memory
for the most recent points only, and written to ``history_residuals.bin`` next to history.csv
(raw float64 records, see ``RESIDUALS_MAGIC``) when an optimizer asks for them (least squares)
or, with ``store_residuals``, for every evaluation: a resumed least-squares run reads them back
instead of simulating those points again. Rows are written whole and the file
is flushed after each batch (fsynced at most every FSYNC_INTERVAL_S), so a killed process loses
at most the batch in flight, a power cut at most the last second, and a
KeyboardInterrupt in a batch leaves only complete rows (a torn last line from a hard kill is
dropped on resume with the rest of its batch, which is evaluated again under the same batch
number; any other row that does not read back is an error naming its line).

Cache: a point is identified by its unit coordinates rounded to 12 decimals; it is evaluated at
most once. ``resume=True`` loads an existing history.csv into the cache: replaying the same
deterministic optimizer then reaches the state it was in without re-evaluating anything. A
point evaluated again only for a residual vector that is no longer at hand (neither in memory
nor in history_residuals.bin) is not a new evaluation: it adds no row (``n_recomputed``).
"""

from __future__ import annotations

import collections
import csv
import io
import math
import os
import struct
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tbmcal._io import atomic_write_text
from tbmcal.exceptions import ConfigError, DataError
from tbmcal.rundir_schema import STAND_IN_SEP, history_columns, stand_in_of

from .space import ParameterSpace

__all__ = ["Evaluations", "atomic_write_text", "load_history", "point_key"]

KEY_DECIMALS = 12
#: residual vectors longer than this are not written to history.csv (a waveform residual holds
#: every sample) and only the most recent RECENT_RESIDUALS of them stay in memory; a resumed
#: least-squares step that needs such a vector again recomputes it
HISTORY_RESIDUALS_MAX = 64
FSYNC_INTERVAL_S = 1.0  # history.csv reaches the disk at least this often (s)
RECENT_RESIDUALS = 256
#: history_residuals.bin: this header, then records of (row index, n) as two little-endian
#: int64 and n float64 values
RESIDUALS_MAGIC = b"TBMCALR1"
_RECORD = struct.Struct("<qq")


def point_key(x: Any) -> bytes:
    """Cache key of a unit-cube point: coordinates rounded to 12 decimals (-0.0 folded to 0)."""
    r = np.round(np.asarray(x, dtype=float), KEY_DECIMALS) + 0.0
    return r.tobytes()


#: batch_fn(targets) -> objectives (k,) | (objectives (k,), residuals (k, m)) | an iterator
#: yielding one objective (or (objective, residual vector)) per point, in order
BatchFunction = Callable[[list[dict[str, float]]], Any]


class Evaluations:
    """Problem adapter with cache and history log (see the module docstring).

    space: the ParameterSpace; batch_fn: called with one ``space.targets(x)`` dict per new point
    (every driven model name -> value, fixed parameters included); path: history.csv to write
    (None: no file); resume: load ``path`` first; residuals: batch_fn also returns residual
    vectors (enables ``residuals_batch``); penalty: objectives >= penalty count as failed;
    store_residuals: write every long residual vector to history_residuals.bin, not only those
    an optimizer asks for (for optimizers that will ask for them later, from the cache).
    """

    def __init__(
        self,
        space: ParameterSpace,
        batch_fn: BatchFunction,
        *,
        path: str | os.PathLike | None = None,
        resume: bool = False,
        residuals: bool = False,
        penalty: float | None = None,
        store_residuals: bool = False,
    ):
        self.space = space
        self.dim = space.dim
        self.names = space.free_names
        self._fn = batch_fn
        self.path = Path(path) if path is not None else None
        self.penalty = penalty
        self.has_residuals = bool(residuals)
        if residuals:
            self.residuals_batch = self._residuals_batch
        clash = set(space.names) & set(history_columns((), space.free_names))
        if clash:
            raise ConfigError(f"parameter name(s) {sorted(clash)} clash with history.csv columns")
        self.columns = history_columns(space.names, space.free_names)
        #: the search's phase, written in each new row's ``stage`` (the optimizer's tracker sets it)
        self.stage = ""
        self._log: Evaluations | None = self  # the log whose history.csv gets the rows
        self._prefix = ""  # an attached stand-in's name
        #: rows of attached stand-ins read on resume, by stand-in: (x, objective, residuals, ok)
        self.foreign: dict[str, list[tuple[np.ndarray, float, np.ndarray | None, bool]]] = {}
        self.rows = 0  # rows in history.csv, every stage's (this log's and attached ones')
        #: called with the number of new points before each batch, and of new evaluations after
        #: it (progress)
        self.before_batch: Callable[[int], None] | None = None
        self.on_batch: Callable[[int], None] | None = None
        self._cache: dict[bytes, tuple[float, np.ndarray | None]] = {}
        self._long_residuals: collections.deque[bytes] = collections.deque()
        self._index: dict[bytes, int] = {}  # point -> its row in history.csv
        self._stored: dict[bytes, tuple[int, int]] = {}  # point -> (offset, n) of its residuals
        self.store_residuals = bool(store_residuals)
        self.res_path = (
            None if self.path is None else self.path.with_name(f"{self.path.stem}_residuals.bin")
        )
        self.n_recomputed = 0  # points evaluated again only for their residual vector
        self.count = 0  # this objective's evaluations (loaded + new)
        self.n_loaded = 0
        self.n_evaluated = 0  # points evaluated by this process
        self.n_batches = 0
        self.best_objective = math.inf
        self.best_x: np.ndarray | None = None
        self._elapsed0 = 0.0
        self._t0 = time.monotonic()
        self._synced = -FSYNC_INTERVAL_S  # the first batch is synced
        if self.path is not None:
            if resume and self.path.exists():
                self._load()
                self._load_residuals()
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                atomic_write_text(self.path, _csv_line(self.columns))
                assert self.res_path is not None
                self.res_path.unlink(missing_ok=True)

    # -- problem interface -------------------------------------------------------------------
    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        """Objective values (k,) at unit-cube points X (k, n); cached points are not re-run."""
        X = self._prepare(X)
        return np.array([self._cache[k][0] for k in self._ensure(X)])

    def _residuals_batch(self, X: np.ndarray) -> np.ndarray:
        X = self._prepare(X)
        keys = self._ensure(X, need_residuals=True)
        out = np.array([self._cache[k][1] for k in keys])
        self._store(keys)
        return out

    def attach(self, log: Evaluations, name: str) -> None:
        """Write this (stand-in) log's rows into ``log``'s history.csv with stage
        ``<name>:<phase>``; its rows loaded there by a resume come back into this cache first
        (they are neither evaluated nor written again)."""
        self._log, self._prefix = log, str(name)
        for x, f, res, ok in log.foreign.pop(self._prefix, []):
            key = point_key(x)
            if key not in self._cache:
                self._cache[key] = (f, res)
                self.count += 1
                self.n_loaded += 1
                if ok and f < self.best_objective:
                    self.best_objective, self.best_x = f, x

    def detach(self) -> None:
        """Write no more rows and report no more batches (the search is over: later
        evaluations, such as the intervals' checks, are not the search's)."""
        self._log = None
        self.on_batch = None

    def lookup(self, x: Any) -> float | None:
        """The cached objective at x, or None."""
        hit = self._cache.get(point_key(np.asarray(x, dtype=float)))
        return None if hit is None else hit[0]

    def __len__(self) -> int:
        return len(self._cache)

    # -- internals ---------------------------------------------------------------------------
    def _prepare(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.dim:
            raise ValueError(f"expected points of dimension {self.dim}, found {X.shape}")
        return X

    def _ensure(self, X: np.ndarray, need_residuals: bool = False) -> list[bytes]:
        keys = [point_key(x) for x in X]
        todo: dict[bytes, np.ndarray] = {}
        for k, x in zip(keys, X, strict=True):
            hit = self._cache.get(k)
            if hit is not None and need_residuals and hit[1] is None:
                r = self._read_residuals(k)
                if r is not None:
                    self._cache[k] = (hit[0], r)
                    self._remember_long(k)
                    continue
            if hit is None or (need_residuals and hit[1] is None):
                todo.setdefault(k, x)
        if todo:
            self._run_batch(list(todo), np.array(list(todo.values())))
        return keys

    def _run_batch(self, keys: list[bytes], X: np.ndarray) -> None:
        targets = [self.space.targets(x) for x in X]
        rows: list[list[str]] = []
        log = self if self._log is None else self._log
        batch = log.n_batches
        log.n_batches += 1
        if log is not self:
            self.n_batches += 1
        new: list[bytes] = []
        if self.before_batch is not None:
            self.before_batch(len(X))
        try:
            out = self._fn(targets)
            for i, (f, r) in enumerate(self._results(out, len(X))):
                hit = self._cache.get(keys[i])
                if hit is not None:  # evaluated before, again only for its residual vector
                    self._cache[keys[i]] = (hit[0], r)
                    if r is not None and r.size > HISTORY_RESIDUALS_MAX:
                        self._remember_long(keys[i])
                    self.n_recomputed += 1
                    continue
                rows.append(self._record(keys[i], X[i], f, r, batch))
                new.append(keys[i])
        finally:
            if self._log is not None:
                self._log._write(rows)
            if rows and self.on_batch is not None:
                self.on_batch(len(rows))
            if self.store_residuals:
                self._store(new)

    def _results(self, out: Any, k: int) -> Iterator[tuple[float, np.ndarray | None]]:
        if isinstance(out, Iterator):
            n = 0
            for item in out:
                if n == k:
                    raise ValueError(f"batch function yielded more than {k} results")
                yield self._split_item(item)
                n += 1
            if n != k:
                raise ValueError(f"batch function yielded {n} results for {k} points")
            return
        if self.has_residuals:
            F, R = out
            F = np.asarray(F, dtype=float).reshape(-1)
            R = np.atleast_2d(np.asarray(R, dtype=float))
            if R.shape[0] != k:
                raise ValueError(f"batch function returned {R.shape[0]} residual rows for {k}")
        else:
            F, R = np.asarray(out, dtype=float).reshape(-1), None
        if F.shape[0] != k:
            raise ValueError(f"batch function returned {F.shape[0]} objectives for {k} points")
        for i in range(k):
            yield float(F[i]), (None if R is None else R[i])

    def _split_item(self, item: Any) -> tuple[float, np.ndarray | None]:
        if self.has_residuals:
            f, r = item
            return float(f), np.asarray(r, dtype=float).reshape(-1)
        return float(item), None

    def _record(self, key: bytes, x: np.ndarray, f: float, r, batch: int) -> list[str]:
        if math.isnan(f):
            f = math.inf
        ok = math.isfinite(f) and (self.penalty is None or f < self.penalty)
        best = ok and f < self.best_objective
        if best:
            self.best_objective, self.best_x = f, x.copy()
        self._cache[key] = (f, r)
        log = self if self._log is None else self._log
        index = log.rows
        log.rows += 1
        if log is not self:
            self.rows += 1
        self._index[key] = index
        long = r is not None and r.size > HISTORY_RESIDUALS_MAX
        if long:
            self._remember_long(key)
        stage = f"{self._prefix}{STAND_IN_SEP}{self.stage}" if self._prefix else self.stage
        row = [str(index), str(batch), stage]
        row += [repr(v) for v in self.space.values(x).values()]
        row += [repr(f), "ok" if ok else "failed", "1" if best else "0"]
        row += [f"{log._elapsed0 + time.monotonic() - log._t0:.3f}"]
        row += [repr(float(v)) for v in x]
        row += ["" if r is None or long else " ".join(repr(float(v)) for v in r)]
        self.count += 1
        self.n_evaluated += 1
        return row

    def _remember_long(self, key: bytes) -> None:
        """Keep a long residual vector in memory among the most recent RECENT_RESIDUALS."""
        self._long_residuals.append(key)
        while len(self._long_residuals) > RECENT_RESIDUALS:
            old = self._long_residuals.popleft()
            if old not in self._long_residuals:
                self._cache[old] = (self._cache[old][0], None)

    def _store(self, keys: list[bytes]) -> None:
        """Append the long residual vectors of keys (rows already in history.csv) that are not
        stored yet to history_residuals.bin."""
        if self.res_path is None:
            return
        todo = []
        for k in dict.fromkeys(keys):
            hit = self._cache.get(k)
            r = None if hit is None else hit[1]
            if r is None or r.size <= HISTORY_RESIDUALS_MAX or k in self._stored:
                continue
            if k in self._index:
                todo.append((k, np.ascontiguousarray(r, dtype="<f8")))
        if not todo:
            return
        with open(self.res_path, "ab") as f:
            offset = f.tell()
            if offset == 0:
                f.write(RESIDUALS_MAGIC)
                offset = len(RESIDUALS_MAGIC)
            buf = io.BytesIO()
            for k, r in todo:
                buf.write(_RECORD.pack(self._index[k], r.size))
                self._stored[k] = (offset + buf.tell(), r.size)
                buf.write(r.tobytes())
            f.write(buf.getvalue())
            f.flush()

    def _read_residuals(self, key: bytes) -> np.ndarray | None:
        at = self._stored.get(key)
        if at is None or self.res_path is None:
            return None
        offset, n = at
        with open(self.res_path, "rb") as f:
            f.seek(offset)
            data = f.read(8 * n)
        if len(data) != 8 * n:
            return None
        return np.frombuffer(data, dtype="<f8").astype(float)

    def _load_residuals(self) -> None:
        """Index history_residuals.bin (a torn last record from a hard kill is cut off)."""
        path = self.res_path
        if path is None or not path.exists():
            return
        by_index = {i: k for k, i in self._index.items()}
        size = path.stat().st_size
        with open(path, "rb") as f:
            if f.read(len(RESIDUALS_MAGIC)) != RESIDUALS_MAGIC:
                raise DataError(
                    "not a residuals file written by tbmcal (delete it to resume without it: "
                    "the points it held are then simulated again)",
                    file=str(path),
                )
            pos = len(RESIDUALS_MAGIC)
            while pos + _RECORD.size <= size:
                f.seek(pos)
                index, n = _RECORD.unpack(f.read(_RECORD.size))
                end = pos + _RECORD.size + 8 * n
                if n < 0 or end > size:
                    break
                key = by_index.get(index)
                if key is not None:
                    self._stored[key] = (pos + _RECORD.size, n)
                pos = end
        if pos < size:
            os.truncate(path, pos)

    def _write(self, rows: list[list[str]]) -> None:
        if self.path is None or not rows:
            return
        text = "".join(_csv_line(r) for r in rows)
        with open(self.path, "a", encoding="utf-8", newline="") as f:
            f.write(text)  # one write: a KeyboardInterrupt lands before or after it
            f.flush()  # in the OS from here on: a killed process loses nothing written
            now = time.monotonic()
            if now - self._synced >= FSYNC_INTERVAL_S:  # against power loss, not per batch
                os.fsync(f.fileno())
                self._synced = now

    def _load(self) -> None:
        assert self.path is not None
        raw = self.path.read_text(encoding="utf-8")
        if raw and not raw.endswith("\n"):  # torn last row from a hard kill: drop it
            raw = _drop_torn_batch(raw, self.columns)
            atomic_write_text(self.path, raw)
        lines = list(csv.reader(io.StringIO(raw)))
        old = [c for c in self.columns if c != "stage"]
        if lines and lines[0] == old:  # written before history.csv had stages: the target's
            lines = [[*line[:2], "stage" if i == 0 else "", *line[2:]] if line else line
                     for i, line in enumerate(lines)]  # fmt: skip
            atomic_write_text(self.path, "".join(_csv_line(line) for line in lines))
        if not lines or lines[0] != self.columns:
            found = lines[0] if lines else []
            raise ConfigError(
                f"cannot resume: history.csv has columns {found}, this run writes "
                f"{self.columns} (different parameters?)",
                file=str(self.path),
            )
        col = {c: i for i, c in enumerate(self.columns)}
        ucols = [col[f"unit.{n}"] for n in self.space.free_names]
        for lineno, line in enumerate(lines[1:], start=2):
            try:
                x, f, res, ok, batch, elapsed = self._parse_row(line, col, ucols)
            except ValueError as exc:
                raise DataError(
                    f"line {lineno}: {exc}: not a row tbmcal wrote (the file was edited or "
                    "damaged); delete that line and the ones after it to resume from the rows "
                    "before it, or run without --resume to start again",
                    file=str(self.path),
                ) from None
            self.rows += 1
            self.n_batches = batch + 1
            self._elapsed0 = elapsed
            name = stand_in_of(line[col["stage"]])
            if name is not None:  # a stand-in's row: its log takes it back (attach)
                self.foreign.setdefault(name, []).append((x, f, res, ok))
                continue
            key = point_key(x)
            self._cache[key] = (f, res)
            self._index.setdefault(key, self.rows - 1)
            if ok and f < self.best_objective:
                self.best_objective, self.best_x = f, x
            self.count += 1
        self.n_loaded = len(self._cache)

    def _parse_row(self, line: list[str], col: dict[str, int], ucols: list[int]):
        """One history.csv row: (x, objective, residuals, ok, batch, elapsed); ValueError
        saying what is wrong."""
        if len(line) != len(self.columns):
            found = "an empty line" if not line else f"{len(line)} fields"
            raise ValueError(f"expected {len(self.columns)} fields, found {found}")

        def num(name: str, i: int | None = None) -> float:
            text = line[col[name] if i is None else i]
            try:
                return float(text)
            except ValueError:
                raise ValueError(f"{name}: expected a number, found {text!r}") from None

        def integer(name: str) -> int:
            text = line[col[name]]
            try:
                return int(text)
            except ValueError:
                raise ValueError(f"{name}: expected an integer, found {text!r}") from None

        index = integer("index")
        if index != self.rows:
            raise ValueError(f"index {index} out of sequence (expected {self.rows})")
        batch = integer("batch")
        if batch < 0 or batch < self.n_batches - 1:
            raise ValueError(f"batch {batch} out of sequence (the row before is in batch "
                             f"{self.n_batches - 1})")  # fmt: skip
        for name in self.space.names:
            num(name)
        f = num("objective")
        status = line[col["status"]]
        if status not in ("ok", "failed"):
            raise ValueError(f"status: expected ok or failed, found {status!r}")
        x = np.array([num(f"unit.{n}", i) for n, i in zip(self.space.free_names, ucols,
                                                          strict=True)])  # fmt: skip
        if not np.all((x >= 0.0) & (x <= 1.0)):
            raise ValueError("unit.*: expected unit-cube coordinates in [0, 1]")
        elapsed = num("elapsed_s")
        r = line[col["residuals"]]
        try:
            res = np.array([float(v) for v in r.split()]) if r else None
        except ValueError:
            raise ValueError("residuals: expected numbers separated by spaces") from None
        return x, f, res, status == "ok", batch, elapsed


def _drop_torn_batch(raw: str, columns: Sequence[str]) -> str:
    """history.csv (``raw`` ends in a torn line) without the torn line and the rows of its
    batch before it: a batch is written in one write, so a cut one is incomplete; the resumed
    run evaluates that batch again under the same batch number instead of splitting it. (When
    the torn line is too short to tell its batch, only it goes.)"""
    cut = raw.rfind("\n") + 1
    lines, torn = raw[:cut].splitlines(keepends=True), raw[cut:].split(",")
    col = list(columns).index("batch") if "batch" in columns else -1
    if col < 0 or len(torn) <= col + 1:
        return raw[:cut]

    def batch(line: str) -> str | None:
        fields = next(csv.reader([line]), [])
        return fields[col] if len(fields) == len(columns) else None

    while len(lines) > 1 and batch(lines[-1]) == torn[col]:
        lines.pop()
    return "".join(lines)


def _csv_line(fields: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue()


def load_history(path: str | os.PathLike):
    """history.csv as a pandas DataFrame (a torn last line is ignored)."""
    import pandas as pd

    raw = Path(path).read_text(encoding="utf-8")
    if raw and not raw.endswith("\n"):
        raw = raw[: raw.rfind("\n") + 1]
    return pd.read_csv(io.StringIO(raw))
