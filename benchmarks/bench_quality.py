"""Benchmark of the ray-shooting backends on the paper's 1200-facet box with a three-contact pinch, and of pruning.

First the l1 hull Q cold, as one ``egws quality`` pays it: in a fresh process (``import egws``, loading the box, the
first call, which builds the task wrench space) and on a fresh object in a warm process, beside the warm median
and the paper's 0.198 s. Then medians per backend and the ratio of the per-ray LP to the hull pass; then the hull
method with
``prune=False`` and ``prune=True`` (after the first call, which computes the cached TWS hull) on the box, and
``prune=True`` on a 5120-facet icosphere (where pruning is skipped, with a note); asserts nothing about time.
The paper's Table 1 reports 0.198 s for the measure on this box; Dex-Net's ferrari_canny_L1 takes about 200 ms
for one epsilon of a grasp like this one on this machine (figure quoted from the issue, not measured here).

Run: python benchmarks/bench_quality.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import trimesh
from _timing import fresh_process, load_line, median_ms

import egws
from egws.cli import DEMO_CONTACTS
from egws.objects import object_path

#: A fresh process: import egws, load the box, the first hull Q; prints its times [s] as JSON.
COLD = """
import json, time
start = time.perf_counter()
import egws
from egws.cli import DEMO_CONTACTS
from egws.objects import object_path
imported = time.perf_counter()
box = egws.load_object(object_path("box"))
contacts = [egws.Contact.from_dict(c) for c in json.loads(DEMO_CONTACTS.read_text())["contacts"]]
loaded = time.perf_counter()
egws.grasp_quality(box, contacts)
done = time.perf_counter()
print(json.dumps({"import": imported - start, "load": loaded - imported, "first": done - loaded}))
"""
#: The paper's Table 1 time of the measure on the box [s].
PAPER_BOX_S = 0.198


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
    parser.add_argument("--cold", type=int, default=5, help="fresh processes for the cold hull Q (default 5)")
    args = parser.parse_args()

    print(load_line())
    box = egws.load_object(object_path("box"))
    contacts = [egws.Contact.from_dict(c) for c in json.loads(DEMO_CONTACTS.read_text())["contacts"]]
    print(f"box: {box.facet_count} facets; {len(contacts)} contacts; cone edges 8")
    cold_section(contacts, args.repeats, args.cold)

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
    prune_section(box, contacts, args.repeats)


def cold_section(contacts: list[egws.Contact], repeats: int, runs: int) -> None:
    """The l1 hull Q cold (a fresh process; a fresh object in this process) against warm and the paper."""
    rows = [fresh_process(COLD) for _ in range(runs)]
    first = median_ms([row["first"] for row in rows])
    whole = median_ms([row["import"] + row["load"] + row["first"] for row in rows])
    fresh = []
    for _ in range(5):
        obj = egws.load_object(object_path("box"))  # no task wrench space cached yet
        start = time.perf_counter()
        egws.grasp_quality(obj, contacts)
        fresh.append(time.perf_counter() - start)
    box = egws.load_object(object_path("box"))
    warm, _ = median_time(lambda: egws.grasp_quality(box, contacts), repeats)
    print(f"  l1 hull Q, paper's Table 1: {1e3 * PAPER_BOX_S:.0f} ms")
    print(
        f"  l1 hull Q cold, fresh process (median of {runs}): first call {first:.2f} ms; with import egws and "
        f"loading the box {whole:.1f} ms"
    )
    print(f"  l1 hull Q cold, fresh object in this process (median of 5): {median_ms(fresh):.2f} ms")
    ratios = f"cold first call / warm {first / (1e3 * warm):.1f}x"
    ratios += f"; paper / cold first call {1e3 * PAPER_BOX_S / first:.1f}x, paper / warm {PAPER_BOX_S / warm:.0f}x"
    print(f"  l1 hull Q warm (median of {repeats}): {1e3 * warm:.2f} ms; {ratios}")


def prune_section(box: egws.ObjectModel, contacts: list[egws.Contact], repeats: int) -> None:
    """Hull Q with and without pruning; the pruned facet set is cached on the object after the first call."""
    print("prune (hull, l1, metrics on):")
    fresh = egws.load_object(object_path("box"))
    start = time.perf_counter()
    egws.grasp_quality(fresh, contacts, prune=True)
    print(f"  box first call prune=True (computes the TWS hull): {1e3 * (time.perf_counter() - start):.2f} ms")
    off, full = median_time(lambda: egws.grasp_quality(box, contacts, prune=False), repeats)
    egws.grasp_quality(box, contacts, prune=True)  # the first call fills the cache
    on, pruned = median_time(lambda: egws.grasp_quality(box, contacts, prune=True), repeats)
    kept = int(np.count_nonzero(~np.isnan(pruned.facet_forces)))
    print(f"  box {box.facet_count} facets prune=False: median {1e3 * off:.2f} ms  Q = {full.q:.6f} N")
    print(
        f"  box {box.facet_count} facets prune=True : median {1e3 * on:.2f} ms  Q = {pruned.q:.6f} N  "
        f"({kept} facets evaluated)  ratio True/False {on / off:.2f}"
    )
    radius = 0.05
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    angles = 2.0 * np.pi * np.arange(3) / 3.0
    around = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])
    tripod = [egws.Contact(radius * e, -e, 0.5, 1.0) for e in around]  # three fingers at 120 degrees
    for prune in (False, True):
        times = []
        for _ in range(5):  # a fresh object each time: no cache to lean on
            obj = egws.load_object(sphere)
            start = time.perf_counter()
            result = egws.grasp_quality(obj, tripod, prune=prune)
            times.append(time.perf_counter() - start)
        note = f"  [{result.notes[0][:58]}...]" if result.notes else ""
        print(
            f"  icosphere {obj.facet_count} facets prune={prune!s:5s} (fresh object): median "
            f"{1e3 * statistics.median(times):.2f} ms  Q = {result.q:.6f} N{note}"
        )
    print("  targets: box prune=True <= prune=False after the first call; icosphere prune=True < 50 ms")


if __name__ == "__main__":
    main()
