"""The coupled (physical) model's Q against the l1 hull, and at scale; asserts nothing about time.

In one run, on the reproduce grasps' contacts with their coupled joint-torque limits:

- the 1200-facet box and the cup: median time of the l1 hull Q, of the screened coupled Q (the default) and of the
  full exact solve of every facet, with their ratios, and the check that screened and full give the same Q (to
  1e-6 relative) and the same weakest facet;
- a box of about 500,000 facets (the paper's box, finer): the screened coupled Q's time, the exact solves it
  needed and the process's peak memory.

Targets (issue 8): coupled Q of the 1200-facet box within 5x of the l1 hull; 500,000 facets under 5 s and 1 GB.

Run: python benchmarks/bench_coupled.py [--repeats N] [--divisions D]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np
import trimesh

import egws
from egws.objects import BOX_SIZE, object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose


def median_ms(call, repeats: int) -> tuple[float, object]:
    call()  # warm-up (caches on the object model, first imports)
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), result


def grid_box(divisions: int) -> trimesh.Trimesh:
    """The paper's box (BOX_SIZE, centred) with each face cut into divisions x divisions squares, two facets each."""
    half = np.asarray(BOX_SIZE) / 2.0
    u = np.linspace(-1.0, 1.0, divisions + 1)
    U, V = (a.ravel() for a in np.meshgrid(u, u, indexing="ij"))
    n = divisions + 1
    i, j = np.meshgrid(np.arange(divisions), np.arange(divisions), indexing="ij")
    a, b, c, d = (i * n + j).ravel(), ((i + 1) * n + j).ravel(), ((i + 1) * n + j + 1).ravel(), (i * n + j + 1).ravel()
    quads = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    vertices, faces = [], []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        for sign in (1.0, -1.0):
            P = np.zeros((n * n, 3))
            P[:, axis] = sign * half[axis]
            P[:, others[0]], P[:, others[1]] = U * half[others[0]], V * half[others[1]]
            tri = quads if sign > 0 else quads[:, ::-1]
            if axis == 1:
                tri = tri[:, ::-1]
            faces.append(tri + sum(len(v) for v in vertices))
            vertices.append(P)
    mesh = trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=True)
    mesh.fix_normals()
    return mesh


def coupled_case(label: str):
    """The contacts and coupled limits of a reproduce case (the analyzer's evaluation)."""
    case = next(c for c in CASES if c.label.startswith(label))
    hand = egws.barrett_hand(torque_limits=TORQUE_LIMIT)
    analyzer = egws.GraspAnalyzer(hand, object_path(case.object), friction=FRICTION, force_model="coupled")
    evaluation = analyzer.evaluate(analyzer.close(case.grasp, case_pose(analyzer, case)))
    return analyzer.object, list(evaluation.contacts), evaluation.limits


def compare(label: str, repeats: int) -> None:
    obj, contacts, limits = coupled_case(label)

    def hull():
        return egws.grasp_quality(obj, contacts, method="hull", metrics=False)

    def screened():
        return egws.grasp_quality(obj, contacts, method="conic", limits=limits, metrics=False)

    def full():
        return egws.grasp_quality(obj, contacts, method="conic", limits=limits, metrics=False, all_facets=True)

    t_hull, r_hull = median_ms(hull, repeats)
    t_screened, r_screened = median_ms(screened, repeats)
    t_full, r_full = median_ms(full, max(3, repeats // 10))
    same = r_screened.weakest_facet in r_full.weakest_facets
    rel = abs(r_screened.q - r_full.q) / r_full.q
    solved = int(np.sum(~np.isnan(r_screened.facet_forces)))
    print(f"{label} ({obj.facet_count} facets, {len(contacts)} contacts):")
    print(f"  l1 hull Q (paper)       {t_hull:8.2f} ms   Q = {r_hull.q:.6f} N")
    print(
        f"  coupled Q, screened     {t_screened:8.2f} ms   Q = {r_screened.q:.6f} N  facet {r_screened.weakest_facet}"
        f"  ({solved} facets solved)   ratio to the l1 hull {t_screened / t_hull:.1f}x (target <= 5x)"
    )
    print(
        f"  coupled Q, every facet  {t_full:8.2f} ms   Q = {r_full.q:.6f} N  facet {r_full.weakest_facet}"
        f"   screened/full {t_screened / t_full:.3f}; |dQ|/Q = {rel:.1e}, same weakest facet: {same}"
    )


def at_scale(divisions: int) -> None:
    _, contacts, limits = coupled_case("T1 box pinch")
    start = time.perf_counter()
    obj = egws.load_object(grid_box(divisions))
    loaded = time.perf_counter() - start
    start = time.perf_counter()
    result = egws.grasp_quality(obj, contacts, method="conic", limits=limits, metrics=False)
    elapsed = time.perf_counter() - start
    solved = int(np.sum(~np.isnan(result.facet_forces)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    print(
        f"box of {obj.facet_count} facets (loaded in {loaded:.2f} s): coupled Q = {result.q:.6f} N at facet "
        f"{result.weakest_facet} in {elapsed:.2f} s ({solved} facets solved exactly; target < 5 s); peak memory of "
        f"the whole process {peak:.2f} GB (target < 1 GB)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="repeats per timing (default 30)")
    parser.add_argument("--divisions", type=int, default=204, help="grid per face of the large box (204: 499,392)")
    args = parser.parse_args()
    for label in ("T1 box pinch", "T1 cup spherical"):
        compare(label, args.repeats)
    at_scale(args.divisions)


if __name__ == "__main__":
    main()
