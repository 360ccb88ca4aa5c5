"""Pure formatters: numbers → text, and a tiny document model → HTML or Markdown strings.

No I/O and no plotting here. A report is a list of blocks (:class:`Heading`, :class:`Para`,
:class:`Notice`, :class:`Table`, :class:`Figure`); :func:`to_html` renders them into one
self-contained page (inline CSS, images as base64 data URIs, no scripts), :func:`to_markdown`
into GitHub-flavoured Markdown that links the images by relative path.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

# -- numbers -------------------------------------------------------------------------------------


def fmt_num(v: Any, digits: int = 4, zeros: bool = False) -> str:
    """A number with ``digits`` significant digits, compact exponent (3.294e6); '–' if absent;
    zeros: keep trailing zeros (2.0000e6 beside 1.9996e6: the digits are significant)."""
    if v is None or isinstance(v, bool):
        return "–" if v is None else str(v)
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    s = f"{x:#.{digits}g}" if zeros else f"{x:.{digits}g}"
    if zeros and s.endswith("."):
        s = s[:-1]
    if "e" in s:
        mant, exp = s.split("e")
        s = f"{mant}e{int(exp)}"
    return s


def distinct_digits(values: Sequence[Any], digits: int = 4, most: int = 10) -> int:
    """The fewest significant digits (at least ``digits``) that show the distinct finite ones
    of ``values`` (a value and its interval's bounds) as distinct numbers."""
    xs = set()
    for v in values:
        try:
            x = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(x):
            xs.add(x)
    for d in range(digits, most + 1):
        if len({fmt_num(x, d, zeros=True) for x in xs}) == len(xs):
            return d
    return most


def interval_text(value: Any, lo: Any, hi: Any, digits: int = 4) -> tuple[str, str]:
    """(value, "[lo, hi]") rounded alike, with enough digits that the three differ where the
    numbers do (k4 1.9996e6 in [1.9990e6, 2.0000e6], not 2e6 in [1.999e6, 2e6])."""
    d = distinct_digits([value, lo, hi], digits)
    z = d > digits
    return fmt_num(value, d, z), f"[{fmt_num(lo, d, z)}, {fmt_num(hi, d, z)}]"


def fmt_pct(v: Any) -> str:
    """A percentage with two decimals (the error table's error columns)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return "–"
    return "–" if not math.isfinite(x) else f"{x:.2f}"


def fmt_unit(u: str) -> str:
    """Display form of a unit: m/s2 → m/s²."""
    return {"m/s2": "m/s²", "m/s^2": "m/s²"}.get(u, u)


def fmt_duration(seconds: Any) -> str:
    """Seconds as 12.3 s, 4 min 05 s or 2 h 03 min."""
    try:
        s = float(seconds)
    except (TypeError, ValueError):
        return "–"
    if not math.isfinite(s):
        return "–"
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


def bound_position(value: float, lo: float, hi: float, scale: str = "linear") -> float | None:
    """Position of value in [lo, hi] as a fraction 0..1 (on a log axis when scale is log)."""
    try:
        v, a, b = float(value), float(lo), float(hi)
    except (TypeError, ValueError):
        return None
    if scale == "log":
        if min(v, a, b) <= 0:
            return None
        v, a, b = math.log10(v), math.log10(a), math.log10(b)
    if not all(map(math.isfinite, (v, a, b))) or b <= a:
        return None
    return min(max((v - a) / (b - a), 0.0), 1.0)


# -- document model ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2
    anchor: str = ""


@dataclass(frozen=True)
class Para:
    text: str
    small: bool = False


@dataclass(frozen=True)
class Notice:
    """A highlighted box: kind is info | progress | warning | error."""

    kind: str
    title: str
    text: str = ""
    items: tuple[str, ...] = ()


@dataclass(frozen=True)
class Bar:
    """A value's position within its bounds (0..1), drawn as a CSS bar in HTML; interval: its
    95 % interval's (lo, hi) positions, drawn as a band."""

    position: float | None
    initial: float | None = None
    flagged: bool = False
    label: str = ""
    interval: tuple[float, float] | None = None


@dataclass(frozen=True)
class Link:
    """A relative link (to another report) in a table cell."""

    text: str
    href: str


@dataclass(frozen=True)
class Table:
    """columns: titles; align: 'l' or 'r' per column; rows: cells (str or Bar)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    align: str = ""
    caption: str = ""
    flagged_rows: frozenset[int] = field(default_factory=frozenset)
    css_class: str = ""


@dataclass(frozen=True)
class Figure:
    """A PNG image; name is its file stem in the Markdown report's image folder."""

    name: str
    png: bytes
    caption: str = ""
    only: str = ""  # "md": Markdown only (the HTML shows the same thing in CSS)


Block = Heading | Para | Notice | Table | Figure

# -- HTML ----------------------------------------------------------------------------------------

CSS = """
*{box-sizing:border-box}
body{font-family:-apple-system,"Segoe UI",Roboto,"DejaVu Sans",Helvetica,Arial,sans-serif;
margin:0;color:#1f2328;background:#f6f8fa;line-height:1.45;font-size:15px}
main{max-width:1180px;margin:0 auto;padding:24px 28px 48px;background:#fff;min-height:100vh}
h1{font-size:26px;margin:0 0 4px}
h2{font-size:20px;margin:32px 0 10px;padding-bottom:4px;border-bottom:1px solid #d0d7de}
h3{font-size:16px;margin:20px 0 8px}
p.small{color:#57606a;font-size:13px;margin:2px 0 10px}
.status{display:inline-block;padding:2px 10px;border-radius:12px;font-weight:600;
font-size:13px;vertical-align:middle;margin-left:8px;color:#fff;background:#57606a}
.status.ok,.status.good{background:#1a7f37}.status.failed{background:#cf222e}
.status.interrupted,.status.running,.status.suspect{background:#9a6700}
.notice{border:1px solid;border-left-width:6px;border-radius:6px;padding:10px 14px;margin:12px 0}
.notice b{display:block;margin-bottom:2px}
.notice ul{margin:4px 0 0 0;padding-left:20px}
.notice.info{border-color:#54aeff;background:#ddf4ff}
.notice.progress{border-color:#d4a72c;background:#fff8c5}
.notice.warning{border-color:#d4a72c;background:#fff8c5}
.notice.error{border-color:#ff8182;background:#ffebe9}
table{border-collapse:collapse;margin:8px 0 14px;font-size:14px;display:block;max-width:100%;
overflow-x:auto}
th,td{border:1px solid #d0d7de;padding:4px 9px}
th{background:#f6f8fa;text-align:left;font-weight:600}
td.r,th.r{text-align:right;font-variant-numeric:tabular-nums}
tr.flag td{background:#fff8c5}
table.kv td:first-child{width:200px;font-weight:600;background:#f6f8fa}
table.kv td+td{min-width:420px}
caption{caption-side:bottom;text-align:left;color:#57606a;font-size:12px;padding-top:4px}
.bar{position:relative;width:170px;height:14px;background:linear-gradient(90deg,#eaeef2,#d8dee4);
border-radius:7px;margin:2px 0}
.bar .v{position:absolute;top:-2px;width:6px;height:18px;margin-left:-3px;border-radius:2px;
background:#0969da}
.bar.flag .v{background:#cf222e}
.bar .ci{position:absolute;top:1px;height:12px;border-radius:6px;background:#0969da55}
.bar.flag .ci{background:#cf222e55}
.bar .i{position:absolute;top:3px;width:8px;height:8px;margin-left:-4px;border-radius:50%;
border:2px solid #57606a;background:#fff}
.tag{display:inline-block;padding:0 7px;border-radius:9px;font-size:12px;margin-right:3px;
background:#fff8c5;border:1px solid #d4a72c}
.tag.ref{background:#ddf4ff;border-color:#54aeff}
table.batch{font-size:13px}table.batch td{white-space:nowrap}
table.batch small,table.batch .change{color:#57606a;font-size:12px}
figure{margin:12px 0 22px}
figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{color:#57606a;font-size:13px}
nav{font-size:13px;margin:6px 0 0}
nav a{margin-right:12px;color:#0969da;text-decoration:none}
code{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:13px}
footer{margin-top:36px;color:#57606a;font-size:12px}
"""


def _esc(s: Any) -> str:
    return html.escape(str(s), quote=True)


def bar_html(b: Bar) -> str:
    """The CSS bar of a Bar cell (pure HTML/CSS)."""
    if b.position is None:
        return _esc(b.label or "–")
    parts = [f'<div class="bar{" flag" if b.flagged else ""}" title="{_esc(b.label)}">']
    if b.interval is not None:
        lo, hi = b.interval
        parts.append(
            f'<span class="ci" style="left:{100 * lo:.1f}%;width:{100 * max(hi - lo, 0.005):.1f}%">'
            "</span>"
        )
    if b.initial is not None:
        parts.append(f'<span class="i" style="left:{100 * b.initial:.1f}%"></span>')
    parts.append(f'<span class="v" style="left:{100 * b.position:.1f}%"></span></div>')
    return "".join(parts)


def _cell_html(c: Any) -> str:
    if isinstance(c, Bar):
        return bar_html(c)
    if isinstance(c, RawHTML):
        return c.html
    if isinstance(c, Link):
        return f'<a href="{_esc(c.href)}">{_esc(c.text)}</a>'
    return _esc(c)


@dataclass(frozen=True)
class RawHTML:
    """Already-escaped HTML for a table cell (e.g. tags); text is its Markdown form."""

    html: str
    text: str


def tags(labels: Sequence[str]) -> RawHTML:
    """Flag tags for a table cell."""
    return RawHTML(
        "".join(f'<span class="tag">{_esc(t)}</span>' for t in labels), ", ".join(labels)
    )


def table_html(t: Table) -> str:
    """A Table as an HTML <table>."""
    align = t.align.ljust(len(t.columns), "l")
    cls = f' class="{_esc(t.css_class)}"' if t.css_class else ""
    out = [f"<table{cls}>"]
    if t.caption:
        out.append(f"<caption>{_esc(t.caption)}</caption>")
    out.append(
        "<thead><tr>"
        + "".join(f'<th class="{a}">{_esc(c)}</th>' for c, a in zip(t.columns, align, strict=True))
        + "</tr></thead><tbody>"
    )
    for i, row in enumerate(t.rows):
        rc = ' class="flag"' if i in t.flagged_rows else ""
        out.append(
            f"<tr{rc}>"
            + "".join(
                f'<td class="{a}">{_cell_html(c)}</td>' for c, a in zip(row, align, strict=False)
            )
            + "</tr>"
        )
    out.append("</tbody></table>")
    return "".join(out)


def kv_table(pairs: Sequence[tuple[str, str]], caption: str = "") -> Table:
    """A two-column key/value table."""
    return Table(("item", "value"), tuple((k, v) for k, v in pairs), "ll", caption, css_class="kv")


def png_data_uri(png: bytes) -> str:
    """A PNG as a data: URI."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _block_html(b: Block) -> str:
    if isinstance(b, Heading):
        anchor = f' id="{_esc(b.anchor)}"' if b.anchor else ""
        return f"<h{b.level}{anchor}>{_esc(b.text)}</h{b.level}>"
    if isinstance(b, Para):
        return f'<p class="small">{_esc(b.text)}</p>' if b.small else f"<p>{_esc(b.text)}</p>"
    if isinstance(b, Notice):
        items = "".join(f"<li>{_esc(i)}</li>" for i in b.items)
        body = f"<b>{_esc(b.title)}</b>" + (_esc(b.text.strip()) if b.text else "")
        return (
            f'<div class="notice {_esc(b.kind)}" role="note">{body}'
            + (f"<ul>{items}</ul>" if items else "")
            + "</div>"
        )
    if isinstance(b, Table):
        return table_html(b)
    if isinstance(b, Figure):
        if b.only == "md":
            return ""
        cap = f"<figcaption>{_esc(b.caption)}</figcaption>" if b.caption else ""
        return (
            f'<figure><img src="{png_data_uri(b.png)}" data-figure="{_esc(b.name)}" '
            f'alt="{_esc(b.caption or b.name)}">'
            f"{cap}</figure>"
        )
    raise TypeError(f"not a report block: {type(b).__name__}")


def to_html(
    title: str,
    blocks: Sequence[Block],
    *,
    status: str = "",
    nav: Sequence[tuple[str, str]] = (),
    footer: str = "",
    badge: str = "",
) -> str:
    """A self-contained HTML page: inline CSS, images embedded, no scripts. status: the
    header badge's kind (its colour), badge: its text (default: status)."""
    badge = (
        f' <span class="status {_esc(status)}" id="status-badge">{_esc(badge or status)}</span>'
        if status
        else ""
    )
    links = "".join(f'<a href="#{_esc(a)}">{_esc(t)}</a>' for a, t in nav)
    body = "\n".join(_block_html(b) for b in blocks)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{_esc(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n"
        f"<h1>{_esc(title)}{badge}</h1>\n"
        + (f"<nav>{links}</nav>\n" if links else "")
        + body
        + (f"\n<footer>{_esc(footer)}</footer>" if footer else "")
        + "\n</main>\n</body>\n</html>\n"
    )


# -- Markdown ------------------------------------------------------------------------------------


def _md_cell(c: Any) -> str:
    if isinstance(c, Bar):
        if c.position is None:
            return c.label or "–"
        n = 10
        k = min(int(round(c.position * n)), n)
        line = ["─"] * (n + 1)
        if c.interval is not None:  # the 95 % interval as ═ around the value
            a, b = (min(int(round(v * n)), n) for v in c.interval)
            line[a : b + 1] = ["═"] * (b + 1 - a)
        line[k] = "●"
        return "`" + "".join(line) + "`" + (" ⚑" if c.flagged else "")
    if isinstance(c, RawHTML):
        return c.text
    if isinstance(c, Link):
        return f"[{c.text}]({c.href.replace(' ', '%20')})"
    return str(c).replace("|", "\\|").replace("\n", " ")


def table_md(t: Table) -> str:
    """A Table as a GitHub-flavoured Markdown pipe table."""
    align = t.align.ljust(len(t.columns), "l")
    lines = [
        "| " + " | ".join(_md_cell(c) for c in t.columns) + " |",
        "|" + "|".join("---:" if a == "r" else ":---" for a in align) + "|",
    ]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in t.rows]
    if t.caption:
        lines += ["", f"*{t.caption}*"]
    return "\n".join(lines)


def _block_md(b: Block, images: Mapping[str, str]) -> str:
    if isinstance(b, Heading):
        return "#" * b.level + " " + b.text
    if isinstance(b, Para):
        return f"*{b.text}*" if b.small else b.text
    if isinstance(b, Notice):
        label = {"error": "❌", "warning": "⚠️", "progress": "⏳"}.get(b.kind, "ℹ️")
        lines = [f"> {label} **{b.title}**" + (f" {b.text.strip()}" if b.text else "")]
        lines += [">", *(f"> - {i}" for i in b.items)] if b.items else []
        return "\n".join(lines)
    if isinstance(b, Table):
        return table_md(b)
    if isinstance(b, Figure):
        src = images.get(b.name, f"{b.name}.png")
        alt = (b.caption or b.name).replace("]", ")").replace("[", "(")
        return f"![{alt}]({src})" + (f"\n\n*{b.caption}*" if b.caption else "")
    raise TypeError(f"not a report block: {type(b).__name__}")


def to_markdown(
    title: str,
    blocks: Sequence[Block],
    *,
    images: Mapping[str, str],
    status: str = "",
    footer: str = "",
) -> str:
    """The report as Markdown; images maps a Figure's name to its relative path."""
    head = f"# {title}" + (f" — `{status}`" if status else "")
    parts = [head, *(_block_md(b, images) for b in blocks)]
    if footer:
        parts.append(f"---\n*{footer}*")
    return "\n\n".join(parts) + "\n"
