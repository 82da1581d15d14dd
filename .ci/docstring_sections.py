#!/usr/bin/env python3
"""Check that every docstring section of the package is the numpy style the API site reads.

mkdocstrings (griffe's numpy parser) reads ``name : type`` and then an indented description.
The older one-line form ``name : what it is`` parses without a warning, as a *type* that is a
sentence and no description, and so renders as a table of long types with empty
descriptions; prose left under an ``Attributes`` heading becomes more attributes. So this
fails on

- any warning griffe logs while parsing a docstring;
- a parameter, attribute, return, yield, raise or warn entry without a description;
- an entry whose type reads as prose: it ends in ``.`` or ``:``, has a word of a sentence
  (``the``, ``a``, ``is``, ...) or more than ten words.

It is a mkdocs hook (``hooks:`` in mkdocs.yml: ``make docs`` fails on a finding), and a
script: ``python .ci/docstring_sections.py`` prints the findings and exits 1 if there are
any. ``tests/python/test_docstrings.py`` runs :func:`findings` too.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_ITEM_SECTIONS = {"parameters", "other parameters", "attributes", "returns", "yields", "raises", "warns"}


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


#: Words of a sentence, not of a type (``tuple of uvms_osc.ThrusterFault``, ``float or None``,
#: ``array_like, shape (K, 4) or (K, 3)`` are types).
_PROSE_WORDS = {"the", "a", "an", "is", "are", "if", "per", "each", "used", "with", "its", "this"}


def _entry_problem(annotation: str, description: str) -> str | None:
    if not description.strip():
        return "no description (the one-line 'name : description' form?)"
    words = annotation.replace(",", " ").split()
    if annotation.rstrip().endswith((".", ":")) or _PROSE_WORDS & set(words) or len(words) > 10:
        return f"its type reads as prose: {annotation!r}"
    return None


def docstring_findings(docstring: str, where: str = "<docstring>") -> list[str]:
    """The findings of one docstring (numpy style), each ``where: section 'name': problem``."""
    import griffe

    collect = _Collect()
    logger = logging.getLogger("griffe")
    logger.addHandler(collect)
    try:
        sections = griffe.Docstring(docstring).parse("numpy")
    finally:
        logger.removeHandler(collect)
    out = [f"{where}: griffe: {m}" for m in collect.messages]
    for section in sections:
        kind = section.kind.value
        if kind not in _ITEM_SECTIONS:
            continue
        for item in section.value:
            annotation = str(getattr(item, "annotation", None) or "")
            problem = _entry_problem(annotation, getattr(item, "description", "") or "")
            if problem:
                out.append(f"{where}: {kind} {getattr(item, 'name', '') or annotation!r}: {problem}")
    return out


def findings(package: str = "uvms_osc") -> list[str]:
    """Every finding in the docstrings of ``package`` (read statically from ``python/``, the
    compiled core from its stub), private names included."""
    import griffe

    root = griffe.load(package, search_paths=[str(ROOT / "python")], allow_inspection=False)
    out: list[str] = []
    seen: set[str] = set()

    def walk(obj) -> None:
        if obj.path in seen or obj.is_alias:
            return
        seen.add(obj.path)
        if obj.docstring is not None:
            out.extend(docstring_findings(obj.docstring.value, obj.path))
        for member in list(obj.members.values()):
            walk(member)

    walk(root)
    return out


def on_pre_build(config) -> None:  # mkdocs hook
    """Fail the site build on a finding."""
    found = findings()
    if found:
        from mkdocs.exceptions import PluginError

        raise PluginError("docstring sections that are not numpy style:\n  " + "\n  ".join(found))


if __name__ == "__main__":
    found = findings()
    print("\n".join(found) if found else "docstring sections: all numpy style")
    sys.exit(1 if found else 0)
