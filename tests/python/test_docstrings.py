"""Every public name of the compiled core's stub has a docstring (the API site reads them).

ruff's pydocstyle rules (``[tool.ruff.lint]`` in pyproject.toml) hold the ``.py`` modules to
this; they do not look into stubs, and ``_core.pyi`` is the only source of the core's
documentation that the site (mkdocstrings, reading statically) and editors see. So this test
walks the stub itself: every public class, function, method and property, dunders aside.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import uvms_osc._core as core

STUB = Path(__file__).resolve().parents[2] / "python" / "uvms_osc" / "_core.pyi"


def _public_defs(tree: ast.Module) -> list[tuple[str, ast.AST]]:
    out = []
    for node in tree.body:
        if isinstance(node, ast.ClassDef | ast.FunctionDef) and not node.name.startswith("_"):
            out.append((node.name, node))
            if isinstance(node, ast.ClassDef):
                for item in node.body:
                    if isinstance(item, ast.FunctionDef) and not item.name.startswith("_"):
                        out.append((f"{node.name}.{item.name}", item))
    return out


def test_every_public_name_of_the_core_stub_has_a_docstring():
    defs = _public_defs(ast.parse(STUB.read_text(encoding="utf-8")))
    assert len(defs) > 50  # the stub was read: Model alone has more methods than that
    missing = [name for name, node in defs if not ast.get_docstring(node)]
    assert not missing, f"_core.pyi: no docstring for {missing}"


def test_the_stub_documents_what_the_compiled_module_has():
    # A name the stub lists must exist in the extension (stubtest checks signatures; this
    # keeps the documented names honest even where stubtest is not run).
    for name, _ in _public_defs(ast.parse(STUB.read_text(encoding="utf-8"))):
        obj = core
        for part in name.split("."):
            assert hasattr(obj, part), f"_core.pyi documents {name}, which uvms_osc._core lacks"
            obj = getattr(obj, part)


def _sections_check():
    import importlib.util

    pytest.importorskip("griffe")  # the docs extra (mkdocstrings' parser); CI installs it
    path = STUB.parents[2] / ".ci" / "docstring_sections.py"
    spec = importlib.util.spec_from_file_location("docstring_sections", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docstring_sections_are_numpy_style():
    """What ``make docs`` checks (its mkdocs hook): griffe's numpy parser reads every entry
    of every section as ``name : type`` with a description."""
    check = _sections_check()
    assert check.findings() == []


@pytest.mark.parametrize(
    "doc, problem",
    [
        ("Parameters\n----------\nxi : the state (nq,).\n", "no description"),
        ("Parameters\n----------\nxi : the state, m\n    continued.\n", "reads as prose"),
        ("Attributes\n----------\nu : float\n    Thrust.\n\nThe rest is prose.\n", "no description"),
    ],
)
def test_the_sections_check_catches_the_one_line_form(doc, problem):
    check = _sections_check()
    found = check.docstring_findings(doc)
    assert found and problem in found[0], found
    good = "Parameters\n----------\nxi : numpy.ndarray, shape (nq,)\n    The state.\n"
    assert check.docstring_findings(good) == []
