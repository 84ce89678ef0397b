"""Pieces every ``egws`` command shares: the command protocol, vector and pose parsing, errors.

The option groups and the settings they make are in :mod:`egws.cli.options`.

A command is a module (or a :class:`Command` object in one) with ``HELP: str``, ``add_arguments(parser)`` and
``run(args, out) -> int``. Options whose value is a list of numbers (``--approach -1,0,0``) are declared with
:func:`add_vector_option`; :func:`join_negative_values` lets their value start with a minus sign as typed.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TextIO

import numpy as np

from ..exceptions import InvalidInput


class CliError(InvalidInput):
    """A problem with the command line's input, printed as one line (exit status 2)."""


@dataclass(frozen=True)
class Command:
    """One ``egws`` command: its one-line help, how it declares its options, and what it runs.

    Attributes
    ----------
    help
        One line for ``egws --help``.
    add_arguments
        Adds the command's options to its sub-parser.
    run
        Runs the command on the parsed arguments, writing to ``out``; returns the exit status.
    """

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, TextIO], int]


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line that points to ``egws --help``.

    ``help_sections`` holds functions that return text for the end of ``--help``; they run only when the help is
    shown (listing the hands' preshapes loads the hands, which parsing a command line does not need).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self.help_sections: list[Callable[[], str]] = []

    def format_help(self) -> str:
        """The help, with the text of :attr:`help_sections` as its epilog."""
        if self.help_sections:
            self.epilog = "\n\n".join(section() for section in self.help_sections)
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        """Exit with status 2 and one line on stderr."""
        self.exit(2, f"egws: error: {message} (see 'egws --help')\n")


# --- numbers typed on the command line ------------------------------------------------------------------------

#: A value that starts like a negative number (``-1,0,0``, ``-.5``, ``-1e-3``) or is a negative axis (``-z``,
#: ``--palm-axis``), which argparse would take for an option.
_NEGATIVE = re.compile(r"^-(\.?\d|[xyz]$)")


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The long options of a parser (and of its sub-parsers) that take one value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= value_options(sub)
        elif action.option_strings and action.nargs is None:
            found.update(s for s in action.option_strings if s.startswith("--"))
    return found


def join_negative_values(argv: Sequence[str], options: set[str]) -> list[str]:
    """Write ``--option -1,0,0`` as ``--option=-1,0,0`` so that argparse reads the value as typed.

    Parameters
    ----------
    argv
        The command line, without the program name.
    options
        The options that take one value (:func:`value_options`).
    """
    out: list[str] = []
    k = 0
    while k < len(argv):
        token = argv[k]
        if token == "--":
            return out + list(argv[k:])
        if token in options and k + 1 < len(argv) and _NEGATIVE.match(argv[k + 1]):
            out.append(f"{token}={argv[k + 1]}")
            k += 2
            continue
        out.append(token)
        k += 1
    return out


def numbers(text: str, count: int, what: str) -> list[float]:
    """``count`` finite numbers from a comma-separated string such as ``"-1,0,0"``.

    Raises
    ------
    CliError
        The text is not ``count`` finite comma-separated numbers; the message names the option ``what``.
    """
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError as exn:
        raise CliError(f"{what} must be {count} comma-separated numbers, got {text!r}") from exn
    if len(values) != count or not all(np.isfinite(values)):
        raise CliError(f"{what} must be {count} finite comma-separated numbers, got {text!r}")
    return values


def add_vector_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, flag: str, help: str, default: str | None = None
) -> None:
    """An option holding three comma-separated numbers (``X,Y,Z``); parse its value with :func:`numbers`."""
    parser.add_argument(flag, default=default, metavar="X,Y,Z", help=help)


def read_pose(text: str) -> np.ndarray:
    """A (4, 4) pose from 16 comma-separated numbers (row-major) or a JSON file holding a 4x4 list.

    Text with a comma and no ``.json`` suffix is read as numbers (a pose printed in full runs to about 300
    characters, past what a file name may hold); other text must name a file.
    """
    path = Path(text)
    if path.suffix.lower() != ".json" and ("," in text or not _is_file(path)):
        if "," not in text:
            raise CliError(f"--pose must be 16 comma-separated numbers (row-major 4x4) or a JSON file, got {text!r}")
        return np.array(numbers(text, 16, "--pose")).reshape(4, 4)
    try:
        matrix = np.asarray(json.loads(path.read_text()), dtype=float)
    except FileNotFoundError as exn:
        raise CliError(f"pose file not found: {path}") from exn
    except (OSError, ValueError, TypeError) as exn:
        raise CliError(f"pose file {path} must hold a 4x4 JSON list of numbers: {exn}") from exn
    if matrix.shape != (4, 4):
        raise CliError(f"pose file {path} must hold a 4x4 matrix, got shape {matrix.shape}")
    return matrix


def _is_file(path: Path) -> bool:
    """Whether ``path`` names an existing file; False for a name the system refuses (too long, bad bytes)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def palm_placement(args: argparse.Namespace) -> dict[str, Any]:
    """Where the palm starts, from ``--pose`` or ``--approach``/``--roll``, and ``--offset``.

    Returns
    -------
    dict
        The keyword arguments of :meth:`egws.analyzer.GraspAnalyzer.grasp` after the preshape: ``pose`` (4, 4),
        or ``approach`` (3,) and ``roll`` [rad]; and ``offset`` (3,) [m] or None.
    """
    offset = None if args.offset is None else np.array(numbers(args.offset, 3, "--offset"))
    if args.pose is not None:
        if args.roll != 0.0:
            raise CliError("--roll turns the palm about --approach; it does not apply to --pose")
        return {"pose": read_pose(args.pose), "offset": offset}
    approach = np.array(numbers(args.approach, 3, "--approach"))
    return {"approach": approach, "roll": float(np.radians(args.roll)), "offset": offset}
