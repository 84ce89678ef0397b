"""``egws quality`` (a mesh and a contacts file) and ``egws demo`` (the shipped pinch on the paper's box)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TextIO

from .common import Command
from .options import add_output_options, add_wrench_options

HELP = "evaluate a grasp given as a mesh and a contacts file"


def add_quality_options(parser: argparse.ArgumentParser) -> None:
    """The options of both commands: how Q is computed and what is printed."""
    add_wrench_options(parser)
    parser.add_argument(
        "--torque-length",
        type=float,
        default=None,
        metavar="L",
        help="torque-scaling length [m] for epsilon and volume (default: Dex-Net's, from the mesh)",
    )
    parser.add_argument("--facets", action="store_true", help="also print every facet's force (JSON: facet_forces)")
    parser.add_argument(
        "--surface-tolerance",
        type=float,
        default=None,
        metavar="M",
        help="largest distance [m] of a contact from the mesh's surface (default: 1 %% of its bounding-box diagonal)",
    )
    parser.add_argument(
        "--flip-normals",
        action="store_true",
        help="reverse contact normals that point out of the object (with a warning) instead of refusing them",
    )
    add_output_options(parser)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--mesh`` and ``--contacts``, then the quality options."""
    parser.add_argument("--mesh", required=True, help="object mesh (any format trimesh reads), metres")
    parser.add_argument(
        "--contacts",
        required=True,
        help='JSON {"contacts": [{"position", "normal" (inward), "friction", "max_force" [N]}, ...]}',
    )
    add_quality_options(parser)


def evaluate_file(args: argparse.Namespace, out: TextIO, mesh: str | Path, contacts_path: str | Path) -> int:
    """Q of the contacts in ``contacts_path`` on ``mesh``, printed as a table or one JSON object."""
    from ..io import read_contacts
    from ..quality import grasp_quality
    from .tables import format_table

    contacts = read_contacts(contacts_path)
    result = grasp_quality(
        mesh,
        contacts,
        gws=args.gws,
        cone_edges=args.cone_edges,
        method=args.method,
        torque_length=args.torque_length,
        all_facets=args.facets or args.plot is not None,
        surface_tolerance=args.surface_tolerance,
        flip_normals=args.flip_normals,
    )
    if args.plot is not None:
        from ..plotting import render_quality

        picture = render_quality(
            mesh, result, contacts, args.plot, title=f"{Path(mesh).name}: {len(contacts)} contacts"
        )
        if not args.json:
            out.write(f"wrote {picture}\n")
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


def run(args: argparse.Namespace, out: TextIO) -> int:
    """``egws quality``: Q of the grasp described by a mesh file and a contacts file."""
    return evaluate_file(args, out, args.mesh, args.contacts)


def _run_demo(args: argparse.Namespace, out: TextIO) -> int:
    """``egws demo``: Q of a shipped three-finger pinch on the paper's 1200-facet box."""
    from ..io import DEMO_CONTACTS
    from ..objects import object_path

    return evaluate_file(args, out, object_path("box"), DEMO_CONTACTS)


#: ``egws demo``.
DEMO = Command("evaluate a shipped example: a three-finger pinch on a box", add_quality_options, _run_demo)
