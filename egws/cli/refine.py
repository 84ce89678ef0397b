"""``egws refine``: a local ascent of Q over the palm pose from a start grasp, re-closing the hand at each step."""

from __future__ import annotations

import argparse
import json
from typing import Any, TextIO

import numpy as np

from .common import palm_placement
from .options import (
    add_contact_model_options,
    add_grasp_options,
    add_hand_options,
    add_object_options,
    add_output_options,
    add_wrench_options,
    build_analyzer,
)

HELP = "improve a grasp: local ascent of Q over the palm pose, re-closing at each step"


def add_start_options(parser: argparse.ArgumentParser) -> None:
    """The options of a start grasp (``egws refine`` and ``egws robust``): object, grasp, hand, contacts, Q."""
    add_object_options(parser)
    add_grasp_options(parser)
    add_hand_options(parser)
    add_contact_model_options(parser)
    add_wrench_options(parser, method=None)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The start grasp's options, ``--steps``, ``--step-mm``, ``--step-deg`` and ``--json``."""
    add_start_options(parser)
    group = parser.add_argument_group("refine options")
    group.add_argument("--steps", type=int, default=5, metavar="N", help="most steps taken (default 5)")
    group.add_argument(
        "--step-mm", type=float, default=2.0, metavar="MM", help="translation step [mm], finite and > 0 (default 2)"
    )
    group.add_argument(
        "--step-deg", type=float, default=2.0, metavar="DEG", help="rotation step [deg], finite and > 0 (default 2)"
    )
    add_output_options(parser, plot=False)


def start_pose(analyzer: Any, args: argparse.Namespace) -> np.ndarray:
    """The start palm pose of ``--pose``, or of ``--approach``/``--roll``/``--offset`` (as ``egws evaluate``)."""
    return np.asarray(analyzer.palm_pose(args.grasp, **palm_placement(args)))


def run(args: argparse.Namespace, out: TextIO) -> int:
    """``egws refine``: print Q per step, the final pose and what binds there (or one JSON object)."""
    from ..closing.poses import format_pose
    from ..explain.binding import weakest_binding
    from ..explain.refine import check_steps, refine_pose

    check_steps(args.steps, args.step_mm, args.step_deg)  # before the analyzer is built
    analyzer = build_analyzer(args)
    pose = start_pose(analyzer, args)

    def progress(step: int, q: float, move: str) -> None:
        if not args.json:
            out.write(f"  step {step:3d}   Q = {q:9.4f} N   ({move})\n")

    result = refine_pose(
        analyzer, args.grasp, pose, steps=args.steps, step_mm=args.step_mm, step_deg=args.step_deg, progress=progress
    )
    binding = weakest_binding(analyzer, result.evaluation)
    if args.json:
        data = result.to_dict()
        data["binding"] = None if binding is None else binding.to_dict()
        json.dump(data, out)
        out.write("\n")
        return 0
    final = format_pose(result.poses[-1])
    out.write(f"  Q {result.qualities[0]:.4f} N -> {result.qualities[-1]:.4f} N in {len(result.moves)} steps, ")
    out.write(f"{result.closings} closings\n  final pose      {final}\n")
    if result.blocked:
        out.write(f"  {result.blocked} trial poses inside the object (not candidates)\n")
    for reason, count in result.failure_counts().items():
        out.write(f"  {count} trials could not be evaluated: {reason}\n")
    if binding is not None:
        out.write(binding.table() + "\n")
    return 0
