"""docs/config.md against the specs: every config key of every spec (a dataclass of
``tbmcal._spec.option`` fields, found in every tbmcal module) is written in the reference, in
an inline code span of its prose or tables (a row's `` `key` ``, or a ``{key: ...}`` in a
sentence). The load generators' keys are in docs/templates.md, which docs/config.md points to
for them. A key added to a spec without its docs line fails here."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import tbmcal
from tbmcal._spec import keys_of

DOCS = Path(__file__).resolve().parents[1] / "docs"
#: the modules whose specs another page documents (docs/config.md links it)
ELSEWHERE = {"tbmcal.simulation.load_specs": "templates.md"}


def specs() -> list[type]:
    """Every spec class of tbmcal: a dataclass with a field made by ``option``."""
    out = []
    for info in pkgutil.walk_packages(tbmcal.__path__, "tbmcal."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if (inspect.isclass(obj) and dataclasses.is_dataclass(obj)
                    and obj.__module__ == module.__name__
                    and any("kind" in f.metadata for f in dataclasses.fields(obj))):  # fmt: skip
                out.append(obj)
    return out


def documented_words(text: str) -> set[str]:
    """The identifiers written in the page's inline code spans (a span may wrap a line); the
    fenced examples do not count: a key needs its line of prose or its table row."""
    prose = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    words: set[str] = set()
    for span in re.findall(r"`([^`]+)`", prose):
        words.update(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", span))
    return words


def undocumented(classes: list[type], pages: dict[str, str]) -> list[str]:
    """``module.Spec.key`` of each key no page of its spec documents (``pages``: file name ->
    text; a spec's page is docs/config.md unless :data:`ELSEWHERE` names another)."""
    words = {name: documented_words(text) for name, text in pages.items()}
    out = []
    for cls in classes:
        page = ELSEWHERE.get(cls.__module__, "config.md")
        out += [f"{cls.__module__}.{cls.__name__}.{k}" for k in keys_of(cls)
                if k not in words[page]]  # fmt: skip
    return out


def _pages() -> dict[str, str]:
    return {name: (DOCS / name).read_text(encoding="utf-8")
            for name in ("config.md", *ELSEWHERE.values())}  # fmt: skip


def test_every_spec_key_is_in_the_config_reference():
    found = specs()
    names = {c.__qualname__ for c in found}
    assert {"CalibrateSpec", "MeasurementSpec", "ModelSpec", "Targets"} <= names  # the scan
    assert undocumented(found, _pages()) == []


def test_a_key_added_to_a_spec_without_its_docs_line_fails():
    from tbmcal._spec import option
    from tbmcal.config.sections import SolverSpec
    from tbmcal.value_rules import Rule

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class GrownSolverSpec(SolverSpec):
        brand_new_tolerance: float = option(1e-6, Rule.POSITIVE)

    GrownSolverSpec.__module__ = SolverSpec.__module__
    pages = _pages()
    assert undocumented([SolverSpec], pages) == []
    assert undocumented([GrownSolverSpec], pages) == [
        "tbmcal.config.sections.GrownSolverSpec.brand_new_tolerance"
    ]
    pages["config.md"] += "\n| `brand_new_tolerance` | 1e-6 | the new key |\n"
    assert undocumented([GrownSolverSpec], pages) == []
