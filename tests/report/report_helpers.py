"""Helpers of the report tests: an HTML collector and PNG decoding."""

from __future__ import annotations

import base64
import io
from html.parser import HTMLParser

import numpy as np


class Page(HTMLParser):
    """Collects tables (rows of cell texts), images, tags and text of an HTML page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tables: list[list[list[str]]] = []
        self.images: list[dict[str, str]] = []
        self.tags: list[str] = []
        self.links: list[str] = []
        self.text: list[str] = []
        self._cell: list[str] | None = None
        self._row: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "img":
            self.images.append({k: v or "" for k, v in a.items()})
        if "href" in a:
            self.links.append(a["href"] or "")

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[-1].append(self._row)
            self._row = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)

    def table(self, first_header: str, containing: str) -> list[list[str]]:
        """The table whose header row starts with first_header and has a containing column."""
        for t in self.tables:
            if t and t[0] and t[0][0] == first_header and any(containing in c for c in t[0]):
                return t
        raise AssertionError(f"no table with header {first_header!r} … {containing!r}")


def parse(html_text: str) -> Page:
    p = Page()
    p.feed(html_text)
    p.close()
    return p


def decode_png(data: bytes) -> np.ndarray:
    """A PNG's pixels (fails the test when it does not decode)."""
    from matplotlib.image import imread

    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    return imread(io.BytesIO(data), format="png")


def data_uri_png(src: str) -> bytes:
    prefix = "data:image/png;base64,"
    assert src.startswith(prefix), f"image is not an embedded PNG: {src[:60]!r}"
    return base64.b64decode(src[len(prefix) :], validate=True)
