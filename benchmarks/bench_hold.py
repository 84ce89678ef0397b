"""Hold benchmark (issue 21): grasps that pass the hold test, how fast they are found, and whether MuJoCo agrees.

Objects: the four shipped ones and real-like meshes built here (an elongated bottle, a thin-walled mug with a bottom,
a noisy blob, a T of two boxes; the mug and the T need manifold3d for their unions, and are skipped without it).
Parts, all in one run:

- ``closure``: force-closure rate of guided and lattice candidates, Barrett (pinch, spherical, cylindrical) and
  Panda (parallel), ``--closure`` candidates per preshape. Targets: guided >= 40 % (Barrett), >= 25 % (Panda).
- ``plan``: the whole plan on 2 workers (guided sampling, closing, evaluation with the hold capacity, refinement of
  the 10 best with ``--refine-steps``): grasps per second predicted to pass the hold test at 0.1 kg x 10 m/s^2.
  Target >= 50/s.
- ``sim``: the hold test in MuJoCo (2 processes) of each object's 10 best (by Q) force-closure grasps at 0.1 kg:
  the simulated pass rate (target >= 90 %), and predicted vs simulated per push (confusion matrix; target >= 90 %).
- ``discriminating``: per object the mass at which half the force-closure candidates are predicted to pass; there
  the same candidates ranked by Ferrari-Canny epsilon, by the paper's per-contact Q and by the default (coupled) Q,
  each ranking's top 10 simulated.

    python benchmarks/bench_hold.py --closure-only --closure 10
    python benchmarks/bench_hold.py --skip-closure --samples 40 --objects box,cup
    python benchmarks/bench_hold.py --skip-closure --skip-sim --passing 0.2 --objects box,cylinder,cup

``--passing F`` sets the discriminating mass where a fraction F of the force-closure candidates is predicted to hold
(default 0.5, the issue's); ``--skip-sim`` leaves out the 0.1 kg simulation of the top.

Run time: the closure part about 2 minutes at ``--closure 10`` on a loaded machine; the rest 2 to 5 minutes per
object at ``--samples 40`` (a loaded machine, load average 8 to 14), most of it MuJoCo (up to 40 hold tests per
object, 2 to 4 s each on the shipped meshes when idle, up to a minute on the mug, whose many facets make many convex
pieces).

Timings depend on the machine and its load; the run prints the load average it saw.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from egws.planning import sample_candidates
from egws.planning.batch import run_batch
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.planning.refining import refine_top
from egws.simulate.hold import HoldSettings

BARRETT = ("pinch", "spherical", "cylindrical")
#: Best grasps simulated per object and ranking (``--top``).
TOP = 10


def real_like_meshes(directory: Path) -> dict[str, Path]:
    """The built meshes, subdivided to edges of at most 2 cm, written as STL under ``directory``."""
    import trimesh

    rng = np.random.default_rng(0)
    meshes = {"bottle": trimesh.creation.cylinder(radius=0.03, height=0.2, sections=24)}
    blob = trimesh.creation.icosphere(subdivisions=3, radius=0.045)
    noise = 1.0 + 0.12 * rng.standard_normal(len(blob.vertices))
    blob.vertices *= noise[:, None]
    trimesh.smoothing.filter_laplacian(blob, iterations=3)
    meshes["blob"] = blob
    try:
        tube = trimesh.creation.annulus(r_min=0.036, r_max=0.04, height=0.1, sections=24)
        base = trimesh.creation.cylinder(radius=0.04, height=0.006, sections=24)
        base.apply_translation([0.0, 0.0, -0.047])
        meshes["mug"] = trimesh.boolean.union([tube, base])
        bar = trimesh.creation.box([0.12, 0.04, 0.04])
        stem = trimesh.creation.box([0.04, 0.04, 0.1])
        stem.apply_translation([0.0, 0.0, -0.07])
        meshes["tee"] = trimesh.boolean.union([bar, stem])
    except (ImportError, ValueError) as exn:
        print(f"mug and tee skipped (unions need manifold3d): {exn}")
    out = {}
    for name, mesh in meshes.items():
        vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=0.02)
        mesh = trimesh.Trimesh(vertices, faces)
        mesh.apply_translation(-mesh.center_mass)
        path = directory / f"{name}.stl"
        mesh.export(path)
        out[name] = path
    return out


def closure_rates(objects: dict[str, str], count: int) -> None:
    """Force-closure rate of guided and lattice candidates per hand and object (one worker, 0.5 friction)."""
    print(f"\n== closure: force-closure rate, {count} candidates per preshape")
    totals: dict[tuple[str, str], list[float]] = {}
    for name, obj in objects.items():
        cells = []
        for hand, preshapes in (("barrett", BARRETT), ("panda", ("parallel",))):
            spec = AnalyzerSpec(hand=hand, object=obj, gravity=False)
            scene = analyzer_for(spec).scene
            for sampler in ("guided", "lattice"):
                candidates = sample_candidates(count, preshapes, seed=1, sampler=sampler, scene=scene)
                rate = float(np.mean(run_batch(spec, candidates, workers=1)["force_closure"]))
                totals.setdefault((hand, sampler), []).append(rate)
                cells.append(f"{hand} {sampler} {100 * rate:4.0f} %")
        print(f"  {name:<10} " + "  ".join(cells))
    for (hand, sampler), rates in totals.items():
        print(f"  mean {hand} {sampler}: {100 * np.mean(rates):.0f} % (min {100 * min(rates):.0f} %)")


def plan(engine, obj: str, samples: int, steps: int, top: int) -> tuple[object, AnalyzerSpec, float, float]:  # type: ignore[no-untyped-def]
    """The whole plan of one object on the running 2-worker engine: (table, spec, wall seconds, CPU seconds).

    The CPU seconds are the sampling's in this process and every row's in the workers (the first pass, then the
    refined rows again): what two cores of their own would need.
    """
    from egws.planning.refining import best_closures

    spec = AnalyzerSpec(hand="barrett", object=obj, gravity=False, hold=True)
    start, cpu = time.perf_counter(), time.process_time()
    candidates = sample_candidates(samples, BARRETT, seed=0, sampler="guided", scene=analyzer_for(spec).scene)
    cpu = time.process_time() - cpu
    table = run_batch(spec, candidates, engine=engine)
    cpu += float(np.nansum(table["t_cpu"]))
    if steps:
        rows = best_closures(table, top)
        table = refine_top(spec, table, candidates, top, steps, engine=engine)
        cpu += float(np.nansum(table["t_cpu"][rows]))
    return table, spec, time.perf_counter() - start, cpu


def simulate_one(spec: AnalyzerSpec, preshape: str, pose: np.ndarray, mass: float) -> list[tuple[bool, bool]]:
    """(predicted, simulated) of each push of the hold test of one grasp (run in a worker process)."""
    from egws.simulate import SimulationError
    from egws.simulate.hold import hold_test

    analyzer = analyzer_for(spec)
    try:
        report = hold_test(analyzer, analyzer.close(preshape, pose), HoldSettings(mass=mass))
    except SimulationError as exn:  # no balancing squeeze: MuJoCo cannot hold it; every push counts as broken
        print(f"    (not simulated: {exn}; counted as broken)")
        report = hold_test(analyzer, analyzer.close(preshape, pose), HoldSettings(mass=mass), simulate=False)
        return [(d.predicted, False) for d in report.directions]
    return [(d.predicted, bool(d.simulated)) for d in report.directions]


def simulate_rows(pool: ProcessPoolExecutor, spec: AnalyzerSpec, table, rows, mass: float) -> list:  # type: ignore[no-untyped-def]
    """Futures of :func:`simulate_one` for table rows."""
    return [pool.submit(simulate_one, spec, str(table["preshape"][r]), table.palm_pose(r), mass) for r in rows]


def best(table, key: np.ndarray, count: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The ``count`` force-closure rows of largest ``key``."""
    rows = np.flatnonzero(table["force_closure"])
    return rows[np.argsort(-key[rows], kind="stable")][:count]


def rankings(spec: AnalyzerSpec, table, rows: np.ndarray) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    """Ferrari-Canny epsilon and the paper's per-contact Q of the given rows (NaN elsewhere), and the default Q."""
    from dataclasses import replace

    coupled = analyzer_for(spec)
    paper = analyzer_for(replace(spec, force_model="paper", hold=False))
    epsilon = np.full(len(table), np.nan)
    paper_q = np.full(len(table), np.nan)
    for r in rows:
        preshape, pose = str(table["preshape"][r]), table.palm_pose(r)
        epsilon[r] = coupled.grasp(preshape, pose).quality.epsilon
        paper_q[r] = paper.grasp(preshape, pose).q
    return {"epsilon": epsilon, "paper Q": paper_q, "default Q": np.asarray(table.q)}


def overlap(ranked: dict[str, np.ndarray], closures: int, top: int) -> str:
    """How many rows the rankings' top sets share, and how many distinct rows they hold."""
    sets = [{int(r) for r in rows} for rows in ranked.values()]
    common, union = set.intersection(*sets), set.union(*sets)
    return (
        f"    {closures} force-closure candidates; the top-{top} sets share {len(common)} rows, {len(union)} distinct"
    )


def difference(disc: dict[str, list[bool]]) -> str:
    """Each ranking's held count against the default Q's, with Fisher's exact two-sided p-value of the difference."""
    from scipy.stats import fisher_exact

    base = disc.get("default Q", [])
    parts = []
    for k, outcome in disc.items():
        if k == "default Q" or not outcome or not base:
            continue
        table = [[sum(base), len(base) - sum(base)], [sum(outcome), len(outcome) - sum(outcome)]]
        parts.append(
            f"default Q {sum(base)}/{len(base)} vs {k} {sum(outcome)}/{len(outcome)}: p = {fisher_exact(table)[1]:.2g}"
        )
    return "; ".join(parts) + " (Fisher's exact test; p < 0.05: a difference the counts show)"


def confusion(pairs: list[tuple[bool, bool]]) -> str:
    """The confusion matrix of (predicted, simulated) pushes and the agreement."""
    p = np.array(pairs, dtype=bool).reshape(-1, 2)
    tp = int(np.sum(p[:, 0] & p[:, 1]))
    fn = int(np.sum(~p[:, 0] & p[:, 1]))
    fp = int(np.sum(p[:, 0] & ~p[:, 1]))
    tn = int(np.sum(~p[:, 0] & ~p[:, 1]))
    agree = (tp + tn) / max(len(p), 1)
    return (
        f"pushes {len(p)}: predicted pass & held {tp}, predicted pass & broke {fp}, predicted fail & held {fn}, "
        f"predicted fail & broke {tn}; agreement {100 * agree:.1f} %"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default=None, help="comma-separated subset of the object names")
    parser.add_argument("--closure", type=int, default=30, help="candidates per preshape of the closure part")
    parser.add_argument("--samples", type=int, default=40, help="Barrett candidates per preshape of the plan")
    parser.add_argument("--refine-steps", type=int, default=1, help="refinement steps of the best (0: none)")
    parser.add_argument("--top", type=int, default=TOP, help="best grasps simulated per object and ranking")
    parser.add_argument("--skip-closure", action="store_true", help="skip the closure part")
    parser.add_argument("--closure-only", action="store_true", help="run the closure part alone")
    parser.add_argument(
        "--passing",
        type=float,
        default=0.5,
        help="discriminating mass: the one at which this fraction of the force-closure candidates is predicted to hold",
    )
    parser.add_argument("--skip-sim", action="store_true", help="skip the 0.1 kg simulation of the top (sim part)")
    args = parser.parse_args()
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        objects = {name: name for name in ("box", "cylinder", "cup", "arbitrary")}
        objects.update({name: str(path) for name, path in real_like_meshes(Path(tmp)).items()})
        if args.objects:
            objects = {k: v for k, v in objects.items() if k in args.objects.split(",")}
        if not args.skip_closure:
            closure_rates(objects, args.closure)
        if not args.closure_only:
            run_plans(objects, (args.samples, args.refine_steps, args.top, args.passing, not args.skip_sim))
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def run_plans(objects: dict[str, str], sizes: tuple[int, int, int, float, bool]) -> None:
    """The plan, sim and discriminating parts: sizes are (samples, refine steps, top, passing fraction, sim part)."""
    from egws.planning import make_engine

    samples, steps, top, passing_fraction, _ = sizes
    print(f"\n== plan: Barrett, {samples} guided candidates per preshape, 2 workers, refine {steps} steps of the top")
    tally: dict[str, list] = {"passing": [], "seconds": [], "cpu": [], "pushes": [], "top": [], "disc pushes": []}
    disc: dict[str, list[bool]] = {}
    tick = time.perf_counter()
    with make_engine("local", 2) as engine, ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        run_batch(AnalyzerSpec(hand="barrett", object="box"), sample_candidates(2, BARRETT[:1]), engine=engine)
        print(f"  (worker start-up and a first batch: {time.perf_counter() - tick:.1f} s, not counted below)")
        for name, obj in objects.items():
            one_object(engine, pool, name, obj, sizes, tally, disc)
    passing, seconds = sum(tally["passing"]), sum(tally["seconds"])
    cpu = sum(tally["cpu"])
    print(f"  whole plan: {passing} grasps predicted to hold in {seconds:.1f} s = {passing / seconds:.2f} passing/s")
    print(f"  CPU: {cpu:.1f} s in all = {2 * passing / cpu:.1f} passing/s on two cores of their own")
    if tally["top"]:
        rate = 100 * np.mean(tally["top"])
        print(f"\n== sim: top {top} by Q per object at 0.1 kg: {rate:.0f} % of {len(tally['top'])} hold")
        print(f"  {confusion(tally['pushes'])}")
    print(
        f"\n== discriminating: each object at the mass where {100 * passing_fraction:.0f} % of its force-closure "
        "candidates are predicted to hold"
    )
    for k, outcome in disc.items():
        print(f"  top {top} by {k:<9}: {100 * np.mean(outcome):.0f} % of {len(outcome)} hold in MuJoCo")
    print(f"  {difference(disc)}")
    print(f"  {confusion(tally['disc pushes'])}")
    print(f"  both parts: {confusion(tally['pushes'] + tally['disc pushes'])}")


def one_object(engine, pool, name: str, obj: str, sizes: tuple, tally: dict, disc: dict) -> None:  # type: ignore[no-untyped-def]
    """Plan one object, simulate its top grasps at 0.1 kg and the three rankings at its discriminating mass."""
    samples, steps, top = sizes[:3]
    force = HoldSettings().force
    table, spec, dt, cpu = plan(engine, obj, samples, steps, top)
    capacity = np.asarray(table["hold_capacity"])
    ok = int(np.sum(capacity >= force))
    tally["passing"].append(ok)
    tally["seconds"].append(dt)
    tally["cpu"].append(cpu)
    fc = np.flatnonzero(table["force_closure"])
    print(
        f"  {name:<10} {len(table)} candidates, {len(fc)} force closure, {ok} predicted to hold {force:g} N, "
        f"{dt:.1f} s: {ok / dt:.2f} passing grasps/s ({cpu:.1f} CPU s: {2 * ok / cpu:.1f}/s on two cores of their own)"
    )
    if fc.size:
        simulate_object(pool, spec, table, fc, sizes, tally, disc)


def tally_top(futures: list, tally: dict) -> None:  # type: ignore[type-arg]
    """Count the simulated outcomes of the top by Q at 0.1 kg (the sim part) and print their pass rate."""
    results = [f.result() for f in futures]
    tally["pushes"] += [p for r in results for p in r]
    held = [all(s for _, s in r) for r in results]
    tally["top"] += held
    if held:
        print(f"    top {len(held)} by Q at {HoldSettings().mass:g} kg: {100 * np.mean(held):.0f} % hold in MuJoCo")


def simulate_object(pool, spec, table, fc, sizes: tuple, tally: dict, disc: dict) -> None:  # type: ignore[no-untyped-def]
    """Simulate an object's top grasps at 0.1 kg and the three rankings' at its discriminating mass."""
    top, passing_fraction, sim = sizes[2:]
    capacity = np.asarray(table["hold_capacity"])
    best_q = simulate_rows(pool, spec, table, best(table, np.asarray(table.q), top), HoldSettings().mass) if sim else []
    half = float(np.quantile(capacity[fc], 1.0 - passing_fraction)) / HoldSettings().accel
    ranked = {k: best(table, np.nan_to_num(v, nan=-np.inf), top) for k, v in rankings(spec, table, fc).items()}
    unique = sorted({int(r) for rows in ranked.values() for r in rows})  # each row simulated once
    print(overlap(ranked, len(fc), top))
    by_row = dict(zip(unique, simulate_rows(pool, spec, table, unique, half), strict=True))
    tally_top(best_q, tally)
    runs = {r: f.result() for r, f in by_row.items()}
    tally["disc pushes"] += [p for r in runs.values() for p in r]
    for k, rows in ranked.items():
        outcome = [all(s for _, s in runs[int(r)]) for r in rows]
        disc.setdefault(k, []).extend(outcome)
        print(f"    at {half:.3g} kg, top {len(outcome)} by {k}: {100 * np.mean(outcome):.0f} % hold in MuJoCo")


if __name__ == "__main__":
    main()
