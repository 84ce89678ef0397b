"""``egws simulate``: close a hand on an object, then check egws's predicted forces in MuJoCo (the ``sim`` extra)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from .common import CliError, add_vector_option, numbers, palm_placement
from .options import (
    add_grasp_options,
    add_hand_options,
    add_object_options,
    add_output_options,
    load_hand,
    object_path,
    settings_from_args,
)

if TYPE_CHECKING:
    from ..simulate.hold import HoldSettings

#: Options of ``--test loads`` only (argparse destinations).
LOADS_ONLY = ("loads", "gravity", "feed_forward", "feed_forward_friction", "plot")

HELP = "check a grasp's predicted forces in the MuJoCo physics engine (needs egws[sim])"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Object, grasp and hand as in ``egws evaluate``, then the loads and the simulation's contacts."""
    from ..simulate.settings import FEED_FORWARD_FRICTIONS

    add_object_options(parser)
    add_grasp_options(parser)
    add_hand_options(parser)
    group = parser.add_argument_group("simulation options")
    group.add_argument("--friction", type=float, default=0.5, help="friction coefficient (default 0.5)")
    group.add_argument(
        "--loads",
        default="weakest",
        metavar="WHICH",
        help="facets to push: weakest (each force model's weakest facet), faces (the weakest on each side), "
        "K (K facets spread over the wrench directions), none, or several joined by + (default weakest)",
    )
    add_vector_option(group, "--gravity", "also ramp gravity along this direction (object frame), e.g. 0,0,-1")
    group.add_argument(
        "--feed-forward", action="store_true", help="also bisect with the coupled joint torques fed forward"
    )
    group.add_argument(
        "--contacts",
        choices=("probe", "geometry"),
        default="probe",
        help="5 mm probe spheres at egws's contacts (default), or the URDF's link geometry",
    )
    group.add_argument(
        "--feed-forward-friction",
        choices=tuple(FEED_FORWARD_FRICTIONS),
        default="model",
        help="with --feed-forward: each probe takes its contact's friction in the statics fed (model, default), "
        "or the analyzer's friction everywhere (full)",
    )
    group.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_hold_options(parser)
    add_output_options(parser)


def add_hold_options(parser: argparse.ArgumentParser) -> None:
    """``--test hold`` and its load and thresholds (``None``: the preset's value)."""
    from ..simulate.hold import HOLD_PRESETS

    group = parser.add_argument_group("hold test options (--test hold)")
    group.add_argument(
        "--test",
        choices=("loads", "hold"),
        default="loads",
        help="loads: bisect the breaking force of each load (default); hold: push M*A along -x,+x,-y,+y,-z,+z "
        "in turn, each predicted and simulated pass/fail",
    )
    group.add_argument(
        "--preset", choices=tuple(HOLD_PRESETS), default="egws", help="hold test settings (default egws)"
    )
    group.add_argument("--mass", type=float, default=None, metavar="M", help="object mass [kg] (egws: 0.1)")
    group.add_argument("--accel", type=float, default=None, metavar="A", help="acceleration [m/s^2] (egws: 10)")
    group.add_argument(
        "--translation", type=float, default=None, metavar="D", help="pass when the object moves < D [m] (egws: 0.02)"
    )
    group.add_argument(
        "--angle", type=float, default=None, metavar="DEG", help="pass when it turns < DEG [deg] (egws: 15)"
    )


def hold_settings_of(args: argparse.Namespace) -> HoldSettings:
    """The :class:`~egws.simulate.hold.HoldSettings` of ``--preset``, ``--mass``, ``--accel``, thresholds."""
    from ..simulate.hold import hold_settings

    angle = None if args.angle is None else float(np.radians(args.angle))
    return hold_settings(args.preset, mass=args.mass, accel=args.accel, translation=args.translation, angle=angle)


def run(args: argparse.Namespace, out: TextIO) -> int:
    """``egws simulate``: the table (or ``--json``) of predicted against simulated force per load.

    Exits with :data:`~egws.simulate.report.EXIT_CODES` of the report's status: 0 when the loads were measured,
    3 when the grasp did not settle or has no squeeze (the table's first line and the JSON's ``status`` and
    ``reason`` say which).
    """
    from ..simulate import SimSettings, plot_reports, require_mujoco, simulate
    from ..simulate.loads import check_selection
    from ..simulate.report import EXIT_CODES

    require_mujoco()
    _check_test_options(args)
    hold = hold_settings_of(args) if args.test == "hold" else None  # bad numbers fail before the closing
    loads = check_selection(args.loads)
    gravity = None if args.gravity is None else np.array(numbers(args.gravity, 3, "--gravity"))
    hand = load_hand(args)
    path = object_path(args.object)
    analyzer = settings_from_args(args).analyzer(path, hand)
    grasp = analyzer.close(args.grasp, analyzer.palm_pose(args.grasp, **palm_placement(args)))
    if not grasp.contacts:
        raise CliError(f"the hand closed on nothing: {grasp.reason}")
    if hold is not None:
        return run_hold(args, out, analyzer, grasp, hold)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=None, desc="egws simulate", unit="load", file=sys.stderr, leave=False)

    def progress(done: int, total: int, label: str) -> None:
        if bar is not None:
            if bar.total != total:
                bar.reset(total=total)
            bar.set_postfix_str(label)
            bar.update(done - bar.n)

    try:
        report = simulate(
            analyzer,
            grasp,
            loads=loads,
            gravity=gravity,
            feed_forward=args.feed_forward,
            settings=SimSettings(contacts=args.contacts, feed_forward_friction=args.feed_forward_friction),
            label=f"{hand.name} {args.grasp} grasp of {path.name}",
            progress=progress,
        )
    finally:
        if bar is not None:
            bar.close()
    if args.plot is not None:
        picture = plot_reports([report], args.plot)
        if not args.json:
            out.write(f"wrote {picture}\n")
    if args.json:
        json.dump(report.to_dict(), out)
        out.write("\n")
    else:
        out.write(report.table() + "\n")
    return EXIT_CODES[report.status]


def _check_test_options(args: argparse.Namespace) -> None:
    """Refuse the options of one test given to the other (each would change nothing)."""
    hold_only = [f"--{n}" for n in ("preset", "mass", "accel", "translation", "angle") if _given(args, n)]
    loads_only = [f"--{n.replace('_', '-')}" for n in LOADS_ONLY if _given(args, n)]
    if args.test == "loads" and hold_only:
        raise CliError(f"{', '.join(hold_only)} apply to --test hold")
    if args.test == "hold" and loads_only:
        raise CliError(f"{', '.join(loads_only)} apply to --test loads (the hold test makes its own six pushes)")
    if _given(args, "feed_forward_friction") and not args.feed_forward:
        raise CliError("--feed-forward-friction applies to the --feed-forward check; add --feed-forward")


def _given(args: argparse.Namespace, name: str) -> bool:
    """Whether an option of ``egws simulate`` was given a value other than its default."""
    defaults = {"preset": "egws", "loads": "weakest", "feed_forward": False, "feed_forward_friction": "model"}
    return vars(args)[name] != defaults.get(name)


def run_hold(args: argparse.Namespace, out: TextIO, analyzer: Any, grasp: Any, settings: HoldSettings) -> int:
    """``egws simulate --test hold``: the six pushes' capacity, predicted and simulated outcome (or ``--json``)."""
    from ..simulate import SimSettings
    from ..simulate.hold import hold_test

    report = hold_test(analyzer, grasp, settings, sim_settings=SimSettings(contacts=args.contacts))
    if args.json:
        json.dump(report.to_dict(), out)
        out.write("\n")
    else:
        out.write(report.table() + "\n")
    return 0
