"""Benchmark of one new field log end to end: identify + fit + intervals + verdict + report.

``python benchmarks/bench_field.py --json`` prints one JSON object on stdout (progress goes to
stderr; without ``--json`` a short table). The case is the template field case of
tests/realstruct/test_template_field.py: the reduced TBM template with four stiffnesses off
their defaults (truth 0 of tests/realstruct/generators.py), a 60 s log of nine accelerometers
at 200 Hz made by that file's own integrator (exact first-order hold, not tbmcal's) under one
realisation of the cutting loads (seed 11), 5 % sensor noise; the config knows another
realisation (seed 22), measures no load and fits ``targets: {metric: modal, modal:
{output_only: true}}`` from the defaults with ``auto`` (``--max-evals``, ``--smooth-evals``)
and Laplace intervals (pinned, so the run is the same on any machine).

Steps, each timed (wall s): ``generate`` (the synthetic log; not part of the field work),
``warmup`` (one fit of a short log with a tiny budget in this process, so that the numba
kernels are loaded as on a machine that has run tbmcal before; not part of the end to end),
then the field work: ``identify`` (``tbmcal identify``: measured_modes.csv), ``fit`` (the
search, the intervals and the verdict: fit.json) and ``report`` (report.html and report.md).
``end_to_end_s`` = identify + fit + report; goal <= 30 s, faster than the log is recorded.
Each step's process CPU time (all threads) is printed beside its wall time: on a shared
machine the wall time also counts other users' work.
The fit's stages with their evaluation counts as fit.json ``phases`` records them, and the
fit's total ``nfev``, are printed with the errors against the truth and the verdict.

Usage: python benchmarks/bench_field.py [--json] [--quick] [--duration S] [--max-evals N]
       [--smooth-evals N]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 30.0
TRUTH, LOG_SEED, CONFIG_SEED = 0, 11, 22


def log(*a: Any) -> None:
    print(*a, file=sys.stderr, flush=True)


def run(duration_s: float, max_evals: int, smooth_evals: int) -> dict[str, Any]:
    sys.path.insert(0, str(ROOT / "tests" / "realstruct"))
    from generators import template_config, template_truth, write_template_field_log

    import tbmcal
    from tbmcal.app.identify import identify

    optimizer = {"name": "auto", "max_evals": max_evals, "smooth_evals": smooth_evals}
    uncertainty = {"method": "laplace"}
    truth = template_truth(TRUTH)
    steps: dict[str, float] = {}
    cpu: dict[str, float] = {}  # process CPU time of each step (all threads), s
    with tempfile.TemporaryDirectory(prefix="bench_field_") as tmpdir:
        tmp = Path(tmpdir)
        t, c = time.perf_counter(), time.process_time()
        flog = write_template_field_log(tmp / "field.csv", truth, load_seed=LOG_SEED,
                                        noise_seed=LOG_SEED, duration_s=duration_s)  # fmt: skip
        steps["generate"] = time.perf_counter() - t
        cpu["generate"] = time.process_time() - c
        log(f"generate: {steps['generate']:.2f} s ({duration_s:g} s log at {flog.fs:g} Hz)")

        t, c = time.perf_counter(), time.process_time()
        wlog = write_template_field_log(tmp / "warmup.csv", truth, load_seed=LOG_SEED + 1,
                                        duration_s=20.0)  # fmt: skip
        wcfg = template_config(
            wlog,
            load_seed=CONFIG_SEED,
            uncertainty=uncertainty,
            optimizer={"name": "auto", "max_evals": 20, "smooth_evals": 20},
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tbmcal.fit(tbmcal.Config.from_dict(wcfg, base_dir=tmp), out=tmp / "warmup_run",
                       seed=1, progress=False)  # fmt: skip
        steps["warmup"] = time.perf_counter() - t
        cpu["warmup"] = time.process_time() - c
        log(f"warmup: {steps['warmup']:.2f} s")

        cfg = tbmcal.Config.from_dict(
            template_config(flog, load_seed=CONFIG_SEED, optimizer=optimizer,
                            uncertainty=uncertainty),
            base_dir=tmp,
        )  # fmt: skip
        run_dir = tmp / "run"
        caught: list[str] = []
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            t, c = time.perf_counter(), time.process_time()
            modes = identify(cfg, out=run_dir, output_only=True)
            steps["identify"] = time.perf_counter() - t
            cpu["identify"] = time.process_time() - c
            log(f"identify: {steps['identify']:.2f} s, {len(modes)} modes")
            t, c = time.perf_counter(), time.process_time()
            r = tbmcal.fit(cfg, out=run_dir, seed=1, progress=False)
            steps["fit"] = time.perf_counter() - t
            cpu["fit"] = time.process_time() - c
            log(f"fit: {steps['fit']:.2f} s, {r.summary['nfev']} evaluations")
            t, c = time.perf_counter(), time.process_time()
            tbmcal.render_report(r.run_dir)
            steps["report"] = time.perf_counter() - t
            cpu["report"] = time.process_time() - c
            log(f"report: {steps['report']:.2f} s")
            caught = [str(x.message) for x in w]
        s = r.summary
        phases = [
            {"phase": p["phase"], "objective": p.get("objective"),
             "evaluations": p.get("evaluations"), "fun": p.get("fun")}
            for p in s["phases"]
        ]  # fmt: skip
        params = {
            k: {
                "value": e.value,
                "truth": truth[k],
                "error_pct": round(100 * (e.value / truth[k] - 1), 3),
                "interval_95": list(e.interval) if e.interval else None,
                "covers_truth": bool(e.interval and e.interval[0] <= truth[k] <= e.interval[1]),
                "determined": e.determined,
            }
            for k, e in r.parameters.items()
        }
        unc = s.get("uncertainty") or {}
        report_files = sorted(p.name for p in r.run_dir.glob("report.*"))
    end_to_end = steps["identify"] + steps["fit"] + steps["report"]
    return {
        "benchmark": "bench_field",
        "cpu_count": os.cpu_count(),
        "log": {
            "duration_s": duration_s,
            "fs_hz": flog.fs,
            "sensors": 9,
            "load_seed": LOG_SEED,
            "config_load_seed": CONFIG_SEED,
            "truth": TRUTH,
        },  # fmt: skip
        "optimizer": optimizer,
        "uncertainty_method": unc.get("method"),
        "steps_s": {k: round(v, 3) for k, v in steps.items()},
        "steps_cpu_s": {k: round(v, 3) for k, v in cpu.items()},
        "end_to_end_s": round(end_to_end, 3),
        "end_to_end_cpu_s": round(cpu["identify"] + cpu["fit"] + cpu["report"], 3),
        "goal_s": GOAL_S,
        "meets_goal": bool(end_to_end <= GOAL_S),
        "identified_modes_hz": [round(float(f), 3) for f in modes.frequency_hz],
        "nfev": s["nfev"],
        "phases": phases,
        "status": s["status"],
        "verdict": s["verdict"]["status"],
        "verdict_reasons": s["verdict"]["reasons"],
        "parameters": params,
        "worst_error_pct": max(abs(p["error_pct"]) for p in params.values()),
        "report_files": report_files,
        "warnings": caught,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--quick", action="store_true", help="a 30 s log, budgets of 150 (< 1 min)")
    ap.add_argument("--duration", type=float, help="log length, s (default 60, quick 30)")
    ap.add_argument("--max-evals", type=int, help="auto's budget (default 800, quick 150)")
    ap.add_argument("--smooth-evals", type=int, help="auto's screen (default 800, quick 150)")
    a = ap.parse_args(argv)
    duration = a.duration or (30.0 if a.quick else 60.0)
    max_evals = a.max_evals or (150 if a.quick else 800)
    smooth = a.smooth_evals or (150 if a.quick else 800)
    res = {"quick": a.quick, **run(duration, max_evals, smooth)}
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"field log {duration:g} s, {res['cpu_count']} cores, budget {max_evals}/{smooth}")
    for k, v in res["steps_s"].items():
        print(f"  {k:<10} {v:8.2f} s wall {res['steps_cpu_s'][k]:8.2f} s CPU")
    print(
        f"  end to end {res['end_to_end_s']:8.2f} s wall {res['end_to_end_cpu_s']:8.2f} s CPU"
        f" (goal <= {GOAL_S:g} s)"
    )
    print(f"  nfev {res['nfev']}; phases:")
    for p in res["phases"]:
        print(f"    {p['phase']:<22} {p['evaluations']!s:>6} evaluations, objective {p['fun']}")
    print(f"  verdict {res['verdict']}: {res['verdict_reasons']}")
    for k, p in res["parameters"].items():
        print(f"  {k:<8} {p['error_pct']:+7.2f} %  interval {p['interval_95']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
