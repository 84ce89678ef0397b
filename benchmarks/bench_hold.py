"""Hold benchmark (issue 21): grasps that pass the hold test, how fast they are found, and whether MuJoCo agrees.

Objects: the four shipped ones and real-like meshes built here (an elongated bottle, a thin-walled mug with a bottom,
a noisy blob, a T of two boxes; the mug and the T need manifold3d for their unions, and are skipped without it).
Parts, all in one run:

- ``closure``: force-closure rate of guided and lattice candidates, Barrett (pinch, spherical, cylindrical) and
  Panda (parallel), ``--closure`` candidates per preshape. Targets: guided >= 40 % (Barrett), >= 25 % (Panda).
- ``plan``: per object a user's whole plan as ``egws plan --workers 2 --refine 10`` runs it (fresh worker
  processes, guided sampling, closing, evaluation with the hold capacity, refinement of the 10 best with
  ``--refine-steps``), ``--samples`` candidates per preshape (334: 1002 per object): grasps per second predicted to
  pass the hold test at 0.1 kg x 10 m/s^2, per wall second and per two CPU cores of their own (the CPU of every
  process: this one, the workers, the forkserver), the fixed costs of a plan (its start-up, measured as the same
  plan on 3 candidates, and the refinement), each further candidate's CPU by stage, and by how much the target
  is missed (:mod:`_hold_rate`). Target >= 50/s, counted on distinct grasps: of an object's passing rows, best Q
  first, those whose palm pose is more than 5 mm or 10 degrees from every one counted before
  (:mod:`egws.planning.distinct`); the raw count is printed beside it.
- ``sim``: the hold test in MuJoCo (2 processes) of each object's 10 best (by Q) force-closure grasps at 0.1 kg:
  the simulated pass rate (target >= 90 %), and predicted vs simulated per push (confusion matrix; target >= 90 %).
- ``discriminating``: per object the mass at which half the force-closure candidates are predicted to pass; there
  the same candidates ranked by Ferrari-Canny epsilon, by the paper's per-contact Q and by the default (coupled) Q,
  each ranking's top ``--disc-top`` (default 10) simulated, the rankings computed in the simulation processes.

    python benchmarks/bench_hold.py --closure-only --closure 10
    python benchmarks/bench_hold.py --skip-closure --skip-sim --disc-top 0 --objects box,cup,blob,tee
    python benchmarks/bench_hold.py --skip-closure --samples 40 --objects box,cup
    python benchmarks/bench_hold.py --skip-closure --skip-sim --passing 0.2 --samples 40 --objects box,cylinder,cup

``--passing F`` sets the discriminating mass where a fraction F of the force-closure candidates is predicted to hold
(default 0.5, the issue's); ``--skip-sim`` leaves out the 0.1 kg simulation of the top; ``--disc-objects`` runs the
discriminating part on some objects only (the others still run every other part).

Run time: the closure part about 2 minutes at ``--closure 10`` on a loaded machine; the plan part about 50 CPU s
per object at 1002 candidates (2 to 3 minutes of wall at a load average of 7 to 10), ``--disc-top 0 --skip-sim``
for the rate alone; the simulations 2 to 4 s per hold test on the shipped meshes when idle (up to ``--top`` plus
about 1.5 ``--disc-top`` tests per object), up to a minute on the mug, whose many facets make many convex pieces.

Timings depend on the machine and its load; the run prints the load average it saw.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import NamedTuple

import numpy as np

from egws.cli import terminate_as_interrupt
from egws.planning import sample_candidates
from egws.planning.batch import run_batch
from egws.planning.distinct import distinct_rows
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.simulate.hold import HoldSettings

BARRETT = ("pinch", "spherical", "cylindrical")
#: Best grasps simulated per object and ranking (``--top``).
TOP = 10


class Sizes(NamedTuple):
    """The plan and simulation sizes of a run (the command line's)."""

    samples: int  # guided candidates per preshape
    steps: int  # refinement steps of the top
    top: int  # best grasps by Q simulated per object at 0.1 kg
    passing: float  # discriminating mass: this fraction of the force-closure candidates is predicted to hold
    sim: bool  # the 0.1 kg simulation of the top
    disc_top: int  # best grasps per ranking simulated at the discriminating mass (0: no discriminating part)
    disc_objects: frozenset[str] | None = None  # the objects of the discriminating part (None: every object)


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
    for hand, target in (("barrett", 40.0), ("panda", 25.0)):
        rates = totals.get((hand, "guided"))
        if rates:
            mean = 100 * float(np.mean(rates))
            print(f"  target: {hand} guided force closure >= {target:g} % on the mean: {verdict(mean, target)}")


def verdict(value: float, target: float) -> str:
    """``value`` [%] against a lower bound ``target`` [%]: met, or missed by how many points."""
    return f"{value:.1f} %, met" if value >= target else f"{value:.1f} %, missed by {target - value:.1f} points"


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
    """The ``count`` force-closure rows of largest ``key``, distinct (:mod:`egws.planning.distinct`)."""
    rows = np.flatnonzero(table["force_closure"])
    return distinct_rows(np.asarray(table["pose"]), rows[np.argsort(-key[rows], kind="stable")])[:count]


def rank_rows(spec: AnalyzerSpec, grasps: list[tuple[str, np.ndarray]]) -> list[tuple[float, float]]:
    """(Ferrari-Canny epsilon, the paper's per-contact Q) of each (preshape, pose) (run in a worker process)."""
    from dataclasses import replace

    coupled = analyzer_for(spec)
    paper = analyzer_for(replace(spec, force_model="paper", hold=False))
    return [(coupled.grasp(p, pose).quality.epsilon, paper.grasp(p, pose).q) for p, pose in grasps]


def rankings(pool: ProcessPoolExecutor, spec: AnalyzerSpec, table, rows: np.ndarray) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    """Ferrari-Canny epsilon and the paper's per-contact Q of the given rows (NaN elsewhere), and the default Q.

    Computed in ``pool``'s processes, in chunks of 16 rows.
    """
    epsilon = np.full(len(table), np.nan)
    paper_q = np.full(len(table), np.nan)
    chunks = [rows[i : i + 16] for i in range(0, len(rows), 16)]
    futures = [
        pool.submit(rank_rows, spec, [(str(table["preshape"][r]), table.palm_pose(r)) for r in c]) for c in chunks
    ]
    for chunk, future in zip(chunks, futures, strict=True):
        values = np.array(future.result(), dtype=float).reshape(-1, 2)
        epsilon[chunk], paper_q[chunk] = values[:, 0], values[:, 1]
    return {"epsilon": epsilon, "paper Q": paper_q, "default Q": np.asarray(table.q)}


def overlap(ranked: dict[str, np.ndarray], closures: int, top: int) -> str:
    """How many rows the rankings' top sets share, and how many distinct rows they hold."""
    sets = [{int(r) for r in rows} for rows in ranked.values()]
    common, union = set.intersection(*sets), set.union(*sets)
    shared = f"the top-{top} sets share {len(common)} rows, {len(union)} rows in all"
    return f"    {closures} force-closure candidates; {shared}"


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
        f"predicted fail & broke {tn}; agreement {100 * agree:.1f} % (target >= 90 %: {verdict(100 * agree, 90.0)})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default=None, help="comma-separated subset of the object names")
    parser.add_argument("--closure", type=int, default=30, help="candidates per preshape of the closure part")
    parser.add_argument(
        "--samples", type=int, default=334, help="Barrett candidates per preshape of the plan (334: 1002 per object)"
    )
    parser.add_argument("--refine-steps", type=int, default=1, help="refinement steps of the best (0: none)")
    parser.add_argument("--top", type=int, default=TOP, help="best grasps by Q simulated per object at 0.1 kg")
    parser.add_argument(
        "--disc-top",
        type=int,
        default=TOP,
        help="best grasps per ranking simulated per object at the discriminating mass (0: no discriminating part)",
    )
    parser.add_argument("--skip-closure", action="store_true", help="skip the closure part")
    parser.add_argument("--closure-only", action="store_true", help="run the closure part alone")
    parser.add_argument(
        "--passing",
        type=float,
        default=0.5,
        help="discriminating mass: the one at which this fraction of the force-closure candidates is predicted to hold",
    )
    parser.add_argument("--skip-sim", action="store_true", help="skip the 0.1 kg simulation of the top (sim part)")
    parser.add_argument(
        "--disc-objects", default=None, help="comma-separated objects of the discriminating part (default: all)"
    )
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
            chosen = frozenset(args.disc_objects.split(",")) if args.disc_objects else None
            sizes = Sizes(
                args.samples, args.refine_steps, args.top, args.passing, not args.skip_sim, args.disc_top, chosen
            )
            run_plans(objects, sizes)
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def run_plans(objects: dict[str, str], sizes: Sizes) -> None:
    """The plan, sim and discriminating parts."""
    from _hold_rate import RateTally, measure_object, report

    samples, steps, top = sizes.samples, sizes.steps, sizes.top
    print(
        f"\n== plan: Barrett, {samples} guided candidates per preshape ({3 * samples} per object), a fresh 2-worker "
        f"plan per object as `egws plan --workers 2` runs it, refine {steps} steps of the top {top}"
    )
    tally: dict[str, list] = {"pushes": [], "top": [], "disc pushes": []}
    disc: dict[str, list[bool]] = {}
    rate = RateTally()
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        for name, obj in objects.items():
            run = measure_object(name, obj, (samples, steps, top), rate)
            fc = np.flatnonzero(run.table["force_closure"])
            mine = sizes if sizes.disc_objects is None or name in sizes.disc_objects else sizes._replace(disc_top=0)
            if fc.size and (mine.sim or mine.disc_top):
                simulate_object(pool, (name, run.spec), run.table, fc, mine, (tally, disc))
    report(rate)
    if tally["top"]:
        held = 100 * np.mean(tally["top"])
        print(
            f"\n== sim: top {top} distinct by Q per object at 0.1 kg: {held:.0f} % of {len(tally['top'])} hold "
            f"(target >= 90 %: {verdict(held, 90.0)})"
        )
        print(f"  {confusion(tally['pushes'])}")
    if not sizes.disc_top:
        return
    among = "" if sizes.disc_objects is None else f" (on {', '.join(sorted(sizes.disc_objects))} only)"
    print(
        f"\n== discriminating: each object at the mass where {100 * sizes.passing:.0f} % of its force-closure "
        f"candidates are predicted to hold{among}"
    )
    for k, outcome in disc.items():
        print(
            f"  top {sizes.disc_top} distinct by {k:<9}: {100 * np.mean(outcome):.0f} % of {len(outcome)} hold "
            "in MuJoCo"
        )
    print(f"  {difference(disc)}")
    print(f"  {exclusive(tally.get('disc rows', {}))}")
    print(f"  {confusion(tally['disc pushes'])}")
    print(f"  both parts: {confusion(tally['pushes'] + tally['disc pushes'])}")


def tally_top(futures: list, tally: dict) -> None:  # type: ignore[type-arg]
    """Count the simulated outcomes of the top by Q at 0.1 kg (the sim part) and print their pass rate."""
    results = [f.result() for f in futures]
    tally["pushes"] += [p for r in results for p in r]
    held = [all(s for _, s in r) for r in results]
    tally["top"] += held
    if held:
        print(
            f"    top {len(held)} distinct by Q at {HoldSettings().mass:g} kg: {100 * np.mean(held):.0f} % hold "
            "in MuJoCo"
        )


def simulate_object(pool, named, table, fc, sizes: Sizes, tallies: tuple[dict, dict]) -> None:  # type: ignore[no-untyped-def]
    """Simulate an object's top grasps at 0.1 kg and the three rankings' at its discriminating mass.

    ``named`` is (object name, spec); ``tallies`` (the tally, the rankings' outcomes): each ranking's outcomes are
    also kept by (object, row) in ``tally["disc rows"]``, for :func:`exclusive`.
    """
    (name, spec), (tally, disc) = named, tallies
    force = HoldSettings()
    best_q = best(table, np.asarray(table.q), sizes.top)
    futures = simulate_rows(pool, spec, table, best_q, force.mass) if sizes.sim else []
    if sizes.disc_top:
        half = float(np.quantile(np.asarray(table["hold_capacity"])[fc], 1.0 - sizes.passing)) / force.accel
        scores = rankings(pool, spec, table, fc)
        ranked = {k: best(table, np.nan_to_num(v, nan=-np.inf), sizes.disc_top) for k, v in scores.items()}
        unique = sorted({int(r) for rows in ranked.values() for r in rows})  # each row simulated once
        print(overlap(ranked, len(fc), sizes.disc_top))
        by_row = dict(zip(unique, simulate_rows(pool, spec, table, unique, half), strict=True))
    tally_top(futures, tally)
    if not sizes.disc_top:
        return
    runs = {r: f.result() for r, f in by_row.items()}
    tally["disc pushes"] += [p for r in runs.values() for p in r]
    for k, rows in ranked.items():
        outcome = [all(s for _, s in runs[int(r)]) for r in rows]
        disc.setdefault(k, []).extend(outcome)
        tally.setdefault("disc rows", {}).setdefault(k, {}).update(
            {(name, int(r)): held for r, held in zip(rows, outcome, strict=True)}
        )
        print(
            f"    at {half:.3g} kg, top {len(outcome)} distinct by {k}: {100 * np.mean(outcome):.0f} % hold in MuJoCo"
        )


def exclusive(by_key: dict[str, dict[tuple[str, int], bool]]) -> str:
    """The default Q's top grasps that another ranking's top leaves out, against that ranking's own such grasps.

    The grasps both tops hold count the same for both; only the rest can show a difference: Fisher's exact test of
    how many of the default-only grasps hold against how many of the other-only ones do.
    """
    from scipy.stats import fisher_exact

    base = by_key.get("default Q", {})
    parts = []
    for k, other in by_key.items():
        if k == "default Q" or not base:
            continue
        mine = [held for key, held in base.items() if key not in other]
        theirs = [held for key, held in other.items() if key not in base]
        if not mine or not theirs:
            continue
        counts = [[sum(mine), len(mine) - sum(mine)], [sum(theirs), len(theirs) - sum(theirs)]]
        parts.append(
            f"default Q only {sum(mine)}/{len(mine)} vs {k} only {sum(theirs)}/{len(theirs)}: "
            f"p = {fisher_exact(counts)[1]:.2g}"
        )
    return "; ".join(parts) + " (the grasps in one top and not the other; Fisher's exact test)"


if __name__ == "__main__":
    received: list[int] = []
    try:
        with terminate_as_interrupt(received):  # `kill` stops the plans' workers and forkserver as Ctrl-C does
            main()
    except KeyboardInterrupt as exn:
        sys.stderr.write(f"bench_hold: {exn or 'interrupted'}\n")
        raise SystemExit(128 + (received[0] if received else signal.SIGINT)) from None
