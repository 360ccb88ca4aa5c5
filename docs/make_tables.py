"""Regenerate docs/real_data.md's results table from what the tool prints today for the shipped
Berkeley configs (nothing copied by hand).

    python docs/make_tables.py            # run the commands, print the table
    python docs/make_tables.py --write    # ... and replace the table in docs/real_data.md

For each of configs/berkeley_one_story.yaml and configs/berkeley_three_story.yaml, in fresh
processes and temporary run directories: ``tbmcal fit CONFIG --out DIR``, ``tbmcal modal CONFIG``
(the start values) and ``tbmcal modal CONFIG --params DIR/calibrated.yaml``, and ``tbmcal
identify CONFIG`` (input-output: the table's acceleration is the measured excitation). The
wall times are this machine's at the load average printed beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "real_data.md"
BEGIN = "<!-- docs/make_tables.py: berkeley results -->"
END = "<!-- end of docs/make_tables.py's table -->"

#: the transfer-function peaks the data's README gives (Hz)
PUBLISHED = {"one_story": [21.9], "three_story": [8.1, 25.2, 38.9]}
LABEL = {"one_story": "1-story", "three_story": "3-story"}


def tbmcal(*args: str) -> None:
    """One command in a fresh process, as a user runs it (stdout and stderr kept quiet)."""
    code = "import sys; from tbmcal.cli import main; sys.argv[0] = 'tbmcal'; sys.exit(main())"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    res = subprocess.run([sys.executable, "-c", code, *args, "--quiet"], cwd=ROOT, env=env,
                         capture_output=True, text=True)  # fmt: skip
    if res.returncode not in (0,):
        raise SystemExit(f"tbmcal {' '.join(args)} failed ({res.returncode}): {res.stderr}")


def _hz(fs) -> str:
    return ", ".join(f"{f:.2f}" for f in fs)


def _signed(v: float, fmt: str = "+.1f") -> str:
    return format(v, fmt).replace("-", "−")


def measure(name: str, work: Path) -> dict:
    cfg = f"configs/berkeley_{name}.yaml"
    run = work / name
    load = os.getloadavg()[0]
    tbmcal("fit", cfg, "--out", str(run))
    tbmcal("modal", cfg, "--out", str(work / f"{name}_before"))
    tbmcal("modal", cfg, "--params", str(run / "calibrated.yaml"), "--out",
           str(work / f"{name}_after"))  # fmt: skip
    tbmcal("identify", cfg, "--out", str(work / f"{name}_identify"))
    fit = json.loads((run / "fit.json").read_text())
    before = pd.read_csv(work / f"{name}_before" / "modes.csv")
    after = pd.read_csv(work / f"{name}_after" / "modes.csv")
    ident = pd.read_csv(work / f"{name}_identify" / "measured_modes.csv")
    ident = ident[ident["kind"] == "mode"] if "kind" in ident else ident
    config = yaml.safe_load((ROOT / cfg).read_text())
    return {"config": config, "fit": fit, "errors": pd.read_csv(run / "errors.csv"),
            "before": before, "after": after, "identified": ident,
            "load": (load, os.getloadavg()[0])}  # fmt: skip


def rows(name: str, m: dict) -> list[str]:
    lab, fit, err = LABEL[name], m["fit"], m["errors"]
    params = fit["parameters"]
    ks = [p for p in params if p != "modal_zeta"]
    zeta = params["modal_zeta"]["value"]
    pub = PUBLISHED[name]
    f_after = list(m["after"]["frequency_hz"])[: len(pub)]
    diff = ", ".join(_signed(100 * (f / p - 1)) for f, p in zip(f_after, pub, strict=True))
    springs = {sp["name"]: sp.get("k") for sp in m["config"]["model"]["springs"]}
    k0 = [float(springs[k]) for k in ks]  # the config's model: what "before" simulates
    k1 = [params[k]["value"] for k in ks]
    equal = "equal " if len(k0) > 1 and len(set(k0)) == 1 else ""
    start = f"{equal}k = {k0[0]:.0f}" if equal else f"k = {', '.join(f'{k:.0f}' for k in k0)}"
    unit = params[ks[0]].get("unit") or ""
    out = [f"| {lab} f [Hz] | {_hz(m['before']['frequency_hz'][: len(pub)])} ({start}) | "
           f"**{_hz(f_after)}** (k = {', '.join(f'{k:.0f}' for k in k1)} {unit}, ζ = "
           f"{100 * zeta:.2f} %) | {', '.join(map(str, pub))} ({diff} %) |"]  # fmt: skip
    per = ""
    if len(err) > 1:
        per_b = ", ".join(f"{v:.0f}" for v in err["error_before_pct"])
        per_a = ", ".join(f"{v:.0f}" for v in err["error_after_pct"])
        per = f" ({per_b} %)", f" ({per_a} %)"
        sensors = ", ".join(err["sensor"])
        out.append(f"| {lab} NRMSE ({sensors}) | {fit['objective_before']:.3f}{per[0]} | "
                   f"**{fit['objective_after']:.3f}**{per[1]} | |")  # fmt: skip
    else:
        out.append(f"| {lab} NRMSE | {fit['objective_before']:.3f} | "
                   f"**{fit['objective_after']:.3f}** | |")  # fmt: skip
    stand = fit.get("nfev_stand_ins") or {}
    parts = ", ".join([f"{k} {v}" for k, v in stand.items()] + [f"target {fit['nfev']}"])
    lo, hi = m["load"]
    out.append(f"| {lab} evaluations, fit wall time | | {fit['nfev_total']} ({parts}), "
               f"{fit['wall_time_s']:.1f} s (load average {lo:.1f}–{hi:.1f}) | |")  # fmt: skip
    v = fit.get("verdict") or {}
    why = "; ".join(v.get("reasons") or [])
    out.append(f"| {lab} verdict | | {v.get('status', '–')}{': ' + why if why else ''} | |")
    idf = m["identified"]
    zs = ", ".join(f"{100 * z:.2f}" for z in idf["damping_ratio"])
    out.append(f"| {lab} identified (`tbmcal identify`) | | {_hz(idf['frequency_hz'])} Hz "
               f"(ζ = {zs} %) | {', '.join(map(str, pub))} |")  # fmt: skip
    return out


def table(measured: dict[str, dict]) -> str:
    lines = ["| | before | after | README |", "|---|---|---|---|"]
    for name, m in measured.items():
        lines += rows(name, m)
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"replace the table in {DOC.name}")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="tbmcal-tables-") as tmp:
        measured = {name: measure(name, Path(tmp)) for name in PUBLISHED}
    text = table(measured)
    print(text)
    if args.write:
        doc = DOC.read_text(encoding="utf-8")
        a, b = doc.index(BEGIN) + len(BEGIN), doc.index(END)
        DOC.write_text(doc[:a] + "\n" + text + "\n" + doc[b:], encoding="utf-8")
        print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
