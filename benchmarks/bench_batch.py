"""Benchmark of ``tbmcal.app.batch.run_batch``: logs per minute in-process, in a process pool and on
a Dask LocalCluster.

``python benchmarks/bench_batch.py --json`` prints one JSON object on stdout (progress goes to
stderr; without ``--json`` a short table). The data: the six synthetic logs of
measurements/batch_demo/ copied into a temporary folder and replicated to 8 logs (``--logs``;
copies under later dates), calibrated with measurements/batch_demo/batch_demo.yaml and
``warm_start="none"`` (every log fitted cold, so all of them can run at once; the default
``reference`` fits the first log alone before the others start). Every run writes a fresh
output folder with ``force=True``.

Runs, one after the other in this process: ``workers=1`` (in-process, one numba thread),
``workers=2`` (a spawn pool), and ``scheduler=`` a ``distributed.Client`` of
``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)`` (cluster start time
reported apart; the batch runs twice on it: with freshly started workers, then with workers
that have already imported tbmcal and loaded its kernels). The Dask overhead per log is
(Dask wall - pool wall) / logs; ``beyond_fits_per_log_s`` of each run is (wall - sum of the
fits' own wall times / parallel workers) / logs: process start, imports, writing outputs and
summary tables, scheduling. The first-call overhead (a fresh interpreter importing tbmcal
and loading the cached numba kernels) is measured in a subprocess as first fit - second fit
of one log, and estimated from the pool run as the extra fit time of the first log of each
worker.

Usage: python benchmarks/bench_batch.py [--json] [--quick] [--logs N] [--max-evals N]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "measurements" / "batch_demo"
CONFIG = DEMO / "batch_demo.yaml"
WARM_START = "none"

FIRST_CALL = r"""
import json, sys, time
t0 = time.perf_counter()
from tbmcal.app.fitting import fit
t1 = time.perf_counter()
times = []
for i in range(2):
    t = time.perf_counter()
    fit(sys.argv[1], out=f"{sys.argv[2]}/run{i}", workers=1, progress=False,
        max_evals=int(sys.argv[3]))
    times.append(time.perf_counter() - t)
print(json.dumps({"import_s": t1 - t0, "first_fit_s": times[0], "second_fit_s": times[1]}))
"""


def log(*a: Any) -> None:
    print(*a, file=sys.stderr, flush=True)


def make_logs(folder: Path, n_logs: int) -> list[Path]:
    """The demo logs copied into folder; beyond six, copies of them (cyclically, the drifted
    ones first) under the following days' dates."""
    folder.mkdir(parents=True)
    sources = sorted(DEMO.glob("*.csv"))
    cycle = sources[4:] + sources[:4]
    day0 = datetime(2026, 12, 1, 8, 0)
    out = []
    for i in range(n_logs):
        if i < len(sources):
            src, name = sources[i], sources[i].name
        else:
            src = cycle[(i - len(sources)) % len(cycle)]
            stem = src.stem.split("_", 1)[1]
            name = f"{day0 + timedelta(days=i):%Y-%m-%dT%H%M}_{stem}_copy.csv"
        shutil.copyfile(src, folder / name)
        out.append(folder / name)
    return out


def timed_batch(
    label: str, data: Path, out: Path, max_evals: int | None, parallel: int, **kw: Any
) -> dict:
    """One run_batch, timed; logs/min, the per-log fit times and the time beyond the fits
    (wall - sum of fit times / parallel, per log)."""
    from tbmcal.app.batch import run_batch

    log(f"batch: {label}")
    t0 = time.perf_counter()
    res = run_batch(
        CONFIG,
        data,
        out=out,
        force=True,
        progress=False,
        warm_start=WARM_START,
        max_evals=max_evals,
        **kw,
    )
    wall = time.perf_counter() - t0
    ok = sum(lg.status == "ok" for lg in res.logs)
    fits = [lg.summary["wall_time_s"] for lg in res.logs if lg.summary]
    return {
        "wall_time_s": round(wall, 3),
        "logs": len(res.logs),
        "ok": ok,
        "failed": [f"{lg.name}: {lg.reason}" for lg in res.logs if lg.status == "failed"],
        "logs_per_min": round(ok / wall * 60, 2),
        "fit_wall_s": [round(f, 3) for f in fits],
        "sum_fit_wall_s": round(sum(fits), 3),
        "beyond_fits_per_log_s": round((wall - sum(fits) / parallel) / max(len(res.logs), 1), 3),
        "evaluations_per_log": [lg.summary["nfev"] for lg in res.logs if lg.summary],
        "parameters": {
            lg.name: {k: round(v["value"], 1) for k, v in lg.summary["parameters"].items()}
            for lg in res.logs
            if lg.summary
        },
    }


def first_call(tmp: Path, log_file: Path, max_evals: int) -> dict[str, float]:
    """A fresh interpreter: import time, and first vs second fit of one log."""
    from tbmcal.config import dump_yaml, load_config

    cfg = load_config(CONFIG)
    data = dict(cfg.data)
    data["measurement"] = {**data["measurement"], "file": str(log_file)}
    path = tmp / "first_call.yaml"
    path.write_text(dump_yaml(data))
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", FIRST_CALL, str(path), str(tmp / "first_call"), str(max_evals)],
        capture_output=True,
        text=True,
        check=True,
        env=dict(os.environ, NUMBA_NUM_THREADS="1"),
    )
    total = time.perf_counter() - t0
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    r["process_total_s"] = total
    r["first_call_overhead_s"] = r["first_fit_s"] - r["second_fit_s"]
    return {k: round(v, 3) for k, v in r.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--quick", action="store_true", help="4 logs, smaller budget (< 1 min)")
    ap.add_argument("--logs", type=int, help="number of logs (default 8, quick 4)")
    ap.add_argument(
        "--max-evals",
        type=int,
        help="budget per log (default 3000, quick 150): a field fit takes seconds, not the demo "
        "config's 600 evaluations, so fixed per-log costs do not hide the parallel speedup",
    )
    args = ap.parse_args(argv)
    n_logs = args.logs or (4 if args.quick else 8)
    max_evals = args.max_evals or (150 if args.quick else 3000)
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmpdir:
        tmp = Path(tmpdir)
        data = tmp / "logs"
        logs = make_logs(data, n_logs)
        runs: dict[str, dict] = {}
        runs["workers_1"] = timed_batch("workers=1", data, tmp / "w1", max_evals, 1, workers=1)
        runs["workers_2"] = timed_batch("workers=2", data, tmp / "w2", max_evals, 2, workers=2)

        import distributed

        log("dask: starting LocalCluster(n_workers=2, threads_per_worker=1, processes=True)")
        t0 = time.perf_counter()
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = distributed.Client(cluster)
        cluster_start_s = time.perf_counter() - t0
        try:
            runs["dask_cold"] = timed_batch(
                "dask (fresh workers)", data, tmp / "d1", max_evals, 2, scheduler=client
            )
            if not args.quick:
                runs["dask_warm"] = timed_batch(
                    "dask (warm workers)", data, tmp / "d2", max_evals, 2, scheduler=client
                )
        finally:
            t0 = time.perf_counter()
            client.close()
            cluster.close()
            cluster_stop_s = time.perf_counter() - t0
        log("first call: a fresh interpreter, two fits of one log")
        fc = first_call(tmp, logs[0], max_evals)

    w1, w2 = runs["workers_1"], runs["workers_2"]
    fits2 = w2["fit_wall_s"]
    est = None
    if len(fits2) > 2:  # the first log of each of the 2 pool workers vs the rest
        est = round(statistics.mean(fits2[:2]) - statistics.median(fits2[2:]), 3)
    dask: dict[str, Any] = {
        "cluster": "LocalCluster(n_workers=2, threads_per_worker=1, processes=True)",
        "cluster_start_s": round(cluster_start_s, 3),
        "cluster_stop_s": round(cluster_stop_s, 3),
    }
    for key in ("dask_cold", "dask_warm"):
        if key in runs:
            d = runs[key]
            dask[f"{key}_overhead_per_log_s"] = round(
                (d["wall_time_s"] - w2["wall_time_s"]) / max(d["logs"], 1), 3
            )
    params = [r.pop("parameters") for r in runs.values()]
    same = all(p == params[0] for p in params)
    report = {
        "benchmark": "bench_batch",
        "quick": args.quick,
        "cpu_count": os.cpu_count(),
        "config": str(CONFIG.relative_to(ROOT)),
        "logs": n_logs,
        "warm_start": WARM_START,
        "max_evals": max_evals,
        "runs": runs,
        "speedup_workers_2_vs_1": round(w1["wall_time_s"] / w2["wall_time_s"], 3),
        "dask": dask,
        "first_call": {**fc, "estimate_from_pool_run_s": est},
        "same_results_all_modes": same,
        "total_s": round(time.perf_counter() - t_start, 1),
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{n_logs} logs, warm_start={WARM_START}, {os.cpu_count()} cores")
    print(f"{'run':<12} {'wall s':>8} {'logs/min':>9} {'sum fit s':>10} {'beyond/log s':>13} ok")
    for name, r in runs.items():
        print(
            f"{name:<12} {r['wall_time_s']:8.2f} {r['logs_per_min']:9.1f} "
            f"{r['sum_fit_wall_s']:10.2f} {r['beyond_fits_per_log_s']:13.3f} {r['ok']}"
        )
    print(f"speedup workers=2 vs 1: {report['speedup_workers_2_vs_1']}")
    print(f"dask: {dask}")
    print(f"first call: {report['first_call']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
