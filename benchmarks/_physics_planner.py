"""The planner mode of ``validate_physics.py`` (issue 20): plan, keep, refine, simulate; and the feed-forward kinds.

Kept apart from ``validate_physics.py`` so that each stays under 400 lines.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

#: The planner mode's objects: the shipped ones (by name) and the real-like meshes of ``real_like_meshes``.
PLANNER_OBJECTS = ("box", "cylinder", "cup", "arbitrary", "blocks", "scan", "can")

#: The preshapes the planner samples.
PLANNER_PRESHAPES = ("pinch", "spherical", "cylindrical")


def planner_mesh(name: str):  # noqa: ANN201 (a path or a trimesh)
    """A shipped object's path, or a real-like mesh built in memory."""
    from real_like_meshes import REAL_LIKE

    from egws.objects import object_path

    return REAL_LIKE[name]() if name in REAL_LIKE else object_path(name)


def planned_grasps(analyzer, candidates: int, keep: int) -> list[tuple[str, np.ndarray, float]]:
    """The ``keep`` force-closure grasps of highest Q among ``candidates`` per preshape: (preshape, pose, Q)."""
    from egws.planning import evaluate_candidates, sample_candidates

    table = evaluate_candidates(analyzer, sample_candidates(candidates, PLANNER_PRESHAPES, seed=0))
    top = table.top(len(table))
    rows = [r for r in range(len(top)) if top["force_closure"][r] and np.isfinite(top["q"][r])][:keep]
    return [(str(top["preshape"][r]), top.palm_pose(r), float(top["q"][r])) for r in rows]


def planner_reports(args: argparse.Namespace, settings, hand) -> tuple[list, list[str]]:  # noqa: ANN001
    """Plan, keep, refine and simulate on every object of ``args.objects``; the reports and the skipped grasps."""
    import egws
    from egws.explain import refine_pose
    from egws.reproduce import FRICTION
    from egws.simulate import SimulationError, simulate

    reports, skipped = [], []
    for name in args.objects:
        analyzer = egws.GraspAnalyzer(hand, planner_mesh(name), friction=FRICTION)
        for rank, (preshape, pose, q) in enumerate(planned_grasps(analyzer, args.candidates, args.keep)):
            refined = refine_pose(analyzer, preshape, pose, steps=args.refine_steps)
            label = f"{name} {preshape} #{rank + 1} (Q {q:.3f} -> {refined.qualities[-1]:.3f} N)"
            try:
                report = simulate(
                    analyzer,
                    refined.evaluation.grasp,
                    loads="weakest",
                    feed_forward=not args.no_feed_forward,
                    settings=settings,
                    label=label,
                )
            except SimulationError as exn:
                skipped.append(f"{label}: {exn}")
                continue
            reports.append(report)
            print(report.table(), file=sys.stderr)
            print(file=sys.stderr)
    return reports, skipped


#: The feed-forward check's tolerance: within +-5 % of the fed statics' s*.
FF_TOLERANCE = 0.05


def feed_forward_kind(row) -> str:  # noqa: ANN001 (a LoadResult)
    r"""What a feed-forward result is, read against rigid statics (:func:`egws.simulate.check.fed_schedule`).

    ``"within"`` +-5 % of the fed :math:`s^\star`; ``"slack"``: above it, but within 5 % of what the contacts of the
    feed-forward trials hold in rigid statics under the fed torques with the impedance's slack
    (``fed_schedule_slack``; with full-friction probes near a crease, the friction egws's margin withholds too);
    ``"above statics"``: beyond that too; ``"below statics"``: under 0.95 :math:`s^\star` and so is rigid statics
    of the simulated contacts under the fed torques (``fed_schedule``). Under 0.95 :math:`s^\star` where that
    rigid statics holds :math:`s^\star`, MuJoCo's own contacts at the largest load that held say why
    (``observed_limit``, :mod:`egws.simulate.observed`): ``"below: moved"`` when they hold no more than 1.05 times
    what MuJoCo held (the contacts rolled, slid or lifted off), ``"below: distribution"`` when they hold 0.95
    :math:`s^\star` or more (the same contacts and torques could hold it: MuJoCo's forces are another
    distribution), ``"below: both"`` between, ``"below"`` without them; ``"-"`` without a feed-forward run.
    """
    ratio = row.feed_forward_ratio
    if not np.isfinite(ratio):
        return "-"
    if abs(ratio - 1.0) <= FF_TOLERANCE:
        return "within"
    if ratio > 1.0:
        top = row.fed_schedule_slack / row.fed_statics
        return "slack" if np.isfinite(top) and ratio <= top * (1.0 + FF_TOLERANCE) else "above statics"
    exact = row.fed_schedule / row.fed_statics
    if not (np.isfinite(exact) and exact >= 1.0 - FF_TOLERANCE):
        return "below statics"
    observed = row.observed_limit / row.fed_statics
    if not np.isfinite(observed):
        return "below"
    if observed <= ratio * (1.0 + FF_TOLERANCE):
        return "below: moved"
    return "below: distribution" if observed >= 1.0 - FF_TOLERANCE else "below: both"


#: What each :func:`feed_forward_kind` means, for the printed counts.
FF_KINDS = {
    "within": "within +-5 % of the fed s*",
    "slack": "above, up to the rigid statics of the fed schedule with the impedance's slack",
    "above statics": "above that rigid statics too",
    "below: moved": "below 0.95 s*; MuJoCo's contacts there hold no more (rolled, slid, lifted off)",
    "below: distribution": "below 0.95 s*; MuJoCo's contacts there hold >= 0.95 s* (another force distribution)",
    "below: both": "below 0.95 s*; MuJoCo's contacts there hold part of the shortfall",
    "below": "below 0.95 s*, where rigid statics of the fed schedule holds s* (MuJoCo's contacts not read)",
    "below statics": "below 0.95 s*, and so is rigid statics of the fed schedule",
}


def feed_forward_misses(reports: list) -> list[str]:
    """One line per load outside +-5 %: the feed-forward, what MuJoCo's contacts hold there, the largest normal
    turn and the contacts lost, and its :func:`feed_forward_kind`."""
    lines = []
    for report in reports:
        for row in report.loads:
            kind = feed_forward_kind(row)
            if kind in ("-", "within"):
                continue
            lost = ", ".join(report.contacts[i][0] for i in row.observed_lost) or "none"
            lines.append(
                f"  {report.label}, {row.load.label}: feed-forward {row.feed_forward_ratio:.3f} s*, MuJoCo's contacts "
                f"hold {row.observed_limit / row.fed_statics:.3f} s* (largest turn {np.degrees(row.observed_turn):.1f}"
                f" deg, lost {lost}): {kind}"
            )
    return ["", "feed-forward misses (at the largest load held):", *lines] if lines else []


def feed_forward_kinds(rows: list) -> list[str]:
    """Counts of :func:`feed_forward_kind` over every load, apart for the loads a crease margin binds (the statics
    with the full friction above the fed s* by more than 1 %), and the share consistent with rigid statics."""
    kinds = [(feed_forward_kind(row), row.simulated_statics > 1.01 * row.fed_statics) for row in rows]
    kinds = [(kind, crease) for kind, crease in kinds if kind != "-"]
    if not kinds:
        return []
    counts = {(kind, crease): 0 for kind in FF_KINDS for crease in (True, False)}
    for key in kinds:
        counts[key] += 1
    lines = ["", "feed-forward against rigid statics (loads: margin binds / does not):"]
    lines += [f"  {meaning}: {counts[kind, True]} / {counts[kind, False]}" for kind, meaning in FF_KINDS.items()]
    consistent = sum(counts[kind, crease] for kind in ("within", "slack") for crease in (True, False))
    free = counts["within", False], sum(counts[kind, False] for kind in FF_KINDS)
    lines.append(
        f"consistent with rigid statics (within +-5 % of s*, or above it up to the fed schedule with slack): "
        f"{consistent}/{len(kinds)} ({100 * consistent / len(kinds):.0f} %); loads no margin binds within +-5 %: "
        f"{free[0]}/{free[1]}"
    )
    return lines
