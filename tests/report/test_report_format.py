"""The pure formatters: numbers, positions within bounds, tables to HTML and Markdown."""

from __future__ import annotations

import pytest
from report_helpers import parse

from tbmcal.report import format as fm


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (3293924.645, "3.294e6"),
        (0.25857, "0.2586"),
        (7.568057, "7.568"),
        (2e-7, "2e-7"),
        (None, "–"),
        (float("nan"), "–"),
        (12, "12"),
    ],
)
def test_fmt_num(value, text):
    assert fm.fmt_num(value) == text


def test_fmt_pct_and_units():
    assert fm.fmt_pct(25.8791) == "25.88"
    assert fm.fmt_pct(-42.6174) == "-42.62"
    assert fm.fmt_unit("m/s2") == "m/s²" and fm.fmt_unit("g") == "g"


def test_bound_position_linear_and_log():
    assert fm.bound_position(5.0, 0.0, 10.0) == pytest.approx(0.5)
    assert fm.bound_position(1e6, 1e5, 1e7, "log") == pytest.approx(0.5)
    assert fm.bound_position(1e7, 1e5, 1e7, "log") == pytest.approx(1.0)
    assert fm.bound_position(1.0, 0.0, 10.0, "log") is None  # log of a non-positive bound
    assert fm.bound_position(1.0, 2.0, 2.0) is None


def test_table_html_escapes_and_flags_rows():
    t = fm.Table(("name", "value"), (("<k1>", "1"), ("k&2", "2")), "lr", flagged_rows={1})
    html_text = fm.table_html(t)
    assert "<k1>" not in html_text and "&lt;k1&gt;" in html_text
    page = parse(html_text)
    assert page.tables == [[["name", "value"], ["<k1>", "1"], ["k&2", "2"]]]
    assert html_text.count('class="flag"') == 1


def test_table_md_escapes_pipes_and_aligns():
    t = fm.Table(("a", "b"), (("x|y", fm.Bar(0.5)),), "lr")
    lines = fm.table_md(t).splitlines()
    assert lines[1] == "|:---|---:|"
    assert "x\\|y" in lines[2] and "●" in lines[2]


def test_bar_draws_the_interval_band_around_the_value():
    bar = fm.Bar(0.5, 0.1, interval=(0.3, 0.8))
    html_text = fm.bar_html(bar)
    assert 'class="ci" style="left:30.0%;width:50.0%"' in html_text
    cell = fm.table_md(fm.Table(("b",), ((bar,),), "l")).splitlines()[2]
    assert "`───══●═══──`" in cell  # positions 3..8 of 0..10, value at 5
    assert 'class="ci"' not in fm.bar_html(fm.Bar(0.5))


def test_to_html_has_no_scripts_and_embeds_figures():
    png = b"\x89PNG\r\n\x1a\nfake"
    blocks = [
        fm.Notice("warning", "Careful.", "text", ("item",)),
        fm.Figure("plot", png, "a plot"),
        fm.Figure("md_only", png, "markdown only", only="md"),
    ]
    html_text = fm.to_html("T", blocks, status="ok")
    page = parse(html_text)
    assert "script" not in page.tags
    assert len(page.images) == 1 and page.images[0]["src"] == fm.png_data_uri(png)
    md = fm.to_markdown("T", blocks, images={"plot": "f/plot.png", "md_only": "f/md_only.png"})
    assert "(f/plot.png)" in md and "(f/md_only.png)" in md and "> ⚠️ **Careful.** text" in md
