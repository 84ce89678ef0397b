"""Validate egws's force models against MuJoCo on the shipped grasps (issue 8, section 3).

Runs ``egws.simulate.simulate`` on the reproduce poses of the box pinch, box spherical, cylinder spherical and cup
spherical grasps (Barrett, +-1 N*m, friction 0.5): the weakest facet of every force model, the weakest facet on each
side of the object and gravity along -z, each bisected to 1 %, with and without the coupled torques fed forward.
Prints the validation table (per force model: median of simulated / predicted, range, share within +-25 %, rank
correlation) and the feed-forward check, in Markdown, ready to paste into docs/physics.md.

Usage: ``python benchmarks/validate_physics.py [--contacts probe|geometry] [--json out.json] [--plot out.png]``;
``--break-mm``/``--break-deg`` set the squeeze runs' break criterion, ``--ff-break-mm``/``--ff-break-deg`` and
``--ff-stiffness`` the feed-forward check's (see :class:`egws.simulate.SimSettings`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import replace

import numpy as np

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
    ff = np.array([row.feed_forward_ratio for row in rows])
    ff = ff[np.isfinite(ff)]
    if ff.size:
        lines += [
            "",
            "| feed-forward (coupled torques fed to the hand) | loads | median sim/coupled | range | within +-5 % |",
            "|---|---|---|---|---|",
            f"| coupled | {ff.size} | {np.median(ff):.3f} | {ff.min():.3f} to {ff.max():.3f} | "
            f"{100 * np.mean(np.abs(ff - 1.0) <= 0.05):.0f} % |",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the validation and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", choices=("probe", "geometry"), default="probe")
    parser.add_argument("--squeeze-cone-fraction", type=float, default=None)
    parser.add_argument("--no-feed-forward", action="store_true")
    parser.add_argument("--break-mm", type=float, default=None, help="break distance [mm] (default 2)")
    parser.add_argument("--break-deg", type=float, default=None, help="break angle [deg] (default 2)")
    parser.add_argument("--ff-break-mm", type=float, default=None, help="feed-forward break distance [mm] (0.5)")
    parser.add_argument("--ff-break-deg", type=float, default=None, help="feed-forward break angle [deg] (0.5)")
    parser.add_argument("--ff-stiffness", type=float, default=None, help="feed-forward stiffness [N*m/rad] (10)")
    parser.add_argument("--cases", nargs="*", default=None, help="subset of the case labels' objects, e.g. box cup")
    parser.add_argument("--json", default=None, help="write every load's result here")
    parser.add_argument("--plot", default=None, help="PNG of simulated against predicted forces")
    args = parser.parse_args(argv)

    import egws
    from egws.objects import object_path
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose
    from egws.simulate import FORCE_MODELS, SimSettings, plot_reports, simulate

    warnings.simplefilter("ignore", egws.EgwsWarning)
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
    hand = egws.barrett_hand(torque_limits=TORQUE_LIMIT)
    cases = [c for c in CASES if c.label in CASE_LABELS and (not args.cases or c.object in args.cases)]
    reports = []
    start = time.perf_counter()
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
            "N*m/rad)"
        )
        + f": {len(reports)} grasps ({', '.join(r.label for r in reports)}), {loads} loads, {elapsed:.0f} s"
    )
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
