"""render_report on real run directories: structure, numbers, embedded images, edge states."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from report_helpers import data_uri_png, decode_png, parse

from tbmcal.exceptions import DataError
from tbmcal.report import render_report
from tbmcal.report.format import bound_position as fm_position
from tbmcal.report.format import fmt_num, fmt_pct, interval_text

RUNNING = {
    "config_sha256": "3d2e28a0",
    "measurement_sha256": ["9ccea757"],
    "started_utc": "2026-01-01T00:00:00+00:00",
    "status": "running",
    "tbmcal_version": "0.1.0",
}


def _page(out):
    return parse(out.html.read_text(encoding="utf-8"))


def test_writes_html_markdown_and_images(report, fit_run):
    assert report.html == fit_run / "report.html"
    assert report.markdown == fit_run / "report.md"
    assert report.status == "ok"
    assert all(p.exists() for p in report.paths)
    assert {p.stem for p in report.images} >= {
        "targets",
        "timeseries",
        "psd",
        "convergence",
        "traces",
        "correlation",
    }
    assert not [w for w in report.warnings if "plot" in w], report.warnings
    # a waveform fit's bars are its errors, not RMS values that can agree while waveforms do not
    assert "Waveform error (NRMSE) per sensor" in report.html.read_text(encoding="utf-8")


def test_html_is_self_contained(report):
    page = _page(report)
    assert page.tags[0] == "html"
    assert "script" not in page.tags and "link" not in page.tags and "iframe" not in page.tags
    assert all(h.startswith("#") for h in page.links), page.links
    html_text = report.html.read_text(encoding="utf-8")
    assert "http://" not in html_text and "https://" not in html_text
    assert "<style>" in html_text


def test_every_image_is_an_embedded_png_that_decodes(report):
    page = _page(report)
    assert len(page.images) >= 6
    for img in page.images:
        pixels = decode_png(data_uri_png(img["src"]))
        assert pixels.shape[0] > 100 and pixels.shape[1] > 100
        assert pixels.std() > 0.01, f"blank image {img.get('alt')}"


def test_error_table_matches_fit_json(report, fit_json):
    table = _page(report).table("sensor", "error after (%)")
    header, rows = table[0], table[1:]
    assert header[1].startswith("measured (m/s²)")
    assert len(rows) == len(fit_json["errors"])
    for row, err in zip(rows, fit_json["errors"], strict=True):
        assert row[0] == err["sensor"]
        expected = [
            fmt_num(err["measured"]),
            fmt_num(err["simulated_before"]),
            fmt_num(err["simulated_after"]),
            fmt_pct(err["error_before_pct"]),
            fmt_pct(err["error_after_pct"]),
        ]
        assert row[1:] == expected
        assert float(row[3]) == pytest.approx(err["simulated_after"], rel=1e-3)
        assert float(row[5]) == pytest.approx(err["error_after_pct"], abs=0.006)


def test_summary_shows_objective_and_provenance(report, fit_json):
    summary = dict((r[0], r[1]) for r in _page(report).table("item", "value")[1:])
    before, after = fmt_num(fit_json["objective_before"]), fmt_num(fit_json["objective_after"])
    assert summary["objective before → after"].startswith(f"{before} → {after}")
    assert "synthetic_chain4_noise3pct.csv" in summary["data"]
    assert fit_json["measurement"][0]["sha256"][:12] in summary["data details"]
    assert "4 DOFs" in summary["model"]
    assert summary["tbmcal version"] == fit_json["tbmcal_version"]
    assert "waveform" in summary["targets"]


def test_parameter_table_with_bounds_and_bars(report, fit_json):
    html_text = report.html.read_text(encoding="utf-8")
    table = _page(report).table("parameter", "position in bounds")
    names = [r[0] for r in table[1:]]
    assert names == list(fit_json["parameters"])
    for row, p in zip(table[1:], fit_json["parameters"].values(), strict=True):
        iv = p.get("interval_95")
        value, interval = interval_text(p["value"], *iv) if iv else (fmt_num(p["value"]), "")
        assert row[1] == value and (not iv or row[8].startswith(interval))
        assert row[2] == p["unit"] == "N/m"  # the unit column (fit.json records it)
        assert row[4:6] == [fmt_num(p["bounds"][0]), fmt_num(p["bounds"][1])]
    assert html_text.count('class="bar') == len(names)
    # each determined parameter's 95 % interval is drawn on its bar
    bands = re.findall(r'class="ci" style="left:([\d.]+)%;width:([\d.]+)%"', html_text)
    assert len(bands) == sum(
        p.get("interval_95") is not None for p in fit_json["parameters"].values()
    )
    for (left, width), p in zip(bands, fit_json["parameters"].values(), strict=True):
        lo = fm_position(p["interval_95"][0], *p["bounds"], p["scale"])
        hi = fm_position(p["interval_95"][1], *p["bounds"], p["scale"])
        assert float(left) == pytest.approx(100 * lo, abs=0.06)
        assert float(width) == pytest.approx(max(100 * (hi - lo), 0.5), abs=0.06)


def test_markdown_links_images_that_exist(report):
    md = report.markdown.read_text(encoding="utf-8")
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert links
    files = {(report.markdown.parent / link).resolve() for link in links}
    assert all(f.exists() for f in files)
    assert files == {p.resolve() for p in report.images}
    assert "| sensor |" in md and "objective before → after" in md


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_out_directory(fit_run, tmp_path):
    out = render_report(fit_run, out=tmp_path / "elsewhere")
    assert out.html.parent == tmp_path / "elsewhere"
    assert all(p.is_relative_to(tmp_path / "elsewhere") for p in out.paths)


def test_in_progress_run(run_copy):
    (run_copy / "fit.json").write_text(json.dumps(RUNNING))
    for f in ("errors.csv", "signals.csv", "calibrated.yaml", "frf.csv", "mac.csv"):
        (run_copy / f).unlink()
    from tbmcal._lock import RunLock

    with RunLock(run_copy):  # a live fit holds its run directory (without: a killed run)
        out = render_report(run_copy)
    assert out.status == "running"
    page = _page(out)
    text = " ".join(page.text)
    assert "Fit in progress" in text
    html_text = out.html.read_text(encoding="utf-8")
    assert html_text.index("Fit in progress") < html_text.index('id="summary"')
    assert [p.stem for p in out.images] == ["convergence", "traces"]
    assert not any("error after (%)" in c for t in page.tables for c in t[0])
    assert "Fit in progress" in out.markdown.read_text(encoding="utf-8")


def test_failed_run_names_the_failure_and_missing_files(tmp_path):
    run = tmp_path / "failed"
    run.mkdir()
    (run / "fit.json").write_text(
        json.dumps({"status": "failed", "message": "simulation diverged at t = 1.2 s"})
    )
    out = render_report(run)
    assert out.status == "failed"
    text = " ".join(_page(out).text)
    assert "The fit failed." in text and "simulation diverged at t = 1.2 s" in text
    for f in ("errors.csv", "history.csv", "signals.csv"):
        assert f"missing: {f}" in text
    assert out.images == ()


def test_directory_without_fit_json(tmp_path):
    (tmp_path / "history.csv").write_text("index,objective,status\n0,0.5,ok\n")
    out = render_report(tmp_path)
    assert out.status == "unknown"
    assert "No readable fit.json" in out.html.read_text(encoding="utf-8")


def test_empty_or_foreign_directory_is_a_data_error(tmp_path):
    """Nothing a fit or a batch writes: not a run directory (was: an 'unknown' report)."""
    with pytest.raises(DataError, match="not a run directory"):
        render_report(tmp_path)
    (tmp_path / "notes.txt").write_text("hello\n")
    with pytest.raises(DataError, match="not a run directory"):
        render_report(tmp_path)
    assert not (tmp_path / "report.html").exists()


def test_missing_run_dir_is_a_data_error(tmp_path):
    missing = tmp_path / "no_such_run"
    with pytest.raises(DataError, match="no_such_run") as info:
        render_report(missing)
    assert "run directory not found" in str(info.value)


PUBLISHED = """
name: two-mass-published
model:
  bodies:
    - {name: base_frame, mass: 100.0, dofs: [x]}
    - {name: head, mass: 50.0, dofs: [x]}
  springs:
    - {name: k_ground, between: [base_frame.x, ground], k: 4.0e6}
    - {name: k_link, between: [base_frame.x, head.x], k: 1.0e6}
  damping: {modal_zeta: 0.02}
  dt: 0.002
  duration_s: 3.0
excitation:
  - {dof: head.x, sine: {amplitude: 100.0, frequency_hz: 12.0}}
sensors:
  - {name: head_x, dof: head.x}
  - {name: frame_x, dof: base_frame.x}
targets:
  metric: rms
  units: m/s2
  rms: TARGETS
calibrate:
  parameters:
    k_link: {bounds: [2.0e5, 5.0e6], scale: log}
    k_ground: {bounds: [1.0e6, 1.0e7]}
  seed: 1                            # without it the fit, and so which parameter is left
                                     # undetermined by one target, changes from run to run
"""


def _published_run(tmp_path: Path, targets: str) -> Path:
    from tbmcal.app.fitting import fit

    cfg = tmp_path / "published.yaml"
    cfg.write_text(PUBLISHED.replace("TARGETS", targets))
    fit(cfg, out=tmp_path / "run", max_evals=30, progress=False)
    return tmp_path / "run"


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_published_targets_show_targets_and_simulated_only(tmp_path):
    out = render_report(_published_run(tmp_path, "{head_x: 1.5, frame_x: 0.4}"))
    page = _page(out)
    table = page.table("sensor", "error after (%)")
    assert table[0][1] == "published target (m/s²)"
    assert [r[1] for r in table[1:]] == ["1.5", "0.4"]
    text = " ".join(page.text)
    assert "Published target values" in text
    assert {"timeseries", "psd", "targets"} <= {p.stem for p in out.images}
    for img in page.images:
        decode_png(data_uri_png(img["src"]))


@pytest.mark.slow  # over 10 s on 2 shared vCPUs
def test_identifiability_warning_is_prominent(tmp_path):
    out = render_report(_published_run(tmp_path, "{head_x: 1.5}"))
    html_text = out.html.read_text(encoding="utf-8")
    assert 'class="notice warning"' in html_text
    assert html_text.index("Identifiability warning") < html_text.index('id="summary"')
    # one target cannot determine two stiffnesses: the local analysis names one (which one
    # depends on where the fit ends), and the other, tied to it, is not determined either
    # (fit.json's identifiability is the global answer); the report names the local one
    undetermined = json.loads((out.html.parent / "fit.json").read_text())["identifiability"][
        "undetermined"
    ]
    assert len(undetermined) == 2
    assert any(f"not determined by the data: {name}" in html_text for name in undetermined)
    assert any(w.startswith("identifiability") for w in out.warnings)
    table = _page(out).table("parameter", "flags")
    flags = {r[0]: r[-1] for r in table[1:]}
    assert all("not determined" in flags[name] for name in undetermined)


def test_batch_directory_plots_drift(fit_run, tmp_path, fit_json):
    batch = tmp_path / "batch"
    rows = []
    for i, name in enumerate(("log_01", "log_02", "log_03")):
        shutil.copytree(fit_run, batch / name, ignore=shutil.ignore_patterns("report*"))
        for p, spec in fit_json["parameters"].items():
            v = spec["value"] * (1 + 0.05 * i)
            rows.append(
                f"{name},2026-01-0{i + 1}T00:00:00Z,{p},{v},{0.9 * v},{1.1 * v},{int(i == 2)}"
            )
    (batch / "drift.csv").write_text(
        "log,log_time,parameter,value,lower,upper,flagged\n" + "\n".join(rows) + "\n"
    )
    (batch / "summary.csv").write_text(
        "log,status,objective_after\nlog_01,ok,0.3\nlog_02,ok,0.31\nlog_03,ok,0.4\n"
    )
    out = render_report(batch, render_runs=False)
    assert out.status == "batch"
    assert [p.stem for p in out.images] == ["drift"]
    page = _page(out)
    assert [r[0] for r in page.table("run", "verdict (or status)")[1:]] == [
        "log_01",
        "log_02",
        "log_03",
    ]
    assert "flagged" in " ".join(page.text)
    decode_png(data_uri_png(page.images[0]["src"]))
