"""Per-stage medians of a whole grasp evaluation on the 1200-facet box and the cup: LP bounds against the closed form.

"old" is today's path: the paper's eq. (4) as one cvxpy LP per contact (``bounds="lp"``) and a closing that queries
every moving geometry at every step (``scene.lazy_distances = False``); "new" the defaults: eq. (4) in closed form
for all contacts at once (``bounds="closed_form"``) and the lazy distance queries (same grasps, bit for bit). Both
run in the same process,
interleaved, on the same grasps, through ``GraspAnalyzer.grasp(preshape, pose)`` at the case's palm pose (found once
by ``approach_pose``, as the previous benchmark did): closing, jacobians, bounds, quality, total (closing plus
evaluate). It prints medians and ratios and asserts nothing about time.

The force model is the paper's per-contact eq. (4) (``force_model="paper"``, l1 hull), whatever the default.

Targets (issue 7): the force-bound stage under 0.2 ms per grasp, the cup's whole evaluation new/old <= 0.70.

Run: python benchmarks/bench_evaluate.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from egws.analyzer import GraspAnalyzer
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT

STAGES = ("closing", "jacobians", "bounds", "quality", "total")
EVALUATE = ("jacobians", "bounds", "quality")
#: One case per object: Table 1's box pinch and cup spherical grasps.
LABELS = ("T1 box pinch (stable)", "T1 cup spherical (stable)")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="repeats per case and path (default 30)")
    args = parser.parse_args()
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    print(f"{'case':28s} {'path':4s} " + " ".join(f"{s:>9s}" for s in STAGES) + f"  [ms, medians of {args.repeats}]")
    medians: dict[tuple[str, str], dict[str, float]] = {}
    for case in (c for c in CASES if c.label in LABELS):
        paths = {
            name: GraspAnalyzer(hand, object_path(case.object), friction=FRICTION, force_model="paper", bounds=bounds)
            for name, bounds in (("old", "lp"), ("new", "closed_form"))
        }
        paths["old"].scene.lazy_distances = False
        pose = paths["new"].scene.approach_pose(case.grasp, case.approach, case.roll, case.offset)
        samples: dict[str, dict[str, list[float]]] = {name: {s: [] for s in STAGES} for name in paths}
        results = {name: analyzer.grasp(case.grasp, pose) for name, analyzer in paths.items()}  # warm-up
        for _ in range(args.repeats):
            for name, analyzer in paths.items():
                timings = analyzer.grasp(case.grasp, pose).timings
                for stage in STAGES:
                    samples[name][stage].append(timings[stage])
        for name in paths:
            med = {s: 1e3 * statistics.median(v) for s, v in samples[name].items()}
            medians[case.object, name] = med
            print(f"{case.label:28s} {name:4s} " + " ".join(f"{med[s]:9.3f}" for s in STAGES))
        old, new = results["old"], results["new"]
        assert old.grasp == new.grasp, "the lazy and the reference closing must give the same grasp"
        gap = max(abs(a.max_force - b.max_force) / a.max_force for a, b in zip(old.contacts, new.contacts, strict=True))
        print(
            f"{'':28s} Q old {old.q:.6g} N, new {new.q:.6g} N; largest relative gap of f_c,max {gap:.1e}, "
            f"{len(new.contacts)} contacts"
        )
    print()
    for obj in ("box", "cup"):
        lp, cf = medians[obj, "old"], medians[obj, "new"]
        whole = cf["total"] / lp["total"]
        evaluate = sum(cf[s] for s in EVALUATE) / sum(lp[s] for s in EVALUATE)
        closing = cf["closing"] / lp["closing"]
        target = " (target <= 0.70)" if obj == "cup" else ""
        print(f"{obj}: whole evaluation new/old = {whole:.3f}{target}; closing {closing:.3f}, evaluate {evaluate:.3f}")
    worst = float(np.max([medians[obj, "new"]["bounds"] for obj in ("box", "cup")]))
    print(f"force-bound stage, closed form: {worst:.3f} ms per grasp at most (target < 0.2 ms)")


if __name__ == "__main__":
    main()
