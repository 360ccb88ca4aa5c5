"""The kernels' twin convention: every public ``@njit`` kernel ``f`` in tbmcal/kernels has a
plain-numpy twin ``f_numpy``, in its own module or in the module's ``_ref`` companion
(``newmark.py`` -> ``newmark_ref.py``), and some test calls that twin (the tests compare each
kernel with its twin). Private ``_helpers`` are parts of a public kernel and are compared
through it. A new kernel without a twin, or a twin no test calls, fails here."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KERNELS = ROOT / "tbmcal" / "kernels"
TESTS = ROOT / "tests"


def _is_njit(decorator: ast.expr) -> bool:
    target = decorator.func if isinstance(decorator, ast.Call) else decorator
    name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
    return name == "njit"


def _functions(path: Path) -> dict[str, ast.FunctionDef]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}


def kernels(folder: Path) -> dict[str, Path]:
    """Each public ``@njit`` function name in the folder's modules -> its module."""
    out = {}
    for path in sorted(folder.glob("*.py")):
        for name, fn in _functions(path).items():
            if not name.startswith("_") and any(_is_njit(d) for d in fn.decorator_list):
                out[name] = path
    return out


def missing_twins(folder: Path) -> list[str]:
    """The kernels with no ``<name>_numpy`` in their module or its ``_ref`` companion."""
    out = []
    for name, path in kernels(folder).items():
        places = [path, path.with_name(f"{path.stem}_ref.py")]
        twins = {n for p in places if p.exists() for n in _functions(p)}
        if f"{name}_numpy" not in twins:
            out.append(f"{path.name}:{name}")
    return out


def uncompared_twins(folder: Path, tests: Path) -> list[str]:
    """The twins of kernels that no test file calls."""
    text = "\n".join(p.read_text(encoding="utf-8") for p in tests.rglob("test_*.py"))
    return [f"{name}_numpy" for name in kernels(folder)
            if not re.search(rf"\b{name}_numpy\s*\(", text)]  # fmt: skip


def test_every_kernel_has_a_twin_that_a_test_compares():
    found = kernels(KERNELS)
    assert {"newmark_modal", "exact_run", "reversals"} <= set(found)  # the scan sees them
    assert missing_twins(KERNELS) == []
    assert uncompared_twins(KERNELS, TESTS) == []


def test_a_new_kernel_without_a_twin_is_found(tmp_path):
    (tmp_path / "fast.py").write_text(
        "from numba import njit\n\n"
        "@njit(cache=True)\ndef old(x):\n    return x\n\n"
        "def old_numpy(x):\n    return x\n\n"
        "@njit\ndef brand_new(x):\n    return 2 * x\n\n"
        "@njit\ndef _helper(x):\n    return x\n"
    )
    (tmp_path / "fast_ref.py").write_text("def other_numpy(x):\n    return x\n")
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_fast.py").write_text("def test_old():\n    assert old(1) == old_numpy(1)\n")
    assert missing_twins(tmp_path) == ["fast.py:brand_new"]
    assert uncompared_twins(tmp_path, tests) == ["brand_new_numpy"]
