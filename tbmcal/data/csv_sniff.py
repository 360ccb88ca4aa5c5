"""The layout of a delimited text log, sniffed from its first 256 KiB: encoding (UTF-8,
UTF-8 with BOM, UTF-16, Latin-1), delimiter, decimal mark, metadata lines, header and first
data line."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..exceptions import DataError


@dataclass
class CsvLayout:
    """Where the header and data of a text log are, and how to parse them."""

    delimiter: str
    decimal: str
    header_line: int | None  # 0-based file line of the header, None when headerless
    data_line: int
    n_fields: int
    encoding: str
    metadata: dict[str, str] = field(default_factory=dict)
    blank_before_data: bool = False  # blank lines inside the data shift the line numbers


_CANDIDATES = (",", ";", "\t", "|", " ")


def split_fields(line: str, delim: str) -> list[str]:
    """The fields of a line (" ": any run of whitespace)."""
    return line.split() if delim == " " else line.split(delim)


def _is_number(s: str, decimal: str) -> bool:
    s = s.strip().strip('"')
    if not s:
        return True  # an empty field is a missing value, checked later
    if decimal == ",":
        s = s.replace(",", ".")
    try:
        float(s)
    except ValueError:
        return False
    return True


def _utf16(head: bytes) -> str | None:
    """The UTF-16 codec of a file's first bytes: its byte-order mark, else ASCII-range text
    with a NUL in every other byte (little or big endian); None for anything else."""
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "utf-16"
    n = min(len(head), 4096) // 2 * 2
    if n < 8:
        return None
    even, odd = head[0:n:2], head[1:n:2]
    if odd.count(0) > 0.95 * len(odd) and even.count(0) < 0.05 * len(even):
        return "utf-16-le"
    if even.count(0) > 0.95 * len(even) and odd.count(0) < 0.05 * len(odd):
        return "utf-16-be"
    return None


def sniff_csv(path: Path, delimiter: str | None) -> CsvLayout:
    """The layout of a text log (``delimiter``: given, else detected); DataError for a binary
    file or one without rows of numbers."""
    src = str(path)
    limit = 1 << 18
    with open(path, "rb") as f:
        head = f.read(limit)
    if not head.strip():
        raise DataError("the file is empty (only whitespace)", file=src)
    binary = DataError(
        "this is not a text (CSV) file: it contains binary bytes; check the file and its extension",
        file=src,
    )
    utf16 = _utf16(head)
    if utf16 is None and b"\x00" in head:
        raise DataError(
            f"this is not a text (CSV) file: it contains binary bytes ({head.count(0)} NUL bytes "
            f"in the first {len(head)}); check the file and its extension",
            file=src,
        )
    encoding = "utf-8"
    if utf16 is not None:  # a spreadsheet's "Unicode text" export
        encoding = utf16
        text = head[: len(head) // 2 * 2].decode(utf16, errors="ignore")
        if len(head) == limit:
            text = text[:-1]  # possibly half a surrogate pair
        if text.startswith("\ufeff"):
            text = text[1:]
        if "\x00" in text:
            raise DataError(
                f"this looks like a UTF-16 text file ({utf16}) but holds NUL characters; "
                "save it again as UTF-8 CSV",
                file=src,
            )
    else:
        try:
            text = head.decode("utf-8")
        except UnicodeDecodeError as e:
            if e.start < len(head) - 4:
                encoding = "latin-1"
                text = head.decode("latin-1")
            else:
                text = head[: e.start].decode("utf-8")
    ctrl = sum(1 for c in text if ord(c) < 32 and c not in "\r\n\t\f\v")
    if ctrl > 0.01 * len(text):
        raise binary
    if text.startswith("\ufeff"):
        text = text[1:]
        encoding = "utf-8-sig"
    lines = text.split("\n")
    if len(head) == limit:
        lines = lines[:-1]  # possibly truncated
    lines = [ln.rstrip("\r") for ln in lines]
    start = 0
    m = re.match(r"^\s*sep=(.)\s*$", lines[0]) if lines else None
    if m:
        delimiter = delimiter or m.group(1)
        start = 1
    body = [ln for ln in lines[start:] if ln.strip()]
    tail = body[len(body) // 2 :] or body

    def decimal_for(d: str) -> str:
        if d == ",":
            return "."
        sample = [f for ln in tail[:50] for f in split_fields(ln, d)]
        comma = any(re.fullmatch(r"\s*[+-]?\d+,\d+([eE][+-]?\d+)?\s*", f) for f in sample)
        return "," if comma and not any("." in f for f in sample) else "."

    if delimiter is None:
        best: tuple[float, str] | None = None
        for d in _CANDIDATES:
            counts = Counter(len(split_fields(ln, d)) for ln in tail)
            nf, hits = counts.most_common(1)[0]
            if nf < 2:
                continue
            dec = decimal_for(d)
            fields = [f for ln in tail[:50] for f in split_fields(ln, d)]
            numeric = sum(_is_number(f, dec) for f in fields) / max(len(fields), 1)
            score = hits / len(tail) * numeric
            if best is None or score > best[0] + 1e-9:
                best = (score, d)
        delimiter = best[1] if best else ","
    counts = Counter(len(split_fields(ln, delimiter)) for ln in tail)
    n_fields = counts.most_common(1)[0][0]
    decimal = decimal_for(delimiter)

    def is_data(ln: str) -> bool:
        fs = split_fields(ln, delimiter)
        return len(fs) == n_fields and all(_is_number(f, decimal) for f in fs)

    data_line = None
    for i in range(start, len(lines)):
        if not lines[i].strip() or not is_data(lines[i]):
            continue
        window = [ln for ln in lines[i : i + 6] if ln.strip()]
        if all(is_data(ln) for ln in window):
            data_line = i
            break
    if data_line is None:
        raise DataError(
            f"no rows of numbers found (delimiter {delimiter!r}, {n_fields} fields per row); "
            "expected a header line followed by numeric rows",
            file=src,
        )
    header_line = None
    j = data_line - 1
    while j >= start and not lines[j].strip():
        j -= 1
    if j >= start and len(split_fields(lines[j], delimiter)) == n_fields and not is_data(lines[j]):
        header_line = j
    meta: dict[str, str] = {}
    for ln in lines[start : header_line if header_line is not None else data_line]:
        if not ln.strip():
            continue
        parts = split_fields(ln, delimiter)
        k = parts[0].strip().rstrip(":").strip()
        meta[k or ln.strip()] = delimiter.join(parts[1:]).strip() if len(parts) > 1 else ""
    rest = lines[data_line:]
    while rest and not rest[-1].strip():
        rest = rest[:-1]
    blank = any(not ln.strip() for ln in rest)
    return CsvLayout(delimiter, decimal, header_line, data_line, n_fields, encoding, meta, blank)
