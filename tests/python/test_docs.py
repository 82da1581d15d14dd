"""Every Python code block in README.md and docs/*.md runs (so the documentation cannot rot).

The collector is this file's own, small on purpose:

- A block is a fenced block whose info string is ``python`` or ``py`` (```` ```python ````);
  ``pycon``, ``bash``, ``toml`` and bare fences are not Python and are not run.
- A block that must not run has the line ``<!-- no-run -->`` directly above its opening
  fence. Keep the mark rare: a block that needs a file should use a shipped one (for
  example ``uvms_osc.vehicles.bluerov2_alpha.urdf_path()``).
- The blocks of one file run in order in one namespace, so a later block may use the names
  an earlier one defined, as a reader who pastes them one after another would.
- They run in a fresh temporary directory that links every top-level entry of the repository
  (``docs``, ``examples``, ``python``, ...), so paths relative to the repository root resolve,
  while what a block writes (``out/...``, ``run.gif``) lands in the temporary directory.
- A failure names the file and the line of the block, and the traceback's frames point at the
  markdown file's own line numbers.
"""

from __future__ import annotations

import os
import re
import textwrap
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NO_RUN = "<!-- no-run -->"
PYTHON_INFO = {"python", "py"}
# Top-level entries that are not linked into the working directory: build products, outputs
# and version-control state a block has no business reading.
NOT_LINKED = {".git", ".venv", "target", "out", "site", "dist"}

_FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})(?P<info>[^`]*)$")


@dataclass(frozen=True)
class Block:
    """One fenced code block: its info word, first code line (1-based), code and no-run mark."""

    info: str
    line: int
    code: str
    no_run: bool


def parse_blocks(text: str) -> list[Block]:
    """Every fenced code block of a markdown text, in order (any info string).

    A fence closes on a line of the same character, at least as long, and nothing else
    (CommonMark). An indented block (inside a list item) is dedented by its fence's indent.
    An unclosed fence is an error: it would silently swallow the rest of the file.
    """
    lines = text.splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        words = m["info"].strip().split()
        info = words[0].lower() if words else ""
        no_run = i > 0 and lines[i - 1].strip() == NO_RUN
        start = i + 1
        j = start
        while j < len(lines):
            close = lines[j].strip()
            if close and set(close) == {fence[0]} and len(close) >= len(fence):
                break
            j += 1
        else:
            raise ValueError(f"line {i + 1}: the fence {fence!r} opened here is never closed")
        body = [ln[indent:] if ln[:indent].strip() == "" else ln for ln in lines[start:j]]
        blocks.append(Block(info, start + 1, textwrap.dedent("\n".join(body)) + "\n", no_run))
        i = j + 1
    return blocks


def python_blocks(path: Path) -> list[Block]:
    """The Python blocks of one markdown file, in order."""
    return [b for b in parse_blocks(path.read_text(encoding="utf-8")) if b.info in PYTHON_INFO]


def documents() -> list[Path]:
    """README.md and every page of the documentation site (docs/**/*.md)."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def run_blocks(path: Path, blocks: list[Block], workdir: Path) -> None:
    """Run the blocks in order in one namespace, in ``workdir``; fail naming file and line."""
    namespace: dict = {"__name__": "__docs__"}
    name = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)
    old = Path.cwd()
    os.chdir(workdir)
    try:
        for k, block in enumerate(blocks, 1):
            if block.no_run:
                continue
            # Pad so the compiled code's line numbers are the markdown file's own.
            source = "\n" * (block.line - 1) + block.code
            failure = None
            try:
                exec(compile(source, name, "exec"), namespace)
            except BaseException as exc:  # a block's failure, whatever it is, names where
                # The traceback from the block's own frame on (not this collector's).
                tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__.tb_next))
                failure = (
                    f"{name}:{block.line}: Python block {k} of {len(blocks)} raised "
                    f"{type(exc).__name__}: {exc}\n{tb}"
                )
            if failure is not None:
                pytest.fail(failure, pytrace=False)
    finally:
        os.chdir(old)


def _workdir(tmp_path: Path) -> Path:
    for entry in ROOT.iterdir():
        if entry.name not in NOT_LINKED:
            (tmp_path / entry.name).symlink_to(entry, target_is_directory=entry.is_dir())
    return tmp_path


@pytest.mark.parametrize(
    "path", [p for p in documents() if python_blocks(p)], ids=lambda p: p.relative_to(ROOT).as_posix()
)
def test_python_blocks_run(path, tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    run_blocks(path, python_blocks(path), _workdir(tmp_path))


def test_the_documents_have_python_blocks_and_few_are_marked():
    blocks = [b for path in documents() for b in python_blocks(path)]
    assert len(blocks) >= 5  # README and docs/ hold the examples a reader pastes
    marked = sum(b.no_run for b in blocks)
    assert marked <= max(2, len(blocks) // 5), f"{marked} of {len(blocks)} blocks are marked no-run"


# The collector itself, on texts whose blocks are known.

_SAMPLE = """\
Text.

```python
a = 1
```

<!-- no-run -->
```python
raise RuntimeError("never runs")
```

```bash
echo not python
```

- a list item:

  ```py
  b = a + 1
  ```

````python
c = "```"
````
"""


def test_parse_blocks_finds_the_blocks_their_lines_and_marks():
    blocks = parse_blocks(_SAMPLE)
    assert [b.info for b in blocks] == ["python", "python", "bash", "py", "python"]
    assert [b.line for b in blocks] == [4, 9, 13, 19, 23]
    assert [b.no_run for b in blocks] == [False, True, False, False, False]
    assert blocks[3].code == "b = a + 1\n"  # dedented out of the list item
    assert blocks[4].code == 'c = "```"\n'  # a longer fence holds a shorter one


def test_the_mark_must_be_directly_above_the_fence():
    text = "<!-- no-run -->\n\n```python\nx = 1\n```\n"
    assert parse_blocks(text)[0].no_run is False


def test_an_unclosed_fence_is_an_error():
    with pytest.raises(ValueError, match="line 2"):
        parse_blocks("x\n```python\nx = 1\n")


def test_blocks_share_a_namespace_skip_marked_ones_and_write_into_the_workdir(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(_SAMPLE + "\n```python\nopen('o.txt', 'w').write(f'{a} {b} {c}')\n```\n")
    (tmp_path / "work").mkdir()
    run_blocks(doc, python_blocks(doc), tmp_path / "work")  # the marked block would raise
    assert (tmp_path / "work" / "o.txt").read_text() == "1 2 ```"


def test_a_failing_block_names_the_file_and_line(tmp_path):
    doc = tmp_path / "bad.md"
    doc.write_text("# t\n\n```python\nx = 1\n```\n\n```python\ny = x\nz = 1 / 0\n```\n")
    with pytest.raises(pytest.fail.Exception) as info:
        run_blocks(doc, python_blocks(doc), tmp_path)
    message = str(info.value)
    assert f"{doc}:8: Python block 2 of 2 raised ZeroDivisionError" in message
    assert f'File "{doc}", line 9' in message  # the traceback points at the markdown line
