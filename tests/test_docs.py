"""The documentation runs: every ```python block of README.md and docs/*.md, and a strict mkdocs build."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOC_FILES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
#: An HTML comment on the last non-blank line before a fence marks the block as not runnable.
NO_TEST = "<!-- no-test -->"
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<info>[^`\s]*)")


@dataclass(frozen=True)
class Block:
    """A fenced code block: its file, index among the file's python blocks, first code line and text."""

    path: Path
    index: int
    line: int
    code: str
    skip: bool

    @property
    def name(self) -> str:
        return f"{self.path.relative_to(REPO).as_posix()}:{self.index}"


def python_blocks(path: Path) -> list[Block]:
    """The ```python blocks of a Markdown file, dedented, in order (other fenced blocks are passed over)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    previous = ""  # last non-blank line outside a code block
    k = 0
    while k < len(lines):
        opening = FENCE.match(lines[k])
        if opening is None:
            if lines[k].strip():
                previous = lines[k].strip()
            k += 1
            continue
        indent, fence = opening["indent"], opening["fence"]
        start = k + 1
        k = start
        while k < len(lines) and not lines[k].strip().startswith(fence):
            k += 1
        if opening["info"] == "python":
            body = [line[len(indent) :] if line.startswith(indent) else line.lstrip() for line in lines[start:k]]
            code = "\n".join(body) + "\n"
            blocks.append(Block(path, len(blocks), start + 1, code, previous == NO_TEST))
        previous = ""
        k += 1
    return blocks


def _cases() -> list:
    cases = []
    for path in DOC_FILES:
        for block in python_blocks(path):
            marks = [pytest.mark.skip(reason=f"marked {NO_TEST}")] if block.skip else []
            cases.append(pytest.param(block, id=block.name, marks=marks))
    return cases


def test_documentation_has_python_examples() -> None:
    names = {block.path.name for path in DOC_FILES for block in python_blocks(path)}
    assert {"README.md", "quickstart.md", "hands.md"} <= names


def test_block_parser_reads_markers_and_indentation(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "text\n\n```python\nx = 1\n```\n\n<!-- no-test -->\n\n```python\nraise SystemExit\n```\n\n"
        "```bash\nls\n```\n\n1. item\n\n    ```python\n    if True:\n        y = 2\n    ```\n"
    )
    blocks = python_blocks(page)
    assert [(b.line, b.skip) for b in blocks] == [(4, False), (10, True), (20, False)]
    assert blocks[2].code == "if True:\n    y = 2\n"


def test_api_reference_rewrites_rest_roles() -> None:
    spec = importlib.util.spec_from_file_location("griffe_rst", REPO / "docs" / "griffe_rst.py")
    if spec is None or spec.loader is None or importlib.util.find_spec("griffe") is None:
        pytest.skip("griffe is not installed")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text = (
        "Force :math:`f` [N], see :func:`~egws.mesh.load_object` and :class:`egws.Contact`:\n\n"
        ".. math::\n\n    s = 1 / z^*,\n\nend."
    )
    assert module.to_markdown(text) == (
        "Force \\(f\\) [N], see `load_object` and `egws.Contact`:\n\n\\[\ns = 1 / z^*,\n\\]\n\nend."
    )
    assert module.to_markdown("    .. math:: p = c\n") == "    \\[\n    p = c\n    \\]\n"


def test_readme_keeps_its_two_commands() -> None:
    readme = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    assert 'python -m pip install -e ".[test]" && egws reproduce' in readme
    assert 'python -m pip install -e ".[test]" && python -m pytest' in readme


def _synopsis() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    return text[text.index("## Command line") :].split("\n## ", 1)[0]


def test_readme_synopsis_lists_every_command_and_option() -> None:
    """Every command of the registry and every long option of each appears in the README's command-line section."""
    import argparse

    from egws.cli import COMMANDS, build_parser

    synopsis = _synopsis()
    for name in COMMANDS:
        assert f"egws {name}" in synopsis, name
        parser = build_parser([name])
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[name]
        options = {s for a in sub._actions for s in a.option_strings if s.startswith("--") and s != "--help"}
        missing = sorted(o for o in options if o not in synopsis)
        assert not missing, f"egws {name}: {missing} not in the README's synopsis"


def test_readme_synopsis_lists_every_preshape() -> None:
    from egws.hand.registry import HANDS

    synopsis = _synopsis()
    for name, spec in HANDS.items():
        hand = spec.load(spec.default_torque_limit)
        missing = [p for p in hand.preshape_names if f"`{p}`" not in synopsis]
        assert not missing, f"{name}: preshapes {missing} not in the README's synopsis"


@pytest.mark.parametrize("block", _cases())
def test_python_block_runs(block: Block, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run the block as a script from the repository root, in a namespace of its own."""
    monkeypatch.chdir(REPO)
    filename = f"{block.name} (line {block.line})"
    exec(compile(block.code, filename, "exec"), {"__name__": "__main__"})


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    """``mkdocs build --strict`` succeeds: no broken link, missing page or docstring warning."""
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed (pip install mkdocs-material 'mkdocstrings[python]')")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")]
    run = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "site" / "index.html").is_file()
