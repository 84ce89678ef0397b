"""Per-stage medians of every reproduced case: closing, Jacobians, force bounds, Q; asserts nothing about time.

Target (issue): a whole evaluate of the cup (closing, Jacobians, bounds, Q) under 50 ms on this machine; the paper
reports 42.692 s for the cup's measure alone.

Run: python benchmarks/bench_evaluate.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time

from egws.analyzer import GraspAnalyzer
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="repeats per case (default 30)")
    args = parser.parse_args()
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    analyzers = {}
    print(
        f"{'case':34s} {'closing':>8s} {'jacob.':>7s} {'bounds':>7s} {'Q':>7s} {'total':>8s}"
        f"  [ms, medians of {args.repeats}]"
    )
    for case in CASES:
        if case.object not in analyzers:
            analyzers[case.object] = GraspAnalyzer(hand, object_path(case.object), friction=FRICTION)
        analyzer = analyzers[case.object]
        pose = case_pose(analyzer, case)
        analyzer.evaluate(analyzer.close(case.grasp, pose))  # warm-up: compiles the force-bound LPs
        stages: dict[str, list[float]] = {"closing": [], "jacobians": [], "bounds": [], "quality": [], "total": []}
        for _ in range(args.repeats):
            start = time.perf_counter()
            grasp = analyzer.close(case.grasp, pose)
            closing = time.perf_counter() - start
            result = analyzer.evaluate(grasp)
            total = time.perf_counter() - start
            for key in ("jacobians", "bounds", "quality"):
                stages[key].append(result.timings[key])
            stages["closing"].append(closing)
            stages["total"].append(total)
        med = {k: 1e3 * statistics.median(v) for k, v in stages.items()}
        print(
            f"{case.label:34s} {med['closing']:8.2f} {med['jacobians']:7.2f} {med['bounds']:7.2f} "
            f"{med['quality']:7.2f} {med['total']:8.2f}   (paper {case.paper.time_s:.3f} s)"
        )
        if case.object == "cup":
            cup_total = med["total"]
    print(f"cup evaluate: {cup_total:.1f} ms (target < 50 ms); paper 42692 ms: {42692 / cup_total:.0f}x")


if __name__ == "__main__":
    main()
