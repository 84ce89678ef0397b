r"""The outputs pasted in the documentation, regenerated from the commands that print them or checked against them.

Every ```text block of README.md and docs/*.md carries a marker: an HTML comment on the last non-blank line before
the block (Markdown renders none of them).

``<!-- output -->``
    The block shows shell commands as ``$ `` lines, each followed by what it prints (stdout and stderr); every
    command is run with bash, one after the other, in one scratch folder.
``<!-- output: COMMAND -->``
    The block is what the shell command COMMAND prints (the page shows the command elsewhere, e.g. a bash block).
``<!-- output: python -->``
    The block is what the ```python block before it prints (run from the repository root, as the tests run it).
``<!-- recorded: YYYY-MM-DD: COMMAND -->``
    A dated record of a slow run (a benchmark, a MuJoCo check): not re-run. The date must be a real date, and the
    page must say it in the prose before the block ("Recorded on YYYY-MM-DD ...") so that a reader sees it.
``<!-- not-output -->``
    A diagram or a synopsis: nothing prints it.

Any output marker may end with ``| vary: REGEX``: the matches of REGEX (its first group, if it has one) change
from run to run and are compared as placeholders, like every time in ms or s and every JSON ``"time_s"``.
Commands run with this interpreter as ``python`` and ``egws`` (``python -m egws``) and this checkout first on
``PYTHONPATH``; the checkout's path in what they print is written ``...``; the scratch folder (the commands' working
directory) holds ``egws/data``, a link to the shipped data, so that ``egws/data/objects/box.obj`` resolves as from
the root of a clone.

Usage::

    python tools/docs_outputs.py --write            # rerun every output block and rewrite it
    python tools/docs_outputs.py --check            # rerun and compare; exit 1 on a stale or unmarked block
    python tools/docs_outputs.py --check docs/cli.md --list
"""

from __future__ import annotations

import argparse
import datetime
import difflib
import os
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC_FILES = (REPO / "README.md", *sorted((REPO / "docs").glob("*.md")))
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<info>[^`\s]*)")
MARKER = re.compile(r"^<!--\s*(?P<kind>output|recorded|not-output)\b\s*(?::\s*(?P<arg>.*?))?\s*-->$")
RECORDED = re.compile(r"^(?P<date>\d{4}-\d{2}-\d{2})\s*:\s*(?P<command>.+)$")
#: Times, compared as placeholders: a number followed by ms or s, the JSON key time_s, and every number on a line
#: whose label says its numbers are milliseconds (``stages [ms]  closing 63.8, ...``).
TIMES = (
    re.compile(r"\d+(?:\.\d+)?(?= ?m?s\b)"),
    re.compile(r'(?<="time_s": )[0-9.e+-]+'),
    re.compile(r"(?m)^.*\[ms[],].*$"),
)
NUMBER = re.compile(r"\d+(?:\.\d+)?")
#: A signed decimal or scientific number, as a token of the numeric comparison.
TOKEN = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")
#: Numbers printed with at least this many significant digits (a JSON float's repr) are compared to a relative
#: DIGITS_RTOL: their last digits are rounding of BLAS and solver order, not the result.
LONG_DIGITS = 12
DIGITS_RTOL = 1e-9
COMMENT = re.compile(r"<!--.*?-->", re.S)
PROMPT = "$ "
#: Longest run of one command [s] before it counts as failed.
TIMEOUT = 600.0


class DocsOutputError(Exception):
    """A block that cannot be checked: no marker, a malformed marker, or a command that failed."""


@dataclass(frozen=True)
class OutputBlock:
    """A ```text block: its file, fence lines (0-based, opening and closing), marker and text."""

    path: Path
    start: int
    end: int
    kind: str | None
    arg: str
    vary: str | None
    text: str
    python: str | None  # the code of the ```python block before it, for ``output: python``
    prose: str  # the text between the previous block and this one

    @property
    def name(self) -> str:
        """``file:line`` of the opening fence."""
        return f"{_relative(self.path)}:{self.start + 1}"


def _relative(path: Path) -> str:
    try:
        return path.resolve().relative_to(REPO).as_posix()
    except ValueError:
        return str(path)


def _marker(line: str) -> tuple[str | None, str, str | None]:
    """(kind, argument, vary regex) of a marker line; kind None when the line is no marker."""
    match = MARKER.match(line.strip())
    if match is None:
        return None, "", None
    arg, _, vary = (match["arg"] or "").partition("| vary:")
    return match["kind"], arg.strip(), vary.strip() or None


@dataclass(frozen=True)
class Fence:
    """A fenced code block of a Markdown file: its info word, fence lines (0-based), dedented body and context."""

    info: str
    start: int
    end: int
    body: str
    previous: str  # the last non-blank line before the block, outside any block (a marker, if any)
    prose: str  # the lines between the previous block and this one


def fences(lines: Sequence[str]) -> Iterator[Fence]:
    """Every fenced block of a Markdown file's lines, in order (the one walker of the docs and their tests)."""
    previous, prose = "", []
    k = 0
    while k < len(lines):
        opening = FENCE.match(lines[k])
        if opening is None:
            if lines[k].strip():
                previous = lines[k].strip()
            prose.append(lines[k])
            k += 1
            continue
        indent, fence, start = opening["indent"], opening["fence"], k
        k += 1
        while k < len(lines) and not lines[k].strip().startswith(fence):
            k += 1
        body = [line[len(indent) :] if line.startswith(indent) else line.lstrip() for line in lines[start + 1 : k]]
        yield Fence(opening["info"], start, k, "\n".join(body), previous, "\n".join(prose))
        previous, prose = "", []
        k += 1


def text_blocks(path: Path) -> list[OutputBlock]:
    """The ```text blocks of a Markdown file with their markers, in order."""
    blocks: list[OutputBlock] = []
    python = None  # the last python block
    for fence in fences(path.read_text(encoding="utf-8").splitlines()):
        if fence.info == "python":
            python = fence.body + "\n"
        elif fence.info == "text":
            kind, arg, vary = _marker(fence.previous)
            said = COMMENT.sub("", fence.prose)  # what a reader sees, not the marker
            blocks.append(OutputBlock(path, fence.start, fence.end, kind, arg, vary, fence.body, python, said))
    return blocks


@dataclass
class Runner:
    """Runs the commands of the blocks: a scratch folder, ``python`` and ``egws`` of this interpreter."""

    scratch: Path
    env: dict[str, str]

    @classmethod
    def create(cls, root: Path) -> Runner:
        """A runner whose scratch folder and shims live under ``root`` (an empty folder)."""
        scratch, shims = root / "work", root / "bin"
        (scratch / "egws").mkdir(parents=True)
        (scratch / "egws" / "data").symlink_to(REPO / "egws" / "data", target_is_directory=True)
        shims.mkdir()
        for name, command in (("python", ""), ("egws", " -m egws")):
            shim = shims / name
            shim.write_text(f'#!/bin/sh\nexec "{sys.executable}"{command} "$@"\n')
            shim.chmod(0o755)
        env = {**os.environ, "PATH": f"{shims}{os.pathsep}{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg"}
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
        env.update({"PYTHONHASHSEED": "0", "COLUMNS": "120", "NO_COLOR": "1", "PYTHONWARNINGS": "ignore"})
        return cls(scratch, env)

    def shell(self, command: str) -> str:
        """What ``command`` prints (stdout and stderr as they come), its paths made relative."""
        run = subprocess.run(
            ["bash", "-c", f"exec 2>&1\n{command}"],
            cwd=self.scratch,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
            stdin=subprocess.DEVNULL,
        )
        return self._clean(run.stdout)

    def python(self, code: str) -> str:
        """What a ```python block prints, run from the repository root."""
        run = subprocess.run(
            [sys.executable, "-c", code],
            cwd=REPO,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
            stdin=subprocess.DEVNULL,
        )
        if run.returncode != 0:
            raise DocsOutputError(f"the python block failed:\n{run.stderr.strip()}")
        return self._clean(run.stdout)

    def _clean(self, text: str) -> str:
        return clean(text, [self.scratch.resolve()])


def clean(text: str, scratch: Sequence[Path]) -> str:
    """Printed text as the page shows it.

    The checkout's path becomes ``...``, the scratch folders' ``.``; trailing blanks go.
    """
    for root, shown in (*((s, ".") for s in scratch), (REPO, "...")):
        text = text.replace(f"{root}{os.sep}", f"{shown}/").replace(str(root), shown)
    return "\n".join(line.rstrip() for line in text.rstrip("\n").splitlines())


def _commands(text: str) -> list[str]:
    return [line[len(PROMPT) :] for line in text.splitlines() if line.startswith(PROMPT)]


def fresh_text(block: OutputBlock, runner: Runner) -> str:
    """The block's text as the commands print it today."""
    if block.kind != "output":
        raise DocsOutputError(f"{block.name}: a {block.kind} block is not regenerated")
    if block.arg == "python":
        if block.python is None:
            raise DocsOutputError(f"{block.name}: 'output: python' needs a ```python block before it")
        return runner.python(block.python)
    if block.arg:
        return runner.shell(block.arg)
    commands = _commands(block.text)
    if not commands:
        raise DocsOutputError(f"{block.name}: 'output' needs '$ ' command lines in the block, or 'output: COMMAND'")
    parts = []
    for command in commands:
        printed = runner.shell(command)
        parts.append(PROMPT + command + ("\n" + printed if printed else ""))
    return "\n".join(parts)


def masked(text: str, vary: str | None) -> str:
    """The text with its run-to-run values (times, and the block's own ``vary`` matches) as placeholders."""
    text = TIMES[2].sub(lambda m: NUMBER.sub("<~>", m[0]), text)
    for pattern in (*TIMES[:2], *([re.compile(vary)] if vary else [])):
        text = pattern.sub(lambda m: "<~>" if not m.groups() else m[0].replace(m[1], "<~>"), text)
    return text


def _significant(token: str) -> int:
    mantissa = token.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mantissa)


def same(documented: str, fresh: str, vary: str | None = None) -> bool:
    """Whether the documented block says what the command prints today.

    Times and ``vary`` matches are placeholders (:func:`masked`); the text between numbers must be equal, and so
    must every number, except that two numbers both printed with at least :data:`LONG_DIGITS` significant digits
    need only agree to :data:`DIGITS_RTOL`.
    """
    a, b = masked(documented, vary), masked(fresh, vary)
    if TOKEN.split(a) != TOKEN.split(b):
        return False
    for x, y in zip(TOKEN.findall(a), TOKEN.findall(b), strict=True):
        if x == y:
            continue
        if min(_significant(x), _significant(y)) < LONG_DIGITS or abs(float(x) - float(y)) > DIGITS_RTOL * max(
            abs(float(x)), abs(float(y))
        ):
            return False
    return True


def problems_of_marker(block: OutputBlock) -> list[str]:
    """What is wrong with a block's marker itself (no command run)."""
    if block.kind is None:
        return [f"{block.name}: a ```text block without a marker (<!-- output ... -->, recorded, not-output)"]
    if block.vary is not None:
        try:
            re.compile(block.vary)
        except re.error as error:
            return [f"{block.name}: vary is not a regular expression: {error}"]
    if block.kind != "recorded":
        return []
    match = RECORDED.match(block.arg)
    if match is None:
        return [f"{block.name}: 'recorded' needs 'YYYY-MM-DD: COMMAND', got {block.arg!r}"]
    try:
        datetime.date.fromisoformat(match["date"])
    except ValueError:
        return [f"{block.name}: {match['date']!r} is not a date"]
    if match["date"] not in block.prose:
        return [f"{block.name}: the prose before the block must say the date {match['date']} of the record"]
    return []


def iter_blocks(paths: Sequence[Path]) -> Iterator[OutputBlock]:
    """The ```text blocks of every file of ``paths``."""
    for path in paths:
        yield from text_blocks(path)


def check(paths: Sequence[Path] = DOC_FILES, *, verbose: bool = False) -> list[str]:
    """Every problem of the blocks of ``paths``: unmarked blocks, bad records, outputs that differ from today's."""
    found: list[str] = []
    with tempfile.TemporaryDirectory() as root:
        runner = Runner.create(Path(root))
        for block in iter_blocks(paths):
            marker = problems_of_marker(block)
            found += marker
            if marker or block.kind != "output":
                continue
            began = time.perf_counter()
            try:
                fresh = fresh_text(block, runner)
            except (DocsOutputError, subprocess.TimeoutExpired) as error:
                found.append(f"{block.name}: {error}")
                continue
            if not same(block.text, fresh, block.vary):
                diff = difflib.unified_diff(block.text.splitlines(), fresh.splitlines(), "docs", "today", lineterm="")
                found.append(f"{block.name}: stale (rerun tools/docs_outputs.py --write)\n" + "\n".join(diff))
            if verbose:
                print(f"checked {block.name} in {time.perf_counter() - began:.1f} s", file=sys.stderr)
    return found


def write(paths: Sequence[Path] = DOC_FILES, *, verbose: bool = False) -> list[str]:
    """Rewrite every output block of ``paths`` with what its command prints today; the problems left."""
    found: list[str] = []
    with tempfile.TemporaryDirectory() as root:
        runner = Runner.create(Path(root))
        for path in paths:
            lines = path.read_text(encoding="utf-8").splitlines()
            for block in reversed(text_blocks(path)):  # from the end: earlier line numbers stay valid
                found += problems_of_marker(block)
                if block.kind != "output":
                    continue
                try:
                    fresh = fresh_text(block, runner)
                except (DocsOutputError, subprocess.TimeoutExpired) as error:
                    found.append(f"{block.name}: {error}")
                    continue
                indent = FENCE.match(lines[block.start])["indent"]  # type: ignore[index]
                lines[block.start + 1 : block.end] = [indent + line if line else line for line in fresh.splitlines()]
                if verbose:
                    print(f"wrote {block.name}", file=sys.stderr)
            path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return found


def main(argv: Sequence[str] | None = None) -> int:
    """``python tools/docs_outputs.py --write | --check | --list [FILES]``; exit 1 when a problem is left."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="rerun every output block and rewrite it")
    mode.add_argument("--check", action="store_true", help="rerun and compare; exit 1 on any problem")
    mode.add_argument("--list", action="store_true", help="list the blocks and their markers")
    parser.add_argument("files", nargs="*", type=Path, help="Markdown files (default: README.md and docs/*.md)")
    parser.add_argument("-v", "--verbose", action="store_true", help="say each block's name and time")
    args = parser.parse_args(argv)
    paths = [p.resolve() for p in args.files] or list(DOC_FILES)
    if args.list:
        for block in iter_blocks(paths):
            print(f"{block.name:28s} {block.kind or 'UNMARKED':10s} {block.arg}")
        return 0
    found = write(paths, verbose=args.verbose) if args.write else check(paths, verbose=args.verbose)
    for problem in found:
        print(problem, file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
