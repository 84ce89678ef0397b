"""Benchmark of the ray-shooting backends on the paper's 1200-facet box with a three-contact pinch.

Prints medians per backend and the ratio of the per-ray LP to the hull pass; asserts nothing about time.
The paper's Table 1 reports 0.198 s for the measure on this box; Dex-Net's ferrari_canny_L1 takes about 200 ms
for one epsilon of a grasp like this one on this machine (figure quoted from the issue, not measured here).

Run: python benchmarks/bench_quality.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import egws
from egws.cli import DEMO_CONTACTS
from egws.objects import object_path


def median_time(run, repeats: int) -> tuple[float, egws.QualityResult]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200, help="repeats of the hull backend (default 200)")
    args = parser.parse_args()

    box = egws.load_object(object_path("box"))
    contacts = [egws.Contact.from_dict(c) for c in json.loads(DEMO_CONTACTS.read_text())["contacts"]]
    print(f"box: {box.facet_count} facets; {len(contacts)} contacts; cone edges 8")

    rows = {}
    for gws, repeats in (("l1", args.repeats), ("linf", 5)):
        for method, reps in (("hull", repeats), ("conic", 5), ("lp", 3)):
            # linf lp / conic skip epsilon and volume, whose Minkowski hull is the hull backend's cost
            options = {"gws": gws, "method": method, "metrics": gws == "l1" or method == "hull"}
            egws.grasp_quality(box, contacts, **options)  # warm-up (imports, cvxpy caches)
            rows[gws, method] = median_time(lambda options=options: egws.grasp_quality(box, contacts, **options), reps)
            seconds, result = rows[gws, method]
            stages = ", ".join(f"{k} {1e3 * v:.2f}" for k, v in result.timings.items() if k != "total")
            metrics = "" if options["metrics"] else ", metrics off"
            print(
                f"  gws {gws:4s} {method:5s}: median {1e3 * seconds:9.2f} ms over {reps:3d} runs  "
                f"Q = {result.q:.6f} N  weakest facet {result.weakest_facet}  (last run: {stages} ms{metrics})"
            )
    for gws in ("l1", "linf"):
        lp, hull = rows[gws, "lp"][0], rows[gws, "hull"][0]
        print(f"  ratio lp / hull ({gws}): {lp / hull:.0f}x")
    print("  targets: hull <= 3 ms (l1), lp / hull >= 300x, conic <= 1 s; paper Table 1: 198 ms")


if __name__ == "__main__":
    main()
