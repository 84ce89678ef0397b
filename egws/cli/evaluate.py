"""``egws evaluate`` (close a hand on an object and print the grasp's quality) and ``egws render`` (draw it)."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from .common import Command, numbers, palm_placement
from .options import add_gravity_options, add_output_options, build_analyzer, load_hand, object_path

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer, GraspQuality
    from ..explain.binding import Binding
    from ..gravity import GravityResult
    from ..hand import Hand

HELP = "close a hand on an object and evaluate the grasp"


def add_closing_options(parser: argparse.ArgumentParser) -> None:
    """A start grasp: the hand, object, contact, quality and placement options (``evaluate``, ``render``, ``view``)."""
    from .refine import add_start_options

    add_start_options(parser)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The closing options, the gravity check, ``--plot`` and ``--json``."""
    add_closing_options(parser)
    add_gravity_options(parser)
    add_output_options(parser)


@dataclass(frozen=True)
class GraspRun:
    """A grasp closed and evaluated from the command line's options."""

    hand: Hand
    analyzer: GraspAnalyzer
    object_path: Path
    evaluation: GraspQuality
    gravity: GravityResult | None


def run_grasp(args: argparse.Namespace, *, picture: bool = False, gravity: bool = False) -> GraspRun:
    """Close the hand of the command line on its object and evaluate the grasp (and gravity when asked).

    ``picture``: every facet's force is solved, for the heat map (the default solves only the weakest candidates).
    ``gravity``: the command has the gravity options (:func:`~egws.cli.options.add_gravity_options`); the gravity
    check runs when ``--mass`` or ``--gravity`` is given, or when the object file gives a mass (the default of
    ``--mass``).
    """
    hand = load_hand(args)
    path = object_path(args.object)
    analyzer = build_analyzer(args, hand)
    evaluation = analyzer.grasp(args.grasp, **palm_placement(args), all_facets=picture)
    if not gravity:
        return GraspRun(hand, analyzer, path, evaluation, None)
    mass = analyzer.object.mass if args.mass is None else args.mass
    load = None
    if mass is not None or args.gravity is not None:
        direction = None if args.gravity is None else np.array(numbers(args.gravity, 3, "--gravity"))
        load = analyzer.gravity(evaluation, mass, direction)
    return GraspRun(hand, analyzer, path, evaluation, load)


def evaluation_dict(evaluation: GraspQuality, object_path: Path, hand_joints: dict[str, float]) -> dict[str, Any]:
    """The JSON object of ``egws evaluate --json``: the quality, the grasp and its contacts, object frame."""
    out = evaluation.quality.to_dict()
    out["reason"] = evaluation.reason
    out.update(
        object_path=str(object_path),
        joint_positions=hand_joints,
        hand_pose=np.asarray(evaluation.grasp.palm_pose).tolist(),
        contacts=[
            {"link": c.link, "position": c.position.tolist(), "normal": c.normal.tolist(), "max_force": c.max_force}
            for c in evaluation.contacts
        ],
        left_out=list(evaluation.left_out),
        time_s=evaluation.timings["total"],
        timings=dict(evaluation.timings),
    )
    return out


def _render(run: GraspRun, target: str, title: str, binding: Binding | None) -> Path:
    """The grasp's picture, with the sliding contacts and binding joints of ``binding`` marked."""
    from ..plotting import render_grasp

    return render_grasp(
        run.hand,
        run.analyzer.object,
        run.evaluation,
        target,
        friction=run.analyzer.friction,
        title=title,
        binding=binding,
    )


def _title(run: GraspRun, args: argparse.Namespace, path: Path | str) -> str:
    return f"{run.hand.name} {args.grasp} grasp of {path}"


def run(args: argparse.Namespace, out: TextIO) -> int:
    """``egws evaluate``: close a hand on an object and print the quality of the grasp and what binds."""
    from ..explain.binding import weakest_binding

    grasp_run = run_grasp(args, picture=args.plot is not None, gravity=True)
    binding = weakest_binding(grasp_run.analyzer, grasp_run.evaluation)  # forces, torques, marginals at Q's facet
    if args.plot is not None:
        picture = _render(grasp_run, args.plot, _title(grasp_run, args, grasp_run.object_path.name), binding)
        if not args.json:
            out.write(f"wrote {picture}\n")
    if args.json:
        _write_json(grasp_run, binding, out)
    else:
        _write_text(grasp_run, args, binding, out)
    return 0


def _write_json(grasp_run: GraspRun, binding: Binding | None, out: TextIO) -> None:
    """``egws evaluate --json``: one JSON object per run."""
    from ..explain.binding import evaluate_entries

    evaluation, gravity, hand = grasp_run.evaluation, grasp_run.gravity, grasp_run.hand
    data = evaluation_dict(evaluation, grasp_run.object_path, dict(evaluation.grasp.joint_positions))
    data.update(palm_axis=hand.palm_axis, palm_axis_inferred=hand.palm_axis_inferred)
    if gravity is not None:
        data.update(gravity.to_dict())
    data.update(evaluate_entries(binding))
    json.dump(data, out)
    out.write("\n")


def _write_text(grasp_run: GraspRun, args: argparse.Namespace, binding: Binding | None, out: TextIO) -> None:
    """``egws evaluate``'s table: Q, the contacts and their bounds, what binds, gravity and the stage times."""
    from .tables import format_gravity, format_table, vector

    evaluation, gravity, hand = grasp_run.evaluation, grasp_run.gravity, grasp_run.hand
    coupled = evaluation.limits is not None and args.gws != "l1"  # --gws then changes epsilon and volume, not Q
    out.write(format_table(evaluation.quality, _title(grasp_run, args, grasp_run.object_path), coupled) + "\n")
    if evaluation.reason and not evaluation.force_closure:
        out.write(f"  reason          {evaluation.reason}\n")
    if not evaluation.contacts:
        out.write(f"  palm axis       {hand.palm_axis_note}\n")
    elif hand.palm_axis_inferred:
        out.write(f"  palm axis       {hand.palm_axis} of frame {hand.palm_frame!r} (inferred from the fingers)\n")
    out.write("  contacts        link                      position [m]                 max_force [N]\n")
    for c in evaluation.contacts:
        out.write(f"                  {c.link:24s}  {vector(c.position)}  {c.max_force:8.3f}\n")
    for note in evaluation.left_out:
        out.write(f"  left out        {note}\n")
    if binding is not None:
        out.write(binding.table() + "\n")
    if gravity is not None:
        out.write(format_gravity(gravity) + "\n")
    stages = ", ".join(f"{k} {1e3 * v:.1f}" for k, v in evaluation.timings.items() if k != "total")
    out.write(f"  stages [ms]     {stages}\n")


def _add_render_arguments(parser: argparse.ArgumentParser) -> None:
    add_closing_options(parser)
    parser.add_argument("--out", required=True, metavar="PNG", help="the picture to write")


def _run_render(args: argparse.Namespace, out: TextIO) -> int:
    """``egws render``: close a hand on an object and draw the grasp coloured by the facets' forces."""
    from ..explain.binding import weakest_binding

    grasp_run = run_grasp(args, picture=True)
    binding = weakest_binding(grasp_run.analyzer, grasp_run.evaluation)
    path = _render(grasp_run, args.out, _title(grasp_run, args, grasp_run.object_path.name), binding)
    out.write(f"wrote {path} (Q = {grasp_run.evaluation.q:.4g} N)\n")
    return 0


#: ``egws render``.
RENDER = Command("close a hand on an object and draw the grasp (PNG)", _add_render_arguments, _run_render)
