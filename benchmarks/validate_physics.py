"""Validate egws's force models against MuJoCo on the shipped grasps (issue 8, section 3).

Runs ``egws.simulate.simulate`` on the reproduce poses of the box pinch, box spherical, cylinder spherical and cup
spherical grasps (Barrett, +-1 N*m, friction 0.5): the weakest facet of every force model, the weakest facet on each
side of the object and gravity along -z, each bisected to 1 %, with and without the coupled torques fed forward.
Prints the validation table (per force model: median of simulated / predicted, range, share within +-25 %, rank
correlation) and the feed-forward check, in Markdown, ready to paste into docs/physics.md.

Planner mode (``--planner``, issue 20): the grasps a planner keeps instead of the shipped ones. On each object (the
four shipped ones and the real-like meshes of ``benchmarks/real_like_meshes.py``: convex-decomposed blocks, a
scanned-looking noisy ellipsoid, a thin-walled can) ``--candidates`` candidates per preshape are planned
(:func:`egws.planning.sample_candidates`, seed 0), the ``--keep`` force-closure grasps of highest Q are kept, each is
refined (:func:`egws.explain.refine_pose`, ``--refine-steps`` steps) and simulated with the weakest-push loads (the
weakest facet of every force model), with the coupled torques fed forward. A grasp MuJoCo cannot build or settle is
listed with its reason and left out.

Usage: ``python benchmarks/validate_physics.py [--contacts probe|geometry] [--json out.json] [--plot out.png]``;
``--break-mm``/``--break-deg`` set the squeeze runs' break criterion, ``--ff-break-mm``/``--ff-break-deg`` and
``--ff-stiffness`` and ``--ff-friction`` (the probes' friction in the feed-forward trials: the fed statics'
``model`` or the analyzer's ``full``) the feed-forward check's (see :class:`egws.simulate.SimSettings`);
``--planner [--objects ...] [--candidates N] [--keep K] [--refine-steps S]`` the planner mode;
``--refine-example`` simulates docs/why-weak.md's ``egws refine`` example (the box pinch from its reproduce pose,
refined 0, 3 and 5 steps) and prints what MuJoCo confirms of the gain in Q.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import replace

import numpy as np
from _physics_planner import (
    PLANNER_OBJECTS,
    PLANNER_PRESHAPES,
    feed_forward_kinds,
    feed_forward_misses,
    planner_reports,
)

#: The grasps: labels of :data:`egws.reproduce.CASES`.
CASE_LABELS = (
    "T1 box pinch (stable)",
    "T2 box spherical (stable)",
    "T1 cylinder spherical (stable)",
    "T1 cup spherical (stable)",
)


def rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties)."""

    def ranks(v: np.ndarray) -> np.ndarray:
        order = np.argsort(v, kind="stable")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for value in np.unique(v):
            tie = v == value
            r[tie] = r[tie].mean()
        return r

    rx, ry = ranks(x), ranks(y)
    if np.std(rx) == 0 or np.std(ry) == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def summary(reports: list, models: dict[str, str]) -> str:
    """The validation table and the feed-forward check, in Markdown."""
    rows = [row for report in reports for row in report.loads]
    lines = [
        "| egws force model | loads | median sim/pred | range | within +-25 % | rank correlation |",
        "|---|---|---|---|---|---|",
    ]
    for model in models:
        pred = np.array([row.load.predicted[model] for row in rows])
        sim = np.array([row.simulated.force for row in rows])
        ok = np.isfinite(pred) & (pred > 0) & np.isfinite(sim)
        ratio = sim[ok] / pred[ok]
        if not ok.any():
            lines.append(f"| `{model}` | 0 | - | - | - | - |")
            continue
        within = np.mean(np.abs(ratio - 1.0) <= 0.25)
        lines.append(
            f"| `{model}` | {ok.sum()} | {np.median(ratio):.2f} | {ratio.min():.2f} to {ratio.max():.2f} | "
            f"{100 * within:.0f} % | {rank_correlation(pred[ok], sim[ok]):.2f} |"
        )
    coupled = np.array([row.load.predicted["coupled"] for row in rows])
    statics = np.array([row.statics for row in rows])
    ok = np.isfinite(coupled) & np.isfinite(statics)
    gap = float(np.max(np.abs(statics[ok] - coupled[ok]) / coupled[ok])) if ok.any() else float("nan")
    lines += ["", f"coupled statics SOCP (feed-forward torques) against egws's coupled s_f: max relative gap {gap:.1e}"]
    lines += feed_forward_table(rows)
    lines += feed_forward_kinds(rows) + feed_forward_misses(reports)
    lines += ["", *per_object(reports), "", *misses(reports)]
    return "\n".join(lines)


def feed_forward_table(rows: list) -> list[str]:
    """The feed-forward check: MuJoCo's breaking force with the fed torques (egws's statics, every contact fully
    engaged) against their own s*, against the coupled Q and against the s* of the contacts as simulated (full
    friction too)."""
    lines = []
    for name, values in (
        ("s* of the fed statics (egws's, contacts engaged)", [row.feed_forward_ratio for row in rows]),
        ("coupled Q", [row.feed_forward_q_ratio for row in rows]),
        ("s* with the full friction", [_ratio(row.feed_forward, row.simulated_statics) for row in rows]),
    ):
        ff = np.array(values)
        ff = ff[np.isfinite(ff)]
        if ff.size:
            lines.append(
                f"| {name} | {ff.size} | {np.median(ff):.3f} | {ff.min():.3f} to {ff.max():.3f} | "
                f"{100 * np.mean(np.abs(ff - 1.0) <= 0.05):.0f} % |"
            )
    if not lines:
        return []
    head = "| feed-forward (coupled torques fed to the hand) against | loads | median sim/s* | range | within +-5 % |"
    return ["", head, "|---|---|---|---|---|", *lines]


def _ratio(bisection, scale: float) -> float:  # noqa: ANN001 (a Bisection or None)
    """A bisected breaking force over ``scale`` [N] (``nan`` without either)."""
    if bisection is None or not (np.isfinite(scale) and scale > 0.0) or not np.isfinite(bisection.force):
        return float("nan")
    return float(bisection.force / scale)


def _share(values: np.ndarray, tolerance: float) -> str:
    """The share of finite ``values`` within ``tolerance`` of 1, as ``"k/n"``."""
    v = values[np.isfinite(values)]
    return f"{int(np.sum(np.abs(v - 1.0) <= tolerance))}/{v.size}"


def per_object(reports: list) -> list[str]:
    """One line per object (the first word of a report's label): coupled sim/pred and feed-forward."""
    objects: dict[str, list] = {}
    for report in reports:
        objects.setdefault(report.label.split()[0], []).append(report)
    lines = []
    for name, group in objects.items():
        rows = [row for report in group for row in report.loads]
        ratio = np.array([row.ratio["coupled"] for row in rows])
        ff = np.array([row.feed_forward_ratio for row in rows])
        ok = ratio[np.isfinite(ratio)]
        median = f"{np.median(ok):.2f}" if ok.size else "-"
        lines.append(
            f"{name}: {len(group)} grasps, {len(rows)} loads, coupled median sim/pred {median}, within +-25 % "
            f"{_share(ratio, 0.25)}, feed-forward within +-5 % {_share(ff, 0.05)}"
        )
    return lines


def miss_kind(report, row) -> str:  # noqa: ANN001
    """Why a load misses +-25 %: the feed-forward holds its statics (the squeeze-only controller), the crease
    margin or the engagement binds (the statics of the simulated contacts hold more), links egws does not count
    touch, or the contact model itself (the feed-forward misses +-5 % of the fed statics)."""
    fed = row.feed_forward_ratio
    if np.isfinite(fed) and abs(fed - 1.0) > 0.05:
        return "contact model (feed-forward off by more than 5 %)"
    if np.isfinite(row.simulated_statics) and row.simulated_statics > 1.01 * row.statics:
        return "crease margin or engagement binds"
    if report.unexpected:
        return "links egws does not count near or touching"
    if not np.isfinite(fed):
        return "other (no feed-forward run)"
    return "controller (feed-forward holds, the squeeze-only servos do not)"


def misses(reports: list) -> list[str]:
    """The loads outside +-25 % of the coupled prediction, counted by :func:`miss_kind` and side."""
    counts: dict[tuple[str, str], int] = {}
    for report in reports:
        for row in report.loads:
            ratio = row.ratio["coupled"]
            if np.isfinite(ratio) and abs(ratio - 1.0) > 0.25:
                key = (miss_kind(report, row), "below" if ratio < 1.0 else "above")
                counts[key] = counts.get(key, 0) + 1
    return [f"misses ({sum(counts.values())}):"] + [
        f"  {kind}, {side}: {n}" for (kind, side), n in sorted(counts.items(), key=lambda item: -item[1])
    ]


def shipped_reports(args: argparse.Namespace, settings, hand) -> list:  # noqa: ANN001
    """The reproduce poses of :data:`CASE_LABELS`: every model's weakest facet, each side's and gravity."""
    import egws
    from egws.objects import object_path
    from egws.reproduce import CASES, FRICTION, case_pose
    from egws.simulate import simulate

    cases = [c for c in CASES if c.label in CASE_LABELS and (not args.cases or c.object in args.cases)]
    reports = []
    for case in cases:
        analyzer = egws.GraspAnalyzer(hand, object_path(case.object), friction=FRICTION)
        grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
        report = simulate(
            analyzer,
            grasp,
            loads="weakest+faces",
            gravity=np.array([0.0, 0.0, -1.0]),
            feed_forward=not args.no_feed_forward,
            settings=settings,
            label=f"{case.object} {case.grasp}",
        )
        reports.append(report)
        print(report.table(), file=sys.stderr)
        print(file=sys.stderr)
    return reports


#: The refine example of docs/why-weak.md: refine steps whose grasps are simulated (0 is the start pose).
REFINE_EXAMPLE_STEPS = (0, 3, 5)


def refine_example(settings) -> list[str]:  # noqa: ANN001
    """docs/why-weak.md's ``egws refine`` example (box pinch, coupled): Q and MuJoCo's weakest push per step count."""
    import egws
    from egws.explain import refine_pose
    from egws.objects import object_path
    from egws.reproduce import CASES, case_pose
    from egws.simulate import simulate

    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), force_model="coupled")
    pinch = next(c for c in CASES if c.object == "box" and c.grasp == "pinch")
    pose = case_pose(analyzer, pinch)
    lines, start = [], None
    for steps in REFINE_EXAMPLE_STEPS:
        evaluation = (
            refine_pose(analyzer, "pinch", pose, steps=steps).evaluation if steps else analyzer.grasp("pinch", pose)
        )
        report = simulate(analyzer, evaluation.grasp, loads="weakest", feed_forward=True, settings=settings)
        print(report.table(), file=sys.stderr)
        weakest = min(row.force for row in report.loads)
        start = weakest if start is None else start
        cells = ", ".join(
            f"{row.force:.3f} N ({row.ratio['coupled']:.2f}, feed-forward {row.feed_forward_q_ratio:.3f})"
            for row in report.loads
        )
        lines.append(
            f"refine {steps} steps: Q {evaluation.q:.3f} N; MuJoCo breaks the weakest pushes at {cells}; "
            f"weakest {weakest:.3f} N, {100 * (weakest / start - 1):+.0f} % of the start's"
        )
    return lines


def sim_settings(args: argparse.Namespace):  # noqa: ANN201 (a SimSettings)
    """The :class:`egws.simulate.SimSettings` of the command line's options."""
    from egws.simulate import SimSettings

    settings = SimSettings(contacts=args.contacts)
    if args.squeeze_cone_fraction is not None:
        settings = replace(settings, squeeze_cone_fraction=args.squeeze_cone_fraction)
    if args.break_mm is not None:
        settings = replace(settings, break_distance=1e-3 * args.break_mm)
    if args.break_deg is not None:
        settings = replace(settings, break_angle=np.radians(args.break_deg))
    if args.ff_break_mm is not None:
        settings = replace(settings, feed_forward_break_distance=1e-3 * args.ff_break_mm)
    if args.ff_break_deg is not None:
        settings = replace(settings, feed_forward_break_angle=np.radians(args.ff_break_deg))
    if args.ff_stiffness is not None:
        settings = replace(settings, feed_forward_stiffness=args.ff_stiffness)
    if args.ff_friction is not None:
        settings = replace(settings, feed_forward_friction=args.ff_friction)
    return settings


def main(argv: list[str] | None = None) -> int:
    """Run the validation and print the tables."""
    from egws.simulate.settings import CONTACT_MODES, FEED_FORWARD_FRICTIONS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", choices=CONTACT_MODES, default="probe")
    parser.add_argument("--squeeze-cone-fraction", type=float, default=None)
    parser.add_argument("--no-feed-forward", action="store_true")
    parser.add_argument("--break-mm", type=float, default=None, help="break distance [mm] (default 2)")
    parser.add_argument("--break-deg", type=float, default=None, help="break angle [deg] (default 2)")
    parser.add_argument("--ff-break-mm", type=float, default=None, help="feed-forward break distance [mm] (0.5)")
    parser.add_argument("--ff-break-deg", type=float, default=None, help="feed-forward break angle [deg] (0.5)")
    parser.add_argument("--ff-stiffness", type=float, default=None, help="feed-forward stiffness [N*m/rad] (10)")
    parser.add_argument(
        "--ff-friction",
        choices=tuple(FEED_FORWARD_FRICTIONS),
        default=None,
        help="feed-forward probes' friction (model)",
    )
    parser.add_argument("--cases", nargs="*", default=None, help="subset of the case labels' objects, e.g. box cup")
    parser.add_argument("--planner", action="store_true", help="validate on planned, refined grasps (issue 20)")
    parser.add_argument("--objects", nargs="*", default=list(PLANNER_OBJECTS), help="planner mode's objects")
    parser.add_argument("--candidates", type=int, default=64, help="planner candidates per preshape (64)")
    parser.add_argument("--keep", type=int, default=3, help="force-closure grasps kept per object (3)")
    parser.add_argument("--refine-steps", type=int, default=3, help="refine steps per kept grasp (3)")
    parser.add_argument("--refine-example", action="store_true", help="docs/why-weak.md's refine example in MuJoCo")
    parser.add_argument("--json", default=None, help="write every load's result here")
    parser.add_argument("--plot", default=None, help="PNG of simulated against predicted forces")
    args = parser.parse_args(argv)

    import egws
    from egws.reproduce import TORQUE_LIMIT
    from egws.simulate import FORCE_MODELS, plot_reports

    warnings.simplefilter("ignore", egws.EgwsWarning)
    settings = sim_settings(args)
    if args.refine_example:
        print("\n".join(refine_example(settings)))
        return 0
    hand = egws.barrett_hand(torque_limits=TORQUE_LIMIT)
    start = time.perf_counter()
    skipped: list[str] = []
    if args.planner:
        reports, skipped = planner_reports(args, settings, hand)
    else:
        reports = shipped_reports(args, settings, hand)
    elapsed = time.perf_counter() - start
    loads = sum(len(r.loads) for r in reports)
    print(
        f"MuJoCo check, {args.contacts} contacts, squeeze cone fraction {settings.squeeze_cone_fraction}, "
        f"break at {1e3 * settings.break_distance:g} mm or {np.degrees(settings.break_angle):g} deg"
        + (
            ""
            if args.no_feed_forward
            else f" (feed-forward: {1e3 * settings.feed_forward_break_distance:g} mm or "
            f"{np.degrees(settings.feed_forward_break_angle):g} deg, stiffness {settings.feed_forward_stiffness:g} "
            f"N*m/rad, {settings.feed_forward_friction} friction)"
        )
        + f": {len(reports)} grasps ({', '.join(r.label for r in reports)}), {loads} loads, {elapsed:.0f} s"
    )
    if args.planner:
        print(
            f"planner mode: {args.candidates} candidates per preshape ({', '.join(PLANNER_PRESHAPES)}), top "
            f"{args.keep} force-closure grasps of {', '.join(args.objects)}, {args.refine_steps} refine steps"
        )
    for line in skipped:
        print(f"skipped: {line}")
    print()
    print(summary(reports, FORCE_MODELS))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump([r.to_dict() for r in reports], handle, indent=1)
    if args.plot:
        plot_reports(reports, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
