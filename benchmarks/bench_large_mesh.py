"""A 200k-facet scan-like object through every stage: load, evaluate, simulate, picture, plan (against 2k facets).

The object is a generated blob: a UV sphere of about 200,000 facets on the semi-axes of the paper's arbitrary
object (0.067, 0.053, 0.043 m), deformed by a smooth egg-like factor and by 0.2 mm of seeded radial noise, as a
scan would be; the 2k-facet blob is the same shape at a coarser grid. Both are written as OBJ files into a temporary
folder. Each stage is timed in this process (medians of ``--repeats``) except ``egws simulate``, run as a
subprocess under ``/usr/bin/time -v`` for its peak resident memory and wall time, and the plans.

The plans' CPU per candidate: a child ``egws plan --workers 1`` runs at two sample counts (``--samples A,B``,
default 5 and 45); its CPU time (user + system, of the whole plan) at B minus that at A, divided by B - A, is the
CPU of one more sample, and the fixed costs (imports, loading, building the scene) cancel. A sample is one candidate
of each of the hand's preshapes (four for the Barrett), the same candidates on both meshes, so the ratio is that of
the CPU per candidate. The counts are far apart because the small mesh's fixed costs (about 2 CPU s) are larger
than ten of its samples and moved by up to half a second between identical runs on the shared machine (load 5 to
6): at 5 -> 15 that moved its figure by tens of percent. The rounds are paired: each round runs the four plans
back to back (large A, small A, large B, small B), so a change of the machine's load falls on both meshes alike;
the ratio printed is that of the medians over the rounds, and each round's own ratio is listed beside it, with the
load average before and after.

``egws simulate`` runs on the large blob and on a 50k-facet one: up to 60,000 facets it solves every facet's exact
cone force (its loads may sit on any facet); above, only the forces its load selection reads
(:mod:`egws.simulate.facet_forces`).

The machine may be shared: beside each in-process wall time, the process's CPU time (user + system) of the same
stage is printed, which other processes' load changes far less.

Targets (issue 19): load < 3 s, one evaluate < 1.5 s, simulate < 2 GB peak and < 2 min, picture < 10 s, plan CPU
per candidate within 3x of the 2k-facet mesh. It prints the numbers and asserts nothing about time.

Run: python benchmarks/bench_large_mesh.py [--facets N] [--repeats R] [--samples A,B] [--no-simulate] [--only plan]
[--plan-repeats K]

``--only plan`` writes the two blobs and measures the plans only (the other stages are skipped); ``--plan-repeats K``
runs K paired rounds (default 3) and prints the medians and each round's ratio.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from egws import GraspAnalyzer, load_object
from egws.hand import barrett_hand
from egws.objects import ARBITRARY_SEMI_AXES, obj_text
from egws.plotting import render_grasp

#: Table 1's grasp of the arbitrary object: the spherical preshape from its -x end, rolled by 90 degrees.
PRESHAPE = "spherical"
APPROACH = (1.0, 0.0, 0.0)
ROLL = np.pi / 2


def blob(facets: int, noise: float = 2e-4, seed: int = 0) -> trimesh.Trimesh:
    """A UV sphere of about ``facets`` facets deformed into the arbitrary object's egg shape, with radial noise [m]."""
    rings = max(8, round(np.sqrt(facets / 4.0)))
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[rings, rings])
    u = np.asarray(sphere.vertices) / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    ux, uy, uz = u.T
    egg = 1.0 + 0.10 * ux + 0.06 * ux * uy + 0.05 * uz**2 * uy - 0.04 * uy * uz
    points = np.asarray(ARBITRARY_SEMI_AXES) * u * egg[:, None]
    rng = np.random.default_rng(seed)
    points += u * rng.normal(0.0, noise, len(u))[:, None]
    return trimesh.Trimesh(points, sphere.faces, process=False)


def median_time(fn, repeats: int) -> tuple[float, object]:  # noqa: ANN001
    (wall, _), value = median_times(fn, repeats)
    return wall, value


def median_times(fn, repeats: int) -> tuple[tuple[float, float], object]:  # noqa: ANN001
    """Median wall and CPU (this process's user + system) times [s] of ``repeats`` calls, and the last value."""
    walls, cpus, value = [], [], None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        value = fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return (statistics.median(walls), statistics.median(cpus)), value


def child_cpu(command: list[str]) -> float:
    """CPU time [s] (user + system) of a child process run to completion."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def plan_command(path: Path, samples: int) -> list[str]:
    """The ``egws plan`` run whose CPU is measured: ``samples`` candidates per preshape, one worker."""
    return ["egws", "plan", "--object", str(path), "--samples", str(samples), "--workers", "1"]


def plan_round(paths: dict[str, Path], samples: tuple[int, int]) -> dict[str, float]:
    """CPU [s] of one more sample of each mesh's plan, the four plans of a round run back to back."""
    cpu = {(label, n): child_cpu(plan_command(path, n)) for n in samples for label, path in paths.items()}
    return {label: (cpu[label, samples[1]] - cpu[label, samples[0]]) / (samples[1] - samples[0]) for label in paths}


def plan_ratio(paths: dict[str, Path], samples: tuple[int, int], repeats: int) -> tuple[dict[str, float], list[float]]:
    """Median CPU per sample [s] of each mesh over ``repeats`` paired rounds, and each round's large/small ratio."""
    rounds = [plan_round(paths, samples) for _ in range(repeats)]
    per = {label: statistics.median(r[label] for r in rounds) for label in paths}
    return per, [r["large"] / r["small"] for r in rounds]


def simulate(path: Path) -> tuple[float, float, float, str]:
    """Peak resident memory [GiB], wall and CPU (user + system) times [s], last output line of ``egws simulate``."""
    grasp = ["--grasp", PRESHAPE, "--approach", ",".join(f"{a:g}" for a in APPROACH), "--roll", f"{np.degrees(ROLL):g}"]
    command = ["/usr/bin/time", "-v", "egws", "simulate", "--object", str(path), *grasp, "--no-progress"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    peak = float(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1)) / 2**20
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", done.stderr).group(1)
    seconds = sum(float(x) * 60**k for k, x in enumerate(reversed(wall.split(":"))))
    cpu = sum(
        float(re.search(rf"{kind} time \(seconds\): ([\d.]+)", done.stderr).group(1)) for kind in ("User", "System")
    )
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    status = f"exit {done.returncode}: " + (lines[-1] if lines else done.stderr.strip().splitlines()[-1])
    return peak, seconds, cpu, status


def _medium(folder: Path, facets: int) -> Path:
    path = folder / "blob_medium.obj"
    path.write_text(obj_text(blob(facets)), encoding="ascii")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--facets", type=int, default=200_000, help="facets of the large blob (default 200000)")
    parser.add_argument("--small", type=int, default=2_000, help="facets of the small blob (default 2000)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of the in-process stages (default 3)")
    parser.add_argument("--samples", default="5,45", help="two plan sample counts (default 5,45)")
    parser.add_argument("--medium", type=int, default=50_000, help="facets of the blob simulated too (default 50000)")
    parser.add_argument("--no-simulate", action="store_true", help="skip egws simulate")
    parser.add_argument("--only", choices=("plan",), help="measure only this stage (plan: the plans' CPU ratio)")
    parser.add_argument("--plan-repeats", type=int, default=3, help="paired rounds of the plans (default 3)")
    args = parser.parse_args()
    samples = tuple(int(x) for x in args.samples.split(","))
    folder = Path(tempfile.mkdtemp(prefix="egws_bench_large_"))
    paths = {}
    for label, facets in (("large", args.facets), ("small", args.small)):
        mesh = blob(facets)
        paths[label] = folder / f"blob_{label}.obj"
        paths[label].write_text(obj_text(mesh), encoding="ascii")
        print(f"{label}: {len(mesh.faces)} facets, {len(mesh.vertices)} vertices -> {paths[label]}")
    if args.only != "plan":
        _stages(args, paths, folder)
    load = os.getloadavg()[0]
    per, ratios = plan_ratio(paths, samples, args.plan_repeats)
    print(
        f"egws plan CPU per sample (a candidate per preshape; samples {samples[0]} -> {samples[1]}): "
        f"large {per['large']:.3f} s, small {per['small']:.3f} s, ratio {per['large'] / per['small']:.2f} "
        f"(target <= 3); medians of {len(ratios)} paired round(s), whose ratios "
        f"{', '.join(f'{r:.2f}' for r in ratios)}; load average {load:.1f} before, {os.getloadavg()[0]:.1f} after"
    )
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores")


def _stages(args: argparse.Namespace, paths: dict[str, Path], folder: Path) -> None:
    """Load, evaluate, picture and (unless ``--no-simulate``) simulate, each timed and printed."""
    hand = barrett_hand(torque_limits=1.0)
    (load, load_cpu), obj = median_times(lambda: load_object(paths["large"]), args.repeats)
    print(
        f"load_object: {load:.2f} s (CPU {load_cpu:.2f} s; median of {args.repeats}; target < 3 s); "
        f"{'; '.join(obj.report.lines())}"
    )
    analyzer = None

    def first_grasp():  # noqa: ANN202
        nonlocal analyzer
        analyzer = GraspAnalyzer(hand, obj)
        return analyzer.grasp(PRESHAPE, approach=APPROACH, roll=ROLL)

    (cold, cold_cpu), first = median_times(first_grasp, 1)
    (warm, warm_cpu), result = median_times(
        lambda: analyzer.grasp(PRESHAPE, approach=APPROACH, roll=ROLL), args.repeats
    )
    print(
        f"evaluate: analyzer + first grasp {cold:.2f} s (CPU {cold_cpu:.2f} s), a later grasp {warm:.2f} s "
        f"(CPU {warm_cpu:.2f} s; median of {args.repeats}; target < 1.5 s); Q = {first.q:.4g} N, "
        f"{len(first.contacts)} contacts"
    )
    picture, _ = median_time(lambda: render_grasp(hand, obj, result, folder / "grasp.png"), 1)
    print(f"picture: {picture:.2f} s (target < 10 s) -> {folder / 'grasp.png'}")
    if not args.no_simulate:
        for label, path in (("large", paths["large"]), ("medium", _medium(folder, args.medium))):
            peak, seconds, cpu, status = simulate(path)
            targets = "targets < 2 GB, < 120 s"
            print(
                f"egws simulate ({label}): peak {peak:.2f} GiB, {seconds:.1f} s wall, CPU {cpu:.1f} s ({targets}); "
                f"{status}"
            )


if __name__ == "__main__":
    main()
