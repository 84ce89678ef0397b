"""The documentation runs: every ```python block of README.md and docs/*.md (and prints what the page shows), every
pasted output is today's (tools/docs_outputs.py) or a dated record, the API reference lists every package, and a
strict mkdocs build that needs no network."""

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


def _load_docs_outputs():
    spec = importlib.util.spec_from_file_location("docs_outputs", REPO / "tools" / "docs_outputs.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


docs_outputs = _load_docs_outputs()
#: The ```text blocks that show what a python block prints, by (file, code): checked where the block runs.
PYTHON_OUTPUTS = {
    (b.path, b.python): b for b in docs_outputs.iter_blocks(DOC_FILES) if b.kind == "output" and b.arg == "python"
}
#: An HTML comment on the last non-blank line before a fence marks the block as not runnable.
NO_TEST = "<!-- no-test -->"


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
    blocks: list[Block] = []
    for fence in docs_outputs.fences(path.read_text(encoding="utf-8").splitlines()):
        if fence.info == "python":
            blocks.append(Block(path, len(blocks), fence.start + 2, fence.body + "\n", fence.previous == NO_TEST))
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
def test_python_block_runs(block: Block, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """Run the block as a script from the repository root, in a namespace of its own; when the page shows what it
    prints (a ```text block marked ``<!-- output: python -->`` after it), it prints that today."""
    monkeypatch.chdir(REPO)
    filename = f"{block.name} (line {block.line})"
    exec(compile(block.code, filename, "exec"), {"__name__": "__main__"})
    shown = PYTHON_OUTPUTS.get((block.path, block.code))
    if shown is not None:
        printed = docs_outputs.clean(capsys.readouterr().out, [])
        assert docs_outputs.same(shown.text, printed, shown.vary), (
            f"{shown.name} is stale: rerun python tools/docs_outputs.py --write\n{printed}"
        )


def test_every_pasted_block_is_marked_and_records_are_dated() -> None:
    """Every ```text block says what it is: an output checked here, a dated record, or not an output."""
    problems = [p for b in docs_outputs.iter_blocks(DOC_FILES) for p in docs_outputs.problems_of_marker(b)]
    assert not problems, "\n".join(problems)
    kinds = [b.kind for b in docs_outputs.iter_blocks(DOC_FILES)]
    assert kinds.count("output") >= 15 and kinds.count("recorded") >= 4


@pytest.fixture(scope="module")
def runner(tmp_path_factory: pytest.TempPathFactory):
    return docs_outputs.Runner.create(tmp_path_factory.mktemp("docs_outputs"))


def _shell_outputs() -> list:
    blocks = [b for b in docs_outputs.iter_blocks(DOC_FILES) if b.kind == "output" and b.arg != "python"]
    return [pytest.param(b, id=b.name) for b in blocks]


@pytest.mark.parametrize("block", _shell_outputs())
def test_pasted_output_is_what_the_command_prints(block, runner) -> None:
    """The commands of the block (``$`` lines, or the marker's command) print what the page shows, times aside."""
    fresh = docs_outputs.fresh_text(block, runner)
    assert docs_outputs.same(block.text, fresh, block.vary), (
        f"{block.name} is stale: rerun python tools/docs_outputs.py --write\n{fresh}"
    )


def test_docs_outputs_finds_stale_unmarked_and_undated_blocks(tmp_path: Path) -> None:
    """The generator on a page of its own: it rewrites an output, then finds the page fresh; it reports a block
    without a marker, a record without a date in its prose, a bad date, and a stale number (not a stale time)."""
    page = tmp_path / "page.md"
    fence = "```"
    page.write_text(
        f"<!-- output -->\n\n{fence}text\n$ echo 2.5 N; echo took 3 ms\nold\n{fence}\n\n"
        f"```python\nprint(1 + 1)\n```\n\n<!-- output: python -->\n{fence}text\n3\n{fence}\n\n"
        f"{fence}text\nunmarked\n{fence}\n\nRun on 2026-12-01:\n\n<!-- recorded: 2026-12-01: sleep 99 -->\n\n"
        f"{fence}text\nslow\n{fence}\n\n<!-- recorded: 2026-12-02: sleep 99 -->\n{fence}text\nx\n{fence}\n\n"
        f"On 2026-02-30:\n<!-- recorded: 2026-02-30: sleep 99 -->\n{fence}text\nx\n{fence}\n"
    )
    found = docs_outputs.check([page])
    assert [problem.split(":")[1] for problem in found] == ["3", "13", "17", "30", "36"]
    assert "stale" in found[0] and "stale" in found[1] and "without a marker" in found[2]
    assert "must say the date 2026-12-02" in found[3] and "'2026-02-30' is not a date" in found[4]
    assert len(docs_outputs.write([page])) == 3  # the two outputs rewritten; the three marker problems stay
    text = page.read_text()
    assert "$ echo 2.5 N; echo took 3 ms\n2.5 N\ntook 3 ms\n" in text
    assert "<!-- output: python -->\n```text\n2\n" in text
    assert len(docs_outputs.check([page])) == 3
    page.write_text(text.replace("took 3 ms\n", "took 41.5 ms\n"))
    assert len(docs_outputs.check([page])) == 3  # a time is no stale number
    page.write_text(text.replace("2.5 N\n", "2.6 N\n"))
    assert len(docs_outputs.check([page])) == 4


def test_numbers_compare_exactly_unless_printed_long() -> None:
    same = docs_outputs.same
    assert same("Q 0.5542956918341254 N", "Q 0.5542956918339998 N")  # 16 digits: rounding of the solver
    assert same("Q 0.554295691834 N", "Q 0.554295691934 N")  # 12 digits, 1.8e-10 apart: within 1e-9
    assert not same("Q 0.554295691834 N", "Q 0.554295701834 N")  # 12 digits, 1.8e-8 apart
    assert not same("Q 0.5542957 N", "Q 0.5542956 N")  # 7 digits: compared as printed
    assert not same("Q 2.391 N", "Q 2.392 N") and not same("Q 2.391 N", "Q 2.391 N extra")
    assert same("stages [ms]  closing 3.1, quality 4", "stages [ms]  closing 300.2, quality 12")
    assert same("ours 0.345 1200 0.0819 x", "ours 0.345 1200 0.4280 x", r"ours +\S+ +\d+ +(\d+\.\d+)")
    assert not same("ours 0.345 1200 0.0819 x", "ours 0.346 1200 0.4280 x", r"ours +\S+ +\d+ +(\d+\.\d+)")


def test_api_reference_lists_every_package() -> None:
    """docs/api.md documents every package of egws and every module of egws.hand (mkdocstrings ``:::`` lines)."""
    listed = set(re.findall(r"^::: (\S+)$", (REPO / "docs" / "api.md").read_text(encoding="utf-8"), re.M))
    packages = {f"egws.{p.parent.name}" for p in (REPO / "egws").glob("*/__init__.py")}
    hand = {f"egws.hand.{p.stem}" for p in (REPO / "egws" / "hand").glob("*.py") if not p.stem.startswith("_")}
    documented = listed | {name.rsplit(".", 1)[0] for name in listed}  # a package through its modules
    missing = sorted((packages | hand) - documented - {"egws.hand.__init__"})
    assert not missing, f"not in docs/api.md: {missing}"


def test_site_loads_no_script_from_the_network() -> None:
    """MathJax is served with the site: every extra script is a file under docs/, none a URL."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)
    config = yaml.load((REPO / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)
    scripts = config["extra_javascript"]
    assert scripts and not [s for s in scripts if "://" in s or s.startswith("//")]
    assert all((REPO / "docs" / s).is_file() for s in scripts)
    assert any("mathjax" in s and (REPO / "docs" / s).stat().st_size > 1_000_000 for s in scripts)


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
