"""The rate part of bench_hold: a user's whole plan per object on 2 fresh workers, its wall and CPU, and where it goes.

Each object is planned as ``egws plan --workers 2 --refine 10`` would: a fresh engine (worker start, each worker's
analyzer build and each preshape's preparation, the parent's sampling), every candidate closed and evaluated with
its hold capacity, the 10 best refined, the engine closed. The CPU is this process's and the worker processes'
own (``/proc/PID/stat``, read before they exit; Linux), so it is what two cores of their own would need, whatever
the load of the machine. The fixed start-up (the same plan on 3 candidates) and the per-candidate CPU of each stage
(the rows' CPU split in proportion to their stages' wall times) say where a missed target goes.
"""

from __future__ import annotations

import multiprocessing.forkserver
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egws.planning import make_engine, sample_candidates
from egws.planning.batch import run_batch
from egws.planning.distinct import MIN_ANGLE, MIN_DISTANCE, distinct_rows
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.planning.refining import best_closures, refine_top
from egws.simulate.hold import HoldSettings

BARRETT = ("pinch", "spherical", "cylindrical")

#: Stages of a row (the table's ``t_*`` wall columns) in the per-candidate breakdown.
STAGES = ("approach", "closing", "jacobians", "bounds", "quality", "hold", "refine")

#: The issue's target: passing grasps per second on two cores.
TARGET = 50.0


def process_cpu(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (``/proc/PID/stat``; 0 where it cannot be read)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def forkserver_cpu() -> float:
    """CPU seconds of the forkserver process (it imports egws once for every worker it forks); 0 if none."""
    pid = getattr(multiprocessing.forkserver._forkserver, "_forkserver_pid", None)
    return process_cpu(pid) if pid else 0.0


@dataclass
class PlanRun:
    """One object's whole plan: its table, wall and CPU [s] (parent, workers, forkserver), the refined rows."""

    table: object
    spec: AnalyzerSpec
    wall: float
    parent: float
    workers: float
    server: float
    refined: np.ndarray

    @property
    def cpu(self) -> float:
        """Every process's CPU [s]."""
        return self.parent + self.workers + self.server

    @property
    def refine_cpu(self) -> float:
        """CPU [s] of the refined rows' second evaluation (closing, evaluation and the refinement steps)."""
        return float(np.nansum(np.asarray(self.table["t_cpu"])[self.refined]))


def whole_plan(obj: str, per_preshape: int, steps: int, top: int) -> PlanRun:
    """Plan ``obj`` as a user's 2-worker ``egws plan`` run: fresh workers, sampling, evaluation, refinement."""
    from egws.planning import evaluate

    spec = AnalyzerSpec(hand="barrett", object=obj, gravity=False, hold=True)
    evaluate._CACHE.clear()  # as in a fresh `egws plan` process: the parent builds its analyzer again
    server, wall, cpu = forkserver_cpu(), time.perf_counter(), time.process_time()
    candidates = sample_candidates(per_preshape, BARRETT, seed=0, sampler="guided", scene=analyzer_for(spec).scene)
    with make_engine("local", 2) as engine:
        table = run_batch(spec, candidates, engine=engine)
        refined = best_closures(table, top) if steps else np.zeros(0, dtype=int)
        if refined.size:
            table = refine_top(spec, table, candidates, top, steps, engine=engine)
        pool = getattr(engine, "_pool", None)
        workers = sum(process_cpu(pid) for pid in (pool._processes if pool is not None else {}))
    return PlanRun(
        table,
        spec,
        time.perf_counter() - wall,
        time.process_time() - cpu,
        workers,
        forkserver_cpu() - server,
        refined,
    )


@dataclass
class RateTally:
    """Sums over the objects of the plans and their start-ups [s]."""

    candidates: int = 0
    passing: int = 0
    distinct: int = 0
    wall: float = 0.0
    cpu: float = 0.0
    start_wall: float = 0.0
    start_cpu: float = 0.0
    refine_cpu: float = 0.0
    refined: int = 0
    plans: int = 0
    stages: dict[str, float] = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    rows: int = 0
    rows_cpu: float = 0.0


def measure_object(name: str, obj: str, sizes: tuple[int, int, int], tally: RateTally) -> PlanRun:
    """The start-up (the plan of 3 candidates, unrefined) and the whole plan of one object; prints a line."""
    per_preshape, steps, top = sizes
    start = whole_plan(obj, 1, 0, top)
    run = whole_plan(obj, per_preshape, steps, top)
    table = run.table
    capacity = np.asarray(table["hold_capacity"])
    passing = int(np.sum(capacity >= HoldSettings().force))
    distinct = distinct_passing(table)
    fc = int(np.sum(table["force_closure"]))
    tally.candidates += len(table)
    tally.passing += passing
    tally.distinct += distinct
    tally.wall += run.wall
    tally.cpu += run.cpu
    tally.start_wall += start.wall
    tally.start_cpu += start.cpu
    tally.refine_cpu += run.refine_cpu
    tally.refined += len(run.refined)
    tally.plans += 1
    add_stages(table, run.refined, tally)
    print(
        f"  {name:<10} {len(table)} candidates, {fc} force closure, {passing} predicted to hold "
        f"{HoldSettings().force:g} N ({distinct} distinct): {run.wall:.1f} s wall = "
        f"{passing / run.wall:.1f} passing/s; "
        f"CPU {run.cpu:.1f} s (parent {run.parent:.1f}, workers {run.workers:.1f}, forkserver {run.server:.1f}; "
        f"refining {len(run.refined)}: {run.refine_cpu:.1f}) = {2 * passing / run.cpu:.1f} passing/s on two cores "
        f"of their own; its start-up alone {start.wall:.1f} s wall, {start.cpu:.1f} CPU s"
    )
    return run


def distinct_passing(table) -> int:  # type: ignore[no-untyped-def]
    """How many of the rows predicted to hold are distinct grasps (:mod:`egws.planning.distinct`), best Q first."""
    rows = np.flatnonzero(np.asarray(table["hold_capacity"]) >= HoldSettings().force)
    order = rows[np.argsort(-np.asarray(table.q)[rows], kind="stable")]
    return len(distinct_rows(np.asarray(table["pose"]), order))


def add_stages(table, refined: np.ndarray, tally: RateTally) -> None:  # type: ignore[no-untyped-def]
    """Add the first-pass rows' CPU and each stage's share of it (by the stages' wall times) to ``tally``."""
    keep = np.ones(len(table), dtype=bool)
    keep[refined] = False
    total = np.asarray(table["t_total"], dtype=float)[keep]
    rows_cpu = float(np.nansum(np.asarray(table["t_cpu"])[keep]))
    whole = float(np.nansum(total))
    for stage in STAGES:
        wall = float(np.nansum(np.asarray(table[f"t_{stage}"], dtype=float)[keep]))
        tally.stages[stage] += rows_cpu * wall / whole if whole > 0 else 0.0
    tally.rows += int(keep.sum())
    tally.rows_cpu += rows_cpu


def report(tally: RateTally) -> None:
    """The rate at the plan size, the fixed costs, the per-candidate CPU by stage, and the miss (if any)."""
    n, p = tally.candidates, tally.passing
    if not n or not p:
        print("  no passing grasp: no rate")
        return
    plans = tally.plans
    marginal = (tally.cpu - tally.start_cpu - tally.refine_cpu) / n
    if marginal <= 0.0:  # a plan of a few candidates: its fixed costs' noise exceeds the candidates' CPU
        print(f"  {n} candidates in {plans} plans: too few to tell the candidates' CPU from the fixed costs")
        return
    fraction = p / n
    rate = 2 * p / tally.cpu
    unique = tally.distinct
    print(f"  whole plans ({n / plans:.0f} candidates each, {plans} objects): {p} of {n} candidates pass")
    print(
        f"  rate at this plan size: {p / tally.wall:.1f} passing/s wall ({tally.wall:.1f} s on the shared machine); "
        f"{rate:.1f} passing/s per two CPU cores of their own ({tally.cpu:.1f} CPU s in all processes)"
    )
    print(
        f"  distinct (palm poses more than {1e3 * MIN_DISTANCE:g} mm or {np.degrees(MIN_ANGLE):g} degrees from every "
        f"better passing one of the object): {unique} of the {p}: {unique / tally.wall:.1f} distinct passing/s wall, "
        f"{2 * unique / tally.cpu:.1f} per two cores"
    )
    print(
        f"  fixed per plan: start-up {tally.start_cpu / plans:.1f} CPU s, {tally.start_wall / plans:.1f} s wall (the "
        "plan of 3 candidates: worker start, each worker's analyzer, each preshape's preparation, the parent's "
        f"scene and sampling; the first also the imports and the forkserver), refining the top "
        f"{tally.refined / plans:.0f} {tally.refine_cpu / plans:.1f} CPU s"
    )
    print(
        f"  each candidate beyond them: {1e3 * marginal:.1f} ms CPU; a plan without end: "
        f"{2 * fraction / marginal:.1f} passing/s on two cores"
    )
    stages = {s: 1e3 * v / tally.rows for s, v in tally.stages.items() if s != "refine"}
    other = 1e3 * tally.rows_cpu / tally.rows - sum(stages.values())
    parts = ", ".join(f"{s} {v:.1f}" for s, v in stages.items())
    print(f"  per unrefined row, CPU ms by stage (its CPU split by the stages' wall times): {parts}, other {other:.1f}")
    verdict(tally, marginal)


def verdict(tally: RateTally, marginal: float) -> None:
    """Whether the distinct passing grasps per two cores meet :data:`TARGET`, and the CPU per candidate it needs."""
    n = tally.candidates
    fraction = tally.distinct / n
    rate = 2 * tally.distinct / tally.cpu
    need = 2.0 * fraction / TARGET
    outcome = "meets it" if rate >= TARGET else f"misses it by {TARGET / rate:.1f}x"
    print(
        f"  target {TARGET:g} distinct passing/s on two cores: at {100 * fraction:.0f} % of candidates distinct and "
        f"passing it needs {1e3 * need:.1f} ms CPU per candidate, fixed costs included; this plan size spends "
        f"{1e3 * tally.cpu / n:.1f} ({1e3 * marginal:.1f} per candidate beyond the fixed costs): {outcome}"
    )
