"""The ``egws`` command line: a parser built from the :data:`COMMANDS` registry, one module per command.

Adding a command is one module (``HELP``, ``add_arguments(parser)``, ``run(args, out) -> int``) and one line in
:data:`COMMANDS`. Command modules import their heavy dependencies inside ``run``, so ``egws --help`` stays fast.
Bad input ends in one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import importlib
import signal
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TextIO

from ..exceptions import EgwsError, Interrupted, InvalidInput
from .common import CliError, Command, Parser, join_negative_values, value_options

__all__ = [
    "COMMANDS",
    "CliError",
    "Command",
    "build_parser",
    "load_command",
    "main",
    "read_contacts",
    "terminate_as_interrupt",
]

#: Command name -> the module that implements it (``"module:NAME"``: the :class:`Command` ``NAME`` of the module).
COMMANDS: dict[str, str] = {
    "quality": "egws.cli.quality",
    "demo": "egws.cli.quality:DEMO",
    "evaluate": "egws.cli.evaluate",
    "render": "egws.cli.evaluate:RENDER",
    "reproduce": "egws.cli.reproduce",
    "simulate": "egws.cli.simulate",
    "view": "egws.cli.view",
    "plan": "egws.cli.plan",
    "dataset": "egws.cli.dataset",
    "refine": "egws.cli.refine",
    "robust": "egws.cli.robust",
}

#: Names this package exported when it was one module, now defined elsewhere (imported on first use).
_MOVED = {
    "read_contacts": "egws.io",
    "DEMO_CONTACTS": "egws.io",
    "format_table": "egws.cli.tables",
    "format_gravity": "egws.cli.tables",
    "evaluation_dict": "egws.cli.evaluate",
    "reproduce_table": "egws.reproduce",
    "write_pictures": "egws.reproduce",
}


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def load_command(name: str) -> Command:
    """The :class:`Command` registered as ``name`` in :data:`COMMANDS`."""
    module_name, _, attribute = COMMANDS[name].partition(":")
    module = importlib.import_module(module_name)
    if attribute:
        command: Command = getattr(module, attribute)
        return command
    return Command(module.HELP, module.add_arguments, module.run)


def build_parser(commands: Sequence[str] | None = None) -> Parser:
    """The argument parser of the ``egws`` command.

    Parameters
    ----------
    commands
        The commands whose options are declared (default every command); the others are listed with their help
        but take no options, which keeps parsing one command fast.
    """
    from .. import __version__

    parser = Parser(
        prog="egws",
        description="Grasp quality from the extended grasp wrench space (Q = the largest push on the weakest facet).",
        epilog="'egws COMMAND --help' lists a command's options. Bad input ends in one line on stderr and exit "
        "status 2.\nUnits: m, N, N*m, kg; poses and directions in the object's frame.",
    )
    parser.add_argument("--version", action="version", version=f"egws {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    wanted = set(COMMANDS if commands is None else commands)
    for name in COMMANDS:
        command = load_command(name)
        sub = subparsers.add_parser(name, help=command.help, description=command.help)
        if name in wanted:
            command.add_arguments(sub)
        sub.set_defaults(run=command.run)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The command named on the command line: its first word that is not an option."""
    return next((token for token in argv if not token.startswith("-")), None)


def _warning_printer() -> Callable[..., None]:
    """A ``warnings.showwarning`` that writes each distinct warning once, as one line ``egws: warning: ...``."""
    shown: set[str] = set()

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        text = str(message)
        if text not in shown:  # the same warning raised by two stages (analyzer, then quality) is one line
            shown.add(text)
            sys.stderr.write(f"egws: warning: {text}\n")

    return show


@contextmanager
def terminate_as_interrupt(received: list[int]) -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt for the duration (so ``kill`` stops the workers as Ctrl-C does).

    ``received`` gets the signal's number. Outside the main thread (signals cannot be handled there) nothing
    changes.
    """

    def interrupt(signum: int, _frame: object) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupted(exn: KeyboardInterrupt, received: list[int]) -> int:
    """One line saying what was kept (an :class:`~egws.exceptions.Interrupted` says it), and 130 or 143."""
    sys.stderr.write(f"egws: {exn if isinstance(exn, Interrupted) else 'interrupted'}\n")
    return 128 + (received[0] if received else signal.SIGINT)


def main(argv: Sequence[str] | None = None, out: TextIO | None = None) -> int:
    """Entry point of the ``egws`` command.

    Parameters
    ----------
    argv
        The arguments, without the program name (default ``sys.argv[1:]``).
    out
        Where the command writes its result (default stdout).

    Returns
    -------
    int
        The exit status: 0 success, 2 bad input (an :class:`~egws.exceptions.InvalidInput`, one line on stderr),
        1 a computation that failed (another :class:`~egws.exceptions.EgwsError` or out of memory, one line),
        130 interrupted by Ctrl-C (143 by SIGTERM), with one line saying what was kept.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    name = _command_of(argv)
    parser = build_parser([name] if name in COMMANDS else [])
    args = parser.parse_args(join_negative_values(argv, value_options(parser)))
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    previous = warnings.showwarning
    warnings.showwarning = _warning_printer()
    received: list[int] = []
    try:
        with terminate_as_interrupt(received):
            status: int = args.run(args, out or sys.stdout)
        return status
    except KeyboardInterrupt as exn:  # the workers are stopped by then (Engine.abort); what was kept, in one line
        return _interrupted(exn, received)
    except (EgwsError, MemoryError) as exn:
        message = str(exn) if not isinstance(exn, MemoryError) else "out of memory; try a smaller problem"
        sys.stderr.write(f"egws: error: {message}\n")
        return 2 if isinstance(exn, InvalidInput) else 1  # bad input, or a computation that failed
    except BrokenPipeError as exn:
        if isinstance(exn.__context__, KeyboardInterrupt):  # a pipe to the stopped workers broke during Ctrl-C
            return _interrupted(exn.__context__, received)
        sys.stderr.close()  # the reader went away (egws ... | head): not an error of ours
        return 0
    finally:
        warnings.showwarning = previous
