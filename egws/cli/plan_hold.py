"""``egws plan``'s sampling, hold-test, refinement and export options (issue 21), and what they do to a plan."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .common import CliError

if TYPE_CHECKING:
    from ..planning import AnalyzerSpec, Candidate, GraspTable


def add_hold_plan_options(parser: argparse.ArgumentParser) -> None:
    """``--sampler``, and ``--mass``/``--accel``: the predicted hold test of every candidate (a ``hold`` column)."""
    from ..planning.sampling import SAMPLERS

    group = parser.add_argument_group("sampling and hold options")
    group.add_argument(
        "--sampler",
        choices=tuple(SAMPLERS),
        default="guided",
        help="guided: approaches from the object's normals, axes and antipodal pairs, rolls across its width "
        "(default); lattice: even approaches over the sphere with random rolls",
    )
    group.add_argument(
        "--mass", type=float, default=None, metavar="M", help="hold test: object mass [kg] (default 0.1 with --accel)"
    )
    group.add_argument(
        "--accel",
        type=float,
        default=None,
        metavar="A",
        help="hold test: acceleration [m/s^2] (default 10 with --mass)",
    )


def add_refine_export_options(parser: argparse.ArgumentParser) -> None:
    """``--refine K`` (the gradient ascent on the K best rows, in the workers) and ``--export FORMAT DIR``."""
    from ..planning.export import EXPORTERS

    group = parser.add_argument_group("refine and export options")
    group.add_argument(
        "--refine", type=int, default=0, metavar="K", help="refine the K best force-closure grasps before ranking"
    )
    group.add_argument("--refine-steps", type=int, default=5, metavar="S", help="steps of each refinement (default 5)")
    group.add_argument(
        "--export",
        nargs=2,
        default=None,
        metavar=("FORMAT", "DIR"),
        help=f"write one file per kept (top) force-closure grasp in FORMAT ({', '.join(EXPORTERS)}) under DIR",
    )


def check_refine_export(args: argparse.Namespace) -> None:
    """One-line errors for ``--refine``, ``--refine-steps`` and ``--export`` before any work."""
    from ..planning.export import EXPORTERS

    if args.refine < 0 or args.refine_steps < 1:
        raise CliError(f"--refine must be >= 0 and --refine-steps >= 1, got {args.refine} and {args.refine_steps}")
    if args.export and args.export[0] not in EXPORTERS:
        raise CliError(f"--export: the formats are {', '.join(EXPORTERS)}, got {args.export[0]!r}")


def hold_force(args: argparse.Namespace) -> float | None:
    """The hold test's force M * A [N] of ``--mass``/``--accel``, or None when neither is given."""
    from ..simulate.hold import HoldSettings

    if args.mass is None and args.accel is None:
        return None
    defaults = HoldSettings()
    mass = defaults.mass if args.mass is None else args.mass
    accel = defaults.accel if args.accel is None else args.accel
    return HoldSettings(mass=mass, accel=accel).force


def plan_candidates(args: argparse.Namespace, settings: dict[str, Any], spec: AnalyzerSpec) -> tuple[Candidate, ...]:
    """The candidates of ``--samples``, ``--seed``, ``--standoff``, ``--max-offset`` and ``--sampler``."""
    from ..planning import sample_candidates
    from ..planning.evaluate import analyzer_for

    return sample_candidates(
        args.samples,
        settings["preshapes"],
        seed=args.seed,
        standoff=settings["standoff"],
        max_offset=args.max_offset,
        sampler=args.sampler,
        scene=analyzer_for(spec).scene if args.sampler == "guided" else None,
        friction=args.friction,
    )


def refined_table(
    args: argparse.Namespace, spec: AnalyzerSpec, table: GraspTable, candidates: tuple[Candidate, ...]
) -> GraspTable:
    """``--refine K``: the table with its K best force-closure rows refined in the workers (else the table)."""
    if not args.refine:
        return table
    from ..planning.refining import refine_top

    return refine_top(spec, table, candidates, args.refine, args.refine_steps, engine=args.engine, workers=args.workers)


def hold_summary(table: GraspTable, force: float | None) -> dict[str, Any]:
    """``hold_force`` [N] and ``hold_passed`` (rows whose hold capacity reaches it), or nothing without a force."""
    if force is None:
        return {}
    return {"hold_force": force, "hold_passed": int(np.count_nonzero(table["hold_capacity"] >= force))}


def with_hold(row: dict[str, Any], force: float | None) -> dict[str, Any]:
    """The row with ``hold``: ``"pass"`` when its hold capacity reaches ``force`` [N], else ``"fail"``."""
    if force is not None:
        capacity = row.get("hold_capacity")
        row["hold"] = "pass" if capacity is not None and capacity >= force else "fail"
    return row


def export_top(spec: AnalyzerSpec, top: GraspTable, name: str, directory: str) -> list[Path]:
    """``--export FORMAT DIR``: one file per top row that reached force closure, at the row's (refined) pose."""
    from ..planning.evaluate import analyzer_for
    from ..planning.export import EXPORTERS

    stem = Path(spec.object).stem
    grasps = [
        (f"{stem}-{rank:02d}-{top.candidate_id[rank - 1]}", str(top["preshape"][rank - 1]), top.palm_pose(rank - 1))
        for rank in range(1, len(top) + 1)
        if top["force_closure"][rank - 1]
    ]
    return EXPORTERS[name](analyzer_for(spec), grasps, directory)
