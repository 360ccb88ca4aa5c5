"""Screenshots of the fit report and the batch page in headless Chromium, and the elements an
engineer looks for first, checked in the page Chromium rendered: the verdict badge, the unit
column, the FRF and MAC figures loaded; on the batch page the lead table and each flag with its
change % and z. Skips (with the reason) only without a chromium binary."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from test_report_browser import _run, chromium  # noqa: F401 - the fixture

from tbmcal.report import render_report

PROBE = """<script>
window.addEventListener("load", function () {
  function txt(sel) { return Array.prototype.map.call(document.querySelectorAll(sel),
    function (e) { return e.textContent.trim(); }); }
  var figs = {};
  Array.prototype.forEach.call(document.querySelectorAll("img[data-figure]"), function (i) {
    figs[i.getAttribute("data-figure")] = i.complete && i.naturalWidth > 0; });
  var d = document.createElement("pre");
  d.id = "tbmcal-probe";
  d.textContent = JSON.stringify({badge: txt("#status-badge"), headers: txt("th"),
    figures: figs, flags: txt(".notice.warning li"), refs: txt(".tag.ref"),
    title: document.title});
  document.body.appendChild(d);
});
</script>"""


def _probe(chromium, html, tmp_path) -> dict:  # noqa: F811
    page = tmp_path / f"probe_{html.parent.name}.html"
    page.write_text(html.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"))
    res = _run(chromium, tmp_path, "--virtual-time-budget=10000", "--dump-dom", page.as_uri())
    assert res.returncode == 0, res.stderr[-2000:]
    m = re.search(r'<pre id="tbmcal-probe">(.*?)</pre>', res.stdout, re.S)
    assert m, "the probe did not run: " + res.stdout[-500:]
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def _screenshot(chromium, html, tmp_path, name: str) -> bytes:  # noqa: F811
    shot = tmp_path / name
    res = _run(chromium, tmp_path, f"--screenshot={shot}", "--window-size=1280,2000",
               html.as_uri())  # fmt: skip
    assert shot.exists(), res.stderr[-2000:]
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    return data


def test_fit_report_screenshot_shows_verdict_units_frf_and_mac(chromium, report, fit_json,  # noqa: F811
                                                               tmp_path):  # fmt: skip
    _screenshot(chromium, report.html, tmp_path, "report_fit.png")
    got = _probe(chromium, report.html, tmp_path)
    assert got["badge"] == [f"verdict: {fit_json['verdict']['status']}"]
    assert "unit" in got["headers"] and "frequency error (%)" in got["headers"]
    assert got["figures"].get("frf") is True and got["figures"].get("mac") is True
    assert all(got["figures"].values()), got["figures"]


@pytest.fixture()
def batch_dir(fit_run, fit_json, tmp_path):
    """A batch folder of three copies of the fit: the third log's k2 flagged at −25 %."""
    batch = tmp_path / "batch"
    rows, summary = [], []
    for i, name in enumerate(("log_01", "log_02", "log_03")):
        shutil.copytree(fit_run, batch / name, ignore=shutil.ignore_patterns("report*"))
        summary.append(f"{name}.csv,2026-01-0{i + 1}T00:00:00,ok,good,{name}")
        for p, spec in fit_json["parameters"].items():
            drop = i == 2 and p == "k2"
            v = spec["value"] * (0.75 if drop else 1.0)
            change, z = ("-25.0", "-8.4") if drop else ("0.0", "0.0")
            note = "the drift reference" if i == 0 else ""
            rows.append(f"{name}.csv,2026-01-0{i + 1}T00:00:00,{p},{v},{0.99 * v},{1.01 * v},"
                        f"{spec['value']},{change},{z},{int(drop)},{note},good")  # fmt: skip
    (batch / "drift.csv").write_text(
        "log,log_time,parameter,value,lower,upper,reference,change_pct,z,flagged,note,verdict\n"
        + "\n".join(rows) + "\n"
    )  # fmt: skip
    (batch / "summary.csv").write_text(
        "file,log_time,status,verdict,run_dir\n" + "\n".join(summary) + "\n"
    )
    return batch


def test_batch_page_screenshot_leads_with_the_results_and_flags_say_by_how_much(
    chromium,  # noqa: F811
    batch_dir,
    tmp_path,
):
    out = render_report(batch_dir, render_runs=False)
    _screenshot(chromium, out.html, tmp_path, "report_batch.png")
    got = _probe(chromium, out.html, tmp_path)
    assert got["title"] == "tbmcal batch report: synthetic-recovery"  # the config's name
    assert got["headers"][:3] == ["log", "log time", "verdict"]
    assert "k2 (N/m)" in got["headers"]
    assert got["refs"] == ["reference"]
    assert len(got["flags"]) == 1
    assert (
        "k2" in got["flags"][0] and "−25.0 %" in got["flags"][0] and "z = −8.4" in got["flags"][0]
    )
    assert got["figures"].get("drift") is True


def test_batch_page_shows_drift_csv_as_a_table_and_the_summary_leads_with_results(batch_dir):
    """drift.csv is on the page (one row per log and parameter, the flag with its change and
    z), and the summary table's sha256 and reason come after the results."""
    rows = [f"log_0{i}.csv,{'ab' * 32},2026-01-0{i}T00:00:00,ok,,0.1,good,3e6,log_0{i}\n"
            for i in (1, 2, 3)]  # fmt: skip
    header = "file,sha256,log_time,status,reason,objective,verdict,k2,run_dir\n"
    (batch_dir / "summary.csv").write_text(header + "".join(rows))
    out = render_report(batch_dir, render_runs=False)
    page = out.html.read_text(encoding="utf-8")
    drift = page[page.index('id="drift-table"') :]
    drift = drift[: drift.index("</table>")]
    n_params = sum(1 for ln in (batch_dir / "drift.csv").read_text().splitlines()[1:] if ln)
    assert drift.count("<tr") == n_params + 1  # the header and one row per drift.csv line
    assert "−25.0" in drift and "−8.4" in drift and "⚑ yes" in drift
    assert "the drift reference" in drift
    summary = page[page.index('id="logs"') :]
    heads = re.findall(r"<th(?: [^>]*)?>(.*?)</th>", summary[: summary.index("</tr>")])
    assert heads[:5] == ["file", "log_time", "status", "verdict", "objective"]
    assert heads[5] == "k2" and heads[-2:] == ["reason", "sha256"]
