"""``egws robust``: Q of a grasp under palm-pose and friction errors, sampled, re-closed, in parallel."""

from __future__ import annotations

import argparse
import json
from typing import TextIO

from .common import CliError, numbers
from .options import add_output_options, settings_from_args
from .refine import add_start_options

HELP = "robust Q: mean, 5th percentile and force-closure probability under pose and friction errors"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The start grasp's options (:func:`~egws.cli.refine.add_start_options`), the noise, samples, seed, workers."""
    add_start_options(parser)
    group = parser.add_argument_group("robust options")
    group.add_argument("--pose-noise", default="2,2", metavar="MM,DEG", help="pose noise std [mm],[deg] (default 2,2)")
    group.add_argument("--friction-range", default=None, metavar="LO,HI", help="friction range (default --friction)")
    group.add_argument("--samples", type=int, default=32, metavar="N", help="samples (default 32)")
    group.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default 0)")
    group.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="K",
        help="worker processes (default 1; more than the CPUs are capped at their number, with a warning)",
    )
    add_output_options(parser, plot=False)


def run(args: argparse.Namespace, out: TextIO) -> int:
    """``egws robust``: print the robust metrics (or one JSON object)."""
    from ..explain.robust import robust_quality
    from ..planning.evaluate import AnalyzerSpec, analyzer_for
    from .refine import start_pose

    noise = numbers(args.pose_noise, 2, "--pose-noise")
    span = None if args.friction_range is None else numbers(args.friction_range, 2, "--friction-range")
    if args.torque_model != "joints":
        raise CliError(f"egws robust evaluates the joint-torque model only, got --torque-model {args.torque_model}")
    if args.samples < 1:
        raise CliError(f"--samples must be >= 1, got {args.samples}")
    spec = AnalyzerSpec.of(settings_from_args(args, gravity=False), args.object)
    pose = start_pose(analyzer_for(spec), args)
    result = robust_quality(
        spec,
        args.grasp,
        pose,
        pose_noise=(noise[0], noise[1]),
        friction_range=None if span is None else (span[0], span[1]),
        samples=args.samples,
        seed=args.seed,
        workers=args.workers,
    )
    if args.json:
        json.dump(result.to_dict(), out)
        out.write("\n")
        return 0
    out.write(f"  nominal Q        {result.nominal:.4f} N\n")
    out.write(f"  mean Q           {result.mean:.4f} N   ({len(result.samples)} samples, seed {result.seed})\n")
    out.write(f"  5th percentile   {result.percentile5:.4f} N\n")
    out.write(f"  P(force closure) {result.force_closure_probability:.3f}\n")
    if result.collisions:
        out.write(f"  start collisions {result.collisions} (counted as Q = 0)\n")
    return 0
