"""Closing the Barrett on finely tessellated meshes: what a 1024-facet and a 2M-facet cylinder cost; asserts nothing.

In one run, on a cylinder of radius 0.03 m and height 0.1 m (``trimesh.creation.cylinder``):

- 256 sections (1024 facets), whose caps Qhull fans from one corner (257 neighbours: coal's "Too many neighbors"
  before the hull's planar faces were cut into strips): load, the object's collision model (BVH and hull), one
  spherical closing and its Q, median of ``--repeats`` runs each;
- 512 sections subdivided ``--subdivisions`` times (5: 2,097,152 facets, 1,048,578 vertices), one run each: the
  mesh's load, the collision model with and without the flat-star thinning of the hull's input
  (:data:`egws.closing.hull.HULL_THINNING`), the closing and Q, and the process's peak memory.

Size first: 2M facets hold 2M x 3 x 3 float64 corners (144 MB) per copy of the triangles, and the object model
keeps several such arrays; expect a few GB of peak memory and about a minute on a quiet 2-core machine.

Run: python benchmarks/bench_fine_meshes.py [--repeats N] [--subdivisions S]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import trimesh

import egws
import egws.closing.hull as hull
import egws.closing.target as target
from egws.mesh import load_object


def timed(call: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Median seconds of ``repeats`` calls, and the last result."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def close_and_evaluate(analyzer: egws.GraspAnalyzer) -> float:
    """Q [N] of the spherical grasp from above."""
    grasp = analyzer.close("spherical", analyzer.palm_pose("spherical", approach=(0.0, 0.0, -1.0)))
    return float(analyzer.evaluate(grasp).q)


def run(path: Path, repeats: int, hand: egws.Hand, label: str) -> None:
    """Print the load, collision-model, closing and Q lines of one mesh file."""
    load_s, obj = timed(lambda: load_object(path), repeats)
    print(f"{label}: {obj.facet_count} facets; load {load_s:.2f} s")
    default = hull.HULL_THINNING
    for thinning in (default, None):
        if thinning is None:
            hull.HULL_THINNING = 10**12
        build_s, collision = timed(lambda: target.ObjectCollision(obj), repeats)
        corners = "no hull" if collision.hull is None else f"{collision.hull.num_points} hull corners"
        which = "without thinning" if thinning is None else f"thinning past {thinning:,} corners"
        print(f"  collision model ({which}): {build_s:.2f} s, {corners}")
    hull.HULL_THINNING = default
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        start = time.perf_counter()
        analyzer = egws.GraspAnalyzer(hand, obj, friction=0.5)
        setup_s = time.perf_counter() - start
    grasp_s, q = timed(lambda: close_and_evaluate(analyzer), repeats)
    print(f"  analyzer {setup_s:.2f} s; spherical closing + Q {grasp_s:.2f} s, Q = {q:.6g} N")


def main() -> None:
    """Build both meshes in a temporary folder and print their lines, then the peak memory."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of the 1024-facet cylinder (default 5)")
    parser.add_argument("--subdivisions", type=int, default=5, help="subdivisions of the fine one (default 5)")
    args = parser.parse_args()
    hand = egws.barrett_hand(torque_limits=1.0)
    with tempfile.TemporaryDirectory() as folder:
        coarse = Path(folder) / "cylinder256.stl"
        trimesh.creation.cylinder(radius=0.03, height=0.1, sections=256).export(coarse)
        run(coarse, args.repeats, hand, "256-section cylinder")
        fine = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=512)
        for _ in range(args.subdivisions):
            fine = fine.subdivide()
        path = Path(folder) / "cylinder_fine.ply"
        fine.export(path)
        del fine
        run(path, 1, hand, f"512-section cylinder subdivided {args.subdivisions} times")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"peak memory of the process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
