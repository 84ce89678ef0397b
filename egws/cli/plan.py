"""``egws plan``: sample grasps on the object, close and evaluate them over worker processes, rank them by Q."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from .common import CliError, numbers
from .options import (
    add_contact_model_options,
    add_hand_options,
    add_object_options,
    add_wrench_options,
    load_hand,
    name_list,
    object_path,
    settings_from_args,
)
from .plan_hold import (
    add_hold_plan_options,
    add_refine_export_options,
    check_refine_export,
    export_top,
    hold_force,
    hold_summary,
    plan_candidates,
    refined_table,
    with_hold,
)
from .plan_outputs import prepare_out, verify_top, view_top, write_outputs

if TYPE_CHECKING:
    from ..planning import AnalyzerSpec, GraspTable

HELP = "sample grasps on the object (guided, or over the sphere), close and evaluate them, rank them by Q"


def add_planning_options(parser: argparse.ArgumentParser) -> None:
    """Preshapes, sampling, workers and engine: what ``egws plan`` and ``egws dataset`` share."""
    group = parser.add_argument_group("planning options")
    group.add_argument("--grasp", default=None, metavar="P1,P2,...", help="preshapes (default: the hand's closing)")
    group.add_argument("--seed", type=int, default=0, help="seed of the sampling (default 0)")
    group.add_argument(
        "--standoff",
        default=None,
        metavar="LO,HI",
        help="start gap range [m] (default 1 mm; guided, more than two fingers: 3.5 to 10 %% of the hand's opening)",
    )
    group.add_argument("--max-offset", type=float, default=0.0, metavar="M", help="lateral offsets up to M [m]")
    group.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="K",
        help="worker processes (default: one per CPU; more than the CPUs are capped at their number, with a warning)",
    )
    group.add_argument("--engine", default="local", help="local (worker processes, default) or ray")
    group.add_argument("--address", default=None, help="Ray cluster address host:port (--engine ray)")
    group.add_argument("--timeout", type=float, default=10.0, metavar="S", help="seconds a Ray address has to answer")
    group.add_argument("--json", action="store_true", help="print one JSON object")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Object, hand, contacts, Q's options, sampling and output."""
    add_object_options(parser)
    add_hand_options(parser)
    add_contact_model_options(parser)
    add_wrench_options(parser, method=None)
    add_planning_options(parser)
    group = parser.add_argument_group("plan options")
    group.add_argument("--samples", type=int, default=100, metavar="N", help="candidates per preshape (default 100)")
    group.add_argument("--top", type=int, default=5, metavar="T", help="best candidates to print (default 5)")
    group.add_argument(
        "--out", default=None, metavar="DIR", help="write DIR/grasps.parquet (every candidate) and pictures of the top"
    )
    group.add_argument(
        "--verify",
        type=int,
        default=0,
        metavar="K",
        help="simulate the K best force-closure grasps in MuJoCo (egws simulate's check of the weakest push)",
    )
    group.add_argument(
        "--view", action="store_true", help="serve the top grasps in the 3-D viewer until Ctrl-C (extra: viewer)"
    )
    group.add_argument("--port", type=int, default=8080, help="viewer port (default 8080; 0: any free port)")
    group.add_argument("--host", default="127.0.0.1", help="viewer interface (default 127.0.0.1, this machine)")
    add_hold_plan_options(parser)
    add_refine_export_options(parser)


def analyzer_settings(args: argparse.Namespace) -> dict[str, Any]:
    """Hand, preshapes and analyzer settings of the command line, checked here (one-line errors).

    Returns
    -------
    dict
        ``preshapes`` (names), ``standoff`` (low, high) [m] or ``None`` (the sampler's own) and ``settings``: the
        :class:`~egws.settings.Settings` of the hand, contact and quality options.

    Raises
    ------
    CliError
        An unknown hand, a preshape the hand does not have, bad ``--workers``/``--standoff``/``--max-offset``.
    """
    hand = load_hand(args)
    names = hand.default_preshapes if args.grasp is None else name_list(args.grasp) or ()
    unknown = [p for p in names if p not in hand.preshape_names]
    if unknown or not names:
        raise CliError(f"--grasp: {hand.name} has the preshapes {', '.join(hand.preshape_names)}, got {args.grasp!r}")
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    if not np.isfinite(args.max_offset) or args.max_offset < 0:
        raise CliError(f"--max-offset must be finite and >= 0 [m], got {args.max_offset}")
    object_path(args.object)
    return {"preshapes": names, "standoff": standoff_range(args.standoff), "settings": settings_from_args(args)}


def standoff_range(text: str | None) -> tuple[float, float] | None:
    """``--standoff LO,HI`` as (LO, HI) [m], checked; ``None`` (the sampler's own range) when not given."""
    if text is None:
        return None
    lo, hi = numbers(text, 2, "--standoff")
    if lo < 0 or hi < lo:
        raise CliError(f"--standoff must be 0 <= LO <= HI [m], got {text!r}")
    return (lo, hi)


@contextmanager
def progress_bar(total: int, unit: str = "cand") -> Iterator[Callable[[int, int], None]]:
    """A tqdm bar on stderr (candidates per second); yields the ``progress(done, total)`` callback."""
    from tqdm import tqdm

    with tqdm(total=total, file=sys.stderr, unit=unit, leave=False, disable=None, smoothing=0.1) as bar:

        def update(done: int, _total: int) -> None:
            bar.update(done - bar.n)

        yield update


def run(args: argparse.Namespace, out: TextIO) -> int:
    """Sample, evaluate, rank; print the top ``--top`` (or JSON); write the table and pictures under ``--out``."""
    from ..planning import AnalyzerSpec
    from ..planning.batch import run_batch

    check_plan_options(args)
    check_refine_export(args)
    settings = analyzer_settings(args)
    directory = prepare_out(Path(args.out)) if args.out else None
    force = hold_force(args)
    spec = AnalyzerSpec.from_settings(settings["settings"], object=args.object, hold=force is not None)
    candidates = plan_candidates(args, settings, spec)
    start = time.perf_counter()
    with progress_bar(len(candidates)) as tick:
        table = run_batch(
            spec,
            candidates,
            engine=args.engine,
            workers=args.workers,
            address=args.address,
            timeout=args.timeout,
            progress=tick,
        )
    table = refined_table(args, spec, table, candidates)
    seconds = time.perf_counter() - start
    ranked = table.top(max(args.top, args.verify))
    top = ranked.top(args.top)
    files, problems = write_outputs(directory, spec, table, top) if directory else ([], [])
    if args.export:
        files += export_top(spec, top, *args.export)
    summary = {
        "object": args.object,
        "hand": args.hand,
        "preshapes": list(settings["preshapes"]),
        "settings": spec.base().to_dict(),
        "candidates": len(table),
        "force_closure": int(np.count_nonzero(table["force_closure"])),
        "failed": int(np.count_nonzero(np.isin(table["status"], ("failed", "error")))),
        "seconds": seconds,
        "candidates_per_second": len(table) / seconds,
        "sampler": args.sampler,
        "top": [with_hold(row_dict(top, k, rank=k + 1), force) for k in range(len(top))],
        "files": [str(f) for f in files],
        "warnings": [*_why_nothing_holds(spec, table), *problems],
        **hold_summary(table, force),
        "refined_rows": int(table.metadata.get("refined_rows", 0)),
    }
    if args.verify:
        summary["verified"] = verify_top(spec, ranked, args.verify)
    if args.json:
        json.dump(summary, out)
        out.write("\n")
    else:
        out.write(format_plan(summary))
    if args.view:
        view_top(spec, top, args, sys.stderr if args.json else out)
    return 0


def _why_nothing_holds(spec: AnalyzerSpec, table: GraspTable) -> list[str]:
    """Why no candidate reached force closure, when none did.

    The hand touched nothing (the palm axis it approached along), or the object's size is far from the hand's (a
    file in other units, a scale not applied).
    """
    from ..planning.evaluate import analyzer_for

    if np.any(table["force_closure"]):
        return []
    analyzer = analyzer_for(spec)
    lines = ["no candidate reached force closure"]
    if not np.any(table["n_contacts"]):
        lines.append(analyzer.hand.palm_axis_note)
    return lines + ([analyzer.size_note] if analyzer.size_note else [])


def check_plan_options(args: argparse.Namespace) -> None:
    """Counts, and the extras and port that ``--verify`` and ``--view`` need, checked before the batch runs."""
    if args.samples < 1:
        raise CliError(f"--samples must be >= 1, got {args.samples}")
    if args.top < 0 or args.verify < 0:
        raise CliError(f"--top and --verify must be >= 0, got {args.top} and {args.verify}")
    if args.verify:
        from ..simulate import require_mujoco

        require_mujoco()  # a missing extra is one line before the batch, not after it
    if args.view:
        from ..viewer.server import check_port

        check_port(args.port)  # a bad port or a missing viser before the batch, not after it


def row_dict(table: GraspTable, row: int, rank: int | None = None) -> dict[str, Any]:
    """One row as JSON-ready values (pose as a 4x4 list, joints by name, NaN as null)."""
    c = table.columns

    def number(value: Any) -> float | None:
        return float(value) if np.isfinite(value) else None

    direction = c["direction"][row]
    out: dict[str, Any] = {} if rank is None else {"rank": rank}
    out.update(
        id=str(c["candidate_id"][row]),
        preshape=str(c["preshape"][row]),
        q=number(c["q"][row]),
        force_closure=bool(c["force_closure"][row]),
        status=str(c["status"][row]),
        reason=str(c["reason"][row]) or None,
        approach=None if np.isnan(c["approach"][row]).any() else c["approach"][row].tolist(),
        roll=float(c["roll"][row]),
        standoff=float(c["standoff"][row]),
        offset=c["offset"][row].tolist(),
        pose=None if np.isnan(c["pose"][row]).any() else table.palm_pose(row).tolist(),
        joint_positions=dict(zip(table.joint_names, map(number, c["joint_positions"][row]), strict=True)),
        weakest_facet=None if c["weakest_facet"][row] < 0 else int(c["weakest_facet"][row]),
        direction=None if np.isnan(direction).any() else direction.tolist(),
        allowable_mass=number(c["allowable_mass"][row]),
        hold_capacity=number(c["hold_capacity"][row]),
        time_s=number(c["t_total"][row]),
    )
    return out


def format_plan(summary: dict[str, Any]) -> str:
    """The text report: a summary line, the ranked top rows, and each one's pose for ``egws evaluate --pose``."""
    from ..closing.poses import format_pose

    hold = "hold_force" in summary
    lines = [
        f"{summary['hand']} on {summary['object']}: {summary['candidates']} candidates "
        f"({', '.join(summary['preshapes'])}), {summary['force_closure']} force closure, {summary['failed']} failed, "
        f"{summary['seconds']:.1f} s ({summary['candidates_per_second']:.1f} candidates/s)",
        f"{'rank':>4}  {'Q [N]':>9}  {'mass [kg]':>9}  {'preshape':<11} {'approach':<24} {'roll [deg]':>10}  "
        + ("hold  " if hold else "")
        + "id",
    ]
    if hold:
        lines.insert(
            1,
            f"hold test at {summary['hold_force']:.4g} N along each axis: {summary['hold_passed']} of "
            f"{summary['candidates']} predicted to pass",
        )
    lines += [_top_line(row) for row in summary["top"]]
    lines += [
        f"pose #{row['rank']} (egws evaluate --grasp {row['preshape']} --pose): {format_pose(row['pose'])}"
        for row in summary["top"]
        if row["pose"] is not None
    ]
    lines += [_verified_line(row) for row in summary.get("verified", [])]
    lines += [f"wrote {f}" for f in summary["files"]]
    lines += [f"warning: {w}" for w in summary.get("warnings", [])]
    return "\n".join(lines) + "\n"


def _top_line(row: dict[str, Any]) -> str:
    """One ranked row of the text report (rank, Q, allowable mass, preshape, approach, roll, hold, id)."""
    approach = "-" if row["approach"] is None else "(" + ", ".join(f"{x:+.3f}" for x in row["approach"]) + ")"
    q = "failed" if row["q"] is None else f"{row['q']:.4g}"
    mass = "-" if row["allowable_mass"] is None else f"{row['allowable_mass']:.3g}"
    return (
        f"{row['rank']:>4}  {q:>9}  {mass:>9}  {row['preshape']:<11} {approach:<24} "
        f"{np.degrees(row['roll']):>10.1f}  " + (f"{row['hold']:<4}  " if "hold" in row else "") + f"{row['id']}"
    )


def _verified_line(row: dict[str, Any]) -> str:
    """One ``--verify`` row: MuJoCo's outcome of the weakest push beside the predictions."""
    predicted = ", ".join(f"{k} {v:.3g}" for k, v in row["predicted"].items() if v is not None)
    if row["status"] != "settled":
        outcome = f"{row['status']}, not simulated ({row['reason']})"
    elif row["simulated"] is None:
        outcome = "holds every force tried"
    else:
        outcome = f"breaks at {row['simulated']:.3g} N"
    return f"simulated #{row['rank']}: {row['load']} {outcome} (predicted {predicted} N)"
