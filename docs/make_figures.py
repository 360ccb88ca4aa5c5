"""Regenerate the README's report screenshots, docs/report_fit.png and docs/report_batch.png,
in headless Chromium from runs made here (nothing copied by hand).

    python docs/make_figures.py                  # a fit and the batch demo, then both shots
    python docs/make_figures.py --fit DIR --batch DIR   # shots of run directories already made

The fit is configs/synthetic_recovery.yaml (seed 1); the batch is measurements/batch_demo. Needs
a chromium binary on PATH (Debian package ``chromium``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def shot(html: Path, png: Path, height: int = 1800) -> None:
    """A 1280 px wide screenshot of the top ``height`` px of a report."""
    chromium = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                     if shutil.which(n)), None)  # fmt: skip
    if chromium is None:
        raise SystemExit("no chromium on PATH (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                        f"--user-data-dir={profile}", f"--window-size=1280,{height}",
                        f"--screenshot={png}", html.resolve().as_uri()],
                       check=True, capture_output=True, timeout=180)  # fmt: skip
    print(f"wrote {png}")


def main() -> None:
    import tbmcal

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", type=Path, help="a fit's run directory (default: fit one now)")
    ap.add_argument("--batch", type=Path, help="a batch directory (default: run the demo now)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="tbmcal-figures-"))
    fit_dir = args.fit
    if fit_dir is None:
        cfg = ROOT / "configs" / "synthetic_recovery.yaml"
        fit_dir = tbmcal.fit(cfg, out=work / "fit", seed=1).run_dir
    batch_dir = args.batch
    if batch_dir is None:
        demo = ROOT / "measurements" / "batch_demo"
        batch_dir = tbmcal.run_batch(demo / "batch_demo.yaml", demo, out=work / "batch").out
    fit_page = tbmcal.render_report(fit_dir).html
    batch_page = tbmcal.render_report(batch_dir).html
    shot(fit_page, ROOT / "docs" / "report_fit.png")
    shot(batch_page, ROOT / "docs" / "report_batch.png", height=1500)


if __name__ == "__main__":
    main()
