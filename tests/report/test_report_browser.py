"""Open report.html in headless Chromium: it renders offline, images load, no script errors.

Skips (with the reason) only when no chromium binary is installed (Debian package
``chromium``). The shipped report has no scripts; the DOM check runs on a copy of it with a
tiny inline script appended.
"""

from __future__ import annotations

import io
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

CHECK_SCRIPT = """<script>
window.onerror = function (m) { document.body.setAttribute("data-js-error", String(m)); };
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  var d = document.createElement("pre");
  d.id = "tbmcal-check";
  d.textContent = JSON.stringify({n: imgs.length, bad: bad.map(function (i) { return i.alt; })});
  document.body.appendChild(d);
});
</script>"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def chromium():
    path = _chromium()
    if path is None:
        reason = "no chromium binary on PATH (apt-get install chromium)"
        print(f"SKIP: {reason}")
        pytest.skip(reason)
    return path


def _run(chromium: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp / "profile"
    profile.mkdir(exist_ok=True)
    cmd = [
        chromium,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp)


def test_report_loads_without_errors_and_every_image_loads(chromium, report, tmp_path):
    page = tmp_path / "check.html"
    page.write_text(
        report.html.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT + "\n</body>"),
        encoding="utf-8",
    )
    res = _run(
        chromium,
        tmp_path,
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=10000",
        "--dump-dom",
        page.as_uri(),
    )
    assert res.returncode == 0, res.stderr[-2000:]
    m = re.search(r'<pre id="tbmcal-check">(.*?)</pre>', res.stdout, re.S)
    assert m, "the check script did not run: " + res.stdout[-500:]
    check = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert check["n"] == len(report.images) - sum(
        1 for p in report.images if p.stem == "parameters"
    )
    assert check["bad"] == [], f"images that did not load: {check['bad']}"
    assert not re.search(r"<body[^>]*data-js-error", res.stdout), "a script error was caught"
    console = [
        ln
        for ln in res.stderr.splitlines()
        if "Uncaught" in ln or ("CONSOLE" in ln and "rror" in ln)
    ]
    assert console == []


def test_screenshot_is_not_blank(chromium, report, tmp_path):
    shot = tmp_path / "shot.png"
    res = _run(
        chromium, tmp_path, f"--screenshot={shot}", "--window-size=1280,2400", report.html.as_uri()
    )
    assert shot.exists(), res.stderr[-2000:]
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(shot.read_bytes())).convert("L"), dtype=float)
    assert img.shape == (2400, 1280)
    assert img.std() > 10, "the screenshot is (almost) uniform: nothing rendered"
    # the top of the page has the title and the summary table, so dark text pixels
    assert (img[:400] < 100).mean() > 0.005
