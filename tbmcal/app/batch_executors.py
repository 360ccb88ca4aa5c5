"""Where a batch's logs run: inline, in a process pool or on a dask scheduler, and the live
progress line over them."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import sys
import warnings
from typing import Any

from .._progress import Progress
from ..exceptions import ConfigError
from .batch_worker import _calibrate_log


# -- executors ---------------------------------------------------------------------------------
class _Inline:
    """Runs each job on submit, in this process."""

    capacity = 1

    def submit(self, job: dict[str, Any]) -> cf.Future:
        f: cf.Future = cf.Future()
        out = _calibrate_log(job)
        if out["failure_kind"] == "interrupted":
            raise KeyboardInterrupt
        f.set_result(out)
        return f

    def wait(self, futs: list) -> list:
        return [f for f in futs if f.done()]

    def close(self, cancel: bool = False) -> None:
        pass


#: one thread per worker process: N workers use N cores (as Dask's nanny does); without it each
#: worker's BLAS starts a thread per core and the fits run about twice as slow
_SINGLE_THREAD_ENV = {
    k: "1"
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
}


class _Pool:
    """A spawn-context process pool of single-threaded workers."""

    def __init__(self, workers: int):
        ctx = multiprocessing.get_context("spawn")
        self.capacity = workers
        # children inherit the environment when they start (on the first submits), so it is
        # set for the pool's lifetime; this process's BLAS and numba are already initialised
        self._saved = {k: os.environ.get(k) for k in _SINGLE_THREAD_ENV}
        os.environ.update(_SINGLE_THREAD_ENV)
        self.ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                         initializer=_worker_warnings)  # fmt: skip

    def submit(self, job: dict[str, Any]) -> cf.Future:
        return self.ex.submit(_calibrate_log, job)

    def wait(self, futs: list) -> list:
        done, _ = cf.wait(futs, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def close(self, cancel: bool = False) -> None:
        self.ex.shutdown(wait=True, cancel_futures=cancel)
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"tbmcal: warning: {message}", file=sys.stderr)


def _worker_warnings() -> None:
    """A worker process prints warnings as the command line does: one ``tbmcal: warning:``
    line, without Python's file:line and source line."""
    warnings.showwarning = _show_warning


class _Dask:
    """A Dask distributed client (address or Client)."""

    def __init__(self, scheduler: Any):
        try:
            import distributed
        except ImportError:
            raise ConfigError(
                "--scheduler needs Dask distributed: pip install 'tbmcal[distributed]'",
                key="scheduler",
            ) from None
        self.distributed = distributed
        if isinstance(scheduler, distributed.Client):
            self.client, self.own = scheduler, False
        else:
            try:
                self.client = distributed.Client(str(scheduler), timeout="30s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(
                    f"cannot connect to the Dask scheduler at {scheduler}: {exc}",
                    key="scheduler",
                ) from None
            self.own = True
        n = len(self.client.scheduler_info().get("workers", {}))
        self.capacity = max(n, 1) * 4

    def submit(self, job: dict[str, Any]):
        return self.client.submit(_calibrate_log, job, pure=False)

    def wait(self, futs: list) -> list:
        done = self.distributed.wait(futs, return_when="FIRST_COMPLETED").done
        return list(done)

    def close(self, cancel: bool = False) -> None:
        if self.own:
            self.client.close()


def _executor(workers: int, scheduler: Any):
    if scheduler is not None:
        return _Dask(scheduler)
    if workers <= 1:
        return _Inline()
    return _Pool(workers)


# -- progress ----------------------------------------------------------------------------------
class _LiveProgress:
    """The batch's progress line: every log (unchanged ones count as finished), the logs this
    run finished and failed, and the elapsed wall time, refreshed every second also while a
    log is being fitted (a thread: the fits run in this process or wait on a pool)."""

    def __init__(self, bar: Progress, unchanged: int):
        import threading

        self.bar, self.unchanged, self.done, self.failed = bar, unchanged, 0, 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._show()
        self._thread = None
        if bar.enabled:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _show(self) -> None:
        with self._lock:
            note = f"{self.done} calibrated this run, {self.failed} failed"
            if self.unchanged:
                note += f", {self.unchanged} unchanged"
            self.bar.last = -1.0  # always redraw: the line is refreshed at most once a second
            self.bar.update(self.unchanged + self.done, note, fresh=self.done)

    def _tick(self) -> None:
        while not self._stop.wait(1.0):
            self._show()

    def finished(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        self._show()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.bar.close()
