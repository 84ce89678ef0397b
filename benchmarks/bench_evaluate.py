"""Per-stage medians of a whole grasp evaluation on the 1200-facet box and the cup: LP bounds against the closed form.

"old" is today's path, the paper's eq. (4) as one cvxpy LP per contact (``bounds="lp"``); "new" the closed form
``box_maximum(normal_force_gain(J, n), tau_min, tau_max)`` (``bounds="closed_form"``, the default). Both run in
the same process, interleaved, on the same grasps; the stages are those of ``GraspAnalyzer.grasp``: closing (pose
search and closing), jacobians, bounds, quality, total. It prints ratios and asserts nothing about time.

Targets (issue 7): the force-bound stage under 0.2 ms per grasp, the cup's whole evaluation new/old <= 0.70.

Run: python benchmarks/bench_evaluate.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics

from egws.analyzer import GraspAnalyzer
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT

STAGES = ("closing", "jacobians", "bounds", "quality", "total")
#: One case per object: Table 1's box pinch and cup spherical grasps.
LABELS = ("T1 box pinch (stable)", "T1 cup spherical (stable)")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="repeats per case and path (default 30)")
    args = parser.parse_args()
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    print(f"{'case':28s} {'path':4s} " + " ".join(f"{s:>9s}" for s in STAGES) + f"  [ms, medians of {args.repeats}]")
    totals: dict[tuple[str, str], float] = {}
    bounds_new: list[float] = []
    for case in (c for c in CASES if c.label in LABELS):
        paths = {
            name: GraspAnalyzer(hand, object_path(case.object), friction=FRICTION, bounds=bounds)
            for name, bounds in (("old", "lp"), ("new", "closed_form"))
        }
        kwargs = {"approach": case.approach, "roll": case.roll, "offset": case.offset}
        samples = {name: {s: [] for s in STAGES} for name in paths}
        for analyzer in paths.values():  # warm-up: compiles the force-bound LPs, prepares the preshape
            analyzer.grasp(case.grasp, **kwargs)
        for _ in range(args.repeats):
            for name, analyzer in paths.items():
                result = analyzer.grasp(case.grasp, **kwargs)
                for stage in STAGES:
                    samples[name][stage].append(result.timings[stage])
        for name in paths:
            med = {s: 1e3 * statistics.median(v) for s, v in samples[name].items()}
            totals[case.object, name] = med["total"]
            if name == "new":
                bounds_new.append(med["bounds"])
            print(f"{case.label:28s} {name:4s} " + " ".join(f"{med[s]:9.3f}" for s in STAGES))
        q_old, q_new = (paths[n].grasp(case.grasp, **kwargs).q for n in ("old", "new"))
        print(f"{'':28s} Q old {q_old:.6g} N, new {q_new:.6g} N (relative gap {abs(q_new - q_old) / q_old:.1e})")
    for obj in ("box", "cup"):
        ratio = totals[obj, "new"] / totals[obj, "old"]
        print(f"{obj}: whole evaluation new/old = {ratio:.3f}" + (" (target <= 0.70)" if obj == "cup" else ""))
    print(f"force-bound stage, closed form: {max(bounds_new):.3f} ms per grasp at most (target < 0.2 ms)")


if __name__ == "__main__":
    main()
