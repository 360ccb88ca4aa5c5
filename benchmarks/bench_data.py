"""Benchmark of the measurements layer: read a 60 s x 10.24 kHz x 12-channel CSV and
preprocess it (band-pass + resample to 200 Hz), against a plain pandas + scipy pipeline.

Usage: python benchmarks/bench_data.py [--json] [--runs N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FS = 10240.0
DURATION_S = 60.0
N_CHANNELS = 12
FS_OUT = 200.0
FILTER = {"highpass_hz": 0.5, "lowpass_hz": 80.0, "order": 4}


def write_log(path: Path) -> int:
    """A synthetic log: tones + noise in g, written with pyarrow (fast) or pandas."""
    n = int(DURATION_S * FS)
    t = np.arange(n) / FS
    rng = np.random.default_rng(0)
    cols = {"time_s": t}
    for i in range(N_CHANNELS):
        cols[f"T{i // 3 + 1}_{'xyz'[i % 3]}"] = 0.3 * np.sin(
            2 * np.pi * (5 + 3 * i) * t
        ) + 0.05 * rng.standard_normal(n)
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        pacsv.write_csv(pa.table(cols), path)
    except ImportError:
        import pandas as pd

        pd.DataFrame(cols).to_csv(path, index=False)
    return n


def median_time(fn, runs: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)

    import pandas as pd
    from scipy import signal as sps

    from tbmcal.data import load_measurement, parse_measurement_spec

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "log.csv"
        rows = write_log(path)
        spec = {"file": path.name, "time_column": "time_s", "units": "g", "filter": FILTER}

        def tb_read():
            return load_measurement(parse_measurement_spec(spec), base_dir=d)

        read_s, m = median_time(tb_read, args.runs)
        names = [c for c in m.columns]

        def tb_pre():
            x = np.vstack([m.channel(c) for c in names])
            return m.resample(m.bandpass(x, m.fs), m.fs, FS_OUT)

        pre_s, y = median_time(tb_pre, args.runs)

        def base_read():
            return pd.read_csv(path)

        base_read_s, df = median_time(base_read, args.runs)

        def base_pre():
            x = df[names].to_numpy().T * 9.80665
            sos = sps.butter(4, [0.5, 80.0], "bandpass", fs=FS, output="sos")
            return sps.resample_poly(sps.sosfiltfilt(sos, x, axis=-1), 5, 256, axis=-1)

        base_pre_s, yb = median_time(base_pre, args.runs)
        agree = float(np.max(np.abs(y - yb[:, : y.shape[1]])))

    res = {
        "rows": rows,
        "channels": len(names),
        "runs": args.runs,
        "csv_read_s": round(read_s, 4),
        "preprocess_s": round(pre_s, 4),
        "read_plus_preprocess_s": round(read_s + pre_s, 4),
        "baseline_read_s": round(base_read_s, 4),
        "baseline_preprocess_s": round(base_pre_s, 4),
        "read_ratio": round(read_s / base_read_s, 3),
        "preprocess_ratio": round(pre_s / base_pre_s, 3),
        "total_ratio": round((read_s + pre_s) / (base_read_s + base_pre_s), 3),
        "max_abs_difference_vs_baseline": agree,
        "goal_read_plus_preprocess_s": 5.0,
    }
    if args.json:
        sys.stdout.write(json.dumps(res) + "\n")
    else:
        for k, v in res.items():
            print(f"{k:32s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
