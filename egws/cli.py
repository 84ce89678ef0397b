"""The ``egws`` command line: ``quality`` for a mesh and a contacts file, ``demo`` for a shipped example."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO

import numpy as np

from .backends import METHODS
from .contacts import Contact
from .exceptions import EgwsError, InvalidContact, InvalidInput
from .gws import AGGREGATIONS
from .quality import QualityResult, grasp_quality

DEMO_CONTACTS = Path(__file__).parent / "data" / "demo" / "box_pinch_contacts.json"


class CliError(Exception):
    """A problem with the command line's input, printed as one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"egws: error: {message} (see 'egws --help')\n")


def read_contacts(path: str | Path) -> list[Contact]:
    """Read a contacts file ``{"contacts": [{"position", "normal", "friction", "max_force"}, ...]}``.

    Raises
    ------
    CliError
        The file is missing or is not JSON.
    InvalidContact
        The JSON does not describe valid contacts.
    """
    file = Path(path)
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError as exn:
        raise CliError(f"contacts file not found: {file}") from exn
    except (OSError, UnicodeDecodeError) as exn:
        raise CliError(f"cannot read contacts file {file}: {exn}") from exn
    except json.JSONDecodeError as exn:
        raise CliError(f"contacts file {file} is not valid JSON: {exn.msg} at line {exn.lineno}") from exn
    if not isinstance(data, dict) or "contacts" not in data:
        what = f"an object with keys {sorted(data)}" if isinstance(data, dict) else type(data).__name__
        raise InvalidContact(f'{file}: expected an object {{"contacts": [...]}}, got {what}')
    if not isinstance(data["contacts"], list):
        raise InvalidContact(
            f'{file}: expected an object {{"contacts": [...]}} whose "contacts" is a list, '
            f"got {type(data['contacts']).__name__}"
        )
    contacts = []
    for k, item in enumerate(data["contacts"]):
        try:
            contacts.append(Contact.from_dict(item))
        except InvalidContact as exn:
            raise InvalidContact(f"{file}: contact {k}: {exn}") from exn
    return contacts


def _vector(values: Any, digits: int = 4) -> str:
    if values is None:
        return "-"
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def format_table(result: QualityResult, title: str = "") -> str:
    """A short human-readable summary of a quality result."""
    lines = [title] if title else []
    status = "force closure" if result.force_closure else f"Q = 0: {result.reason}"
    lines.append(f"  Q               {result.q:.6g} N   ({status})")
    if result.weakest_facet is not None:
        ties = len(result.weakest_facets)
        tied = f" (tied with {ties - 1} more)" if ties > 1 else ""
        lines.append(f"  weakest facet   {result.weakest_facet}{tied} at {_vector(result.weakest_point)} m")
        direction = result.direction if result.direction is not None else np.zeros(6)
        names = ("X", "Y", "Z", "Rx", "Ry", "Rz")
        lines.append("  direction       " + "  ".join(f"{n} {v:+.4f}" for n, v in zip(names, direction, strict=True)))
    lines.append(
        f"  epsilon         {result.epsilon:.6g} N   volume {result.volume:.6g}   "
        f"torque length {result.torque_length:.4g} m"
    )
    skipped = f", {len(result.skipped_facets)} zero-area skipped" if result.skipped_facets else ""
    lines.append(
        f"  {result.facet_count} facets{skipped}; method {result.method}, gws {result.gws}, "
        f"{result.cone_edges} cone edges; {1e3 * result.timings.get('total', float('nan')):.2f} ms"
    )
    return "\n".join(lines)


def _add_quality_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gws", choices=AGGREGATIONS, default="l1", help="aggregation of the contacts (default l1)")
    parser.add_argument("--cone-edges", type=int, default=8, metavar="M", help="friction pyramid edges (default 8)")
    parser.add_argument("--method", choices=METHODS, default="hull", help="ray-shooting backend (default hull)")
    parser.add_argument(
        "--torque-length",
        type=float,
        default=None,
        metavar="L",
        help="torque-scaling length [m] for epsilon and volume (default: Dex-Net's, from the mesh)",
    )
    parser.add_argument("--facets", action="store_true", help="also print every facet's force (JSON: facet_forces)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _run_quality(args: argparse.Namespace, out: TextIO, mesh: str | Path, contacts_path: str | Path) -> int:
    contacts = read_contacts(contacts_path)
    result = grasp_quality(
        mesh,
        contacts,
        gws=args.gws,
        cone_edges=args.cone_edges,
        method=args.method,
        torque_length=args.torque_length,
    )
    if args.json:
        json.dump(result.to_dict(facets=args.facets), out)
        out.write("\n")
        return 0
    out.write(format_table(result, f"{mesh} with {len(contacts)} contacts ({contacts_path})") + "\n")
    if args.facets:
        out.write("  facet  force [N]\n")
        for k, value in enumerate(result.facet_forces):
            out.write(f"  {k:5d}  {value:.6g}\n")
    return 0


def cmd_quality(args: argparse.Namespace, out: TextIO) -> int:
    """``egws quality``: Q of the grasp described by a mesh file and a contacts file."""
    return _run_quality(args, out, args.mesh, args.contacts)


def cmd_demo(args: argparse.Namespace, out: TextIO) -> int:
    """``egws demo``: Q of a shipped three-finger pinch on the paper's 1200-facet box."""
    from .objects import object_path

    return _run_quality(args, out, object_path("box"), DEMO_CONTACTS)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``egws`` command."""
    parser = _Parser(
        prog="egws",
        description="Grasp quality from the extended grasp wrench space (Q = the largest push on the weakest facet).",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    quality = commands.add_parser("quality", help="evaluate a grasp given as a mesh and a contacts file")
    quality.add_argument("--mesh", required=True, help="object mesh (any format trimesh reads), metres")
    quality.add_argument(
        "--contacts",
        required=True,
        help='JSON {"contacts": [{"position", "normal" (inward), "friction", "max_force" [N]}, ...]}',
    )
    _add_quality_options(quality)
    quality.set_defaults(handler=cmd_quality)
    demo = commands.add_parser("demo", help="evaluate a shipped example: a three-finger pinch on a box")
    _add_quality_options(demo)
    demo.set_defaults(handler=cmd_demo)
    return parser


def _show_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
    sys.stderr.write(f"egws: warning: {message}\n")


def main(argv: Sequence[str] | None = None, out: TextIO | None = None) -> int:
    """Entry point of the ``egws`` command; returns the exit status (0 success, 2 bad input, 1 failure)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    handler: Callable[[argparse.Namespace, TextIO], int] = args.handler
    previous = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return handler(args, out or sys.stdout)
    except (CliError, EgwsError) as exn:
        sys.stderr.write(f"egws: error: {exn}\n")
        return 2 if isinstance(exn, CliError | InvalidInput) else 1
    finally:
        warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
