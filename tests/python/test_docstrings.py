"""Every public name of the compiled core's stub has a docstring (the API site reads them).

ruff's pydocstyle rules (``[tool.ruff.lint]`` in pyproject.toml) hold the ``.py`` modules to
this; they do not look into stubs, and ``_core.pyi`` is the only source of the core's
documentation that the site (mkdocstrings, reading statically) and editors see. So this test
walks the stub itself: every public class, function, method and property, dunders aside.
"""

from __future__ import annotations

import ast
from pathlib import Path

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
