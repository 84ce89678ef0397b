"""Planning benchmark: batch throughput over worker processes, where the time goes, and sampled vs reproduced grasps.

Part ``throughput``: the cup, spherical preshape, N sampled candidates (``--candidates``, default 1,000), with 1 and
2 workers (``--workers``), for the paper's force model and the coupled one (``--coupled-candidates`` caps its count,
default the same 1,000); prints candidates per second (wall time of the evaluation; also counting the worker
start-up), the 1 -> 2 worker speedup, and the per-candidate time of each stage. Targets (issue 10): 250 candidates/s
with the paper's model and 150 with the coupled one on 2 workers, and 1 -> 2 workers at least 1.7x.

Part ``memory``: the peak memory of a dataset run of 100 and then 1,000 candidates (chunks of 50): flat.

Part ``best``: on each shipped object, the best Q of ``--best`` sampled candidates (the preshape of the object's
``egws reproduce`` case) against the Q of the pose that case uses (:data:`egws.reproduce.CASES`, stable contacts).

    python benchmarks/bench_plan.py --part throughput --candidates 1000
    python benchmarks/bench_plan.py --part best --best 500 --objects box,cylinder

Timings depend on the machine and its load; the run prints the load average it saw.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

import numpy as np

from egws.planning import evaluate_batch, make_engine, sample_candidates
from egws.planning.table import STAGES


def _spin(seconds: float) -> float:
    """Fraction of a core a busy loop gets for ``seconds``."""
    start, cpu = time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        pass
    return (time.process_time() - cpu) / (time.perf_counter() - start)


def machine_check(seconds: float = 1.5) -> None:
    """Cores a busy loop gets in 1 and in 2 processes: what the worker counts can gain on this machine right now."""
    from concurrent.futures import ProcessPoolExecutor

    for k in (1, 2):
        with ProcessPoolExecutor(k, mp_context=multiprocessing.get_context("spawn")) as pool:
            list(pool.map(_spin, [0.01] * k))  # start the processes first
            shares = list(pool.map(_spin, [seconds] * k))
        print(f"machine check: a busy loop in {k} process(es) gets {sum(shares):.2f} core(s) in all")


def stage_line(table) -> str:  # type: ignore[no-untyped-def]
    """Median and mean milliseconds per candidate of each stage."""
    parts = []
    for stage in STAGES:
        t = table[f"t_{stage}"]
        parts.append(f"{stage} {np.nanmedian(t) * 1e3:.1f}/{np.nanmean(t) * 1e3:.1f}")
    return "  ms per candidate (median/mean): " + ", ".join(parts)


def throughput(count: int, workers: list[int], model: str, seed: int) -> None:
    candidates = sample_candidates(count, ("spherical",), seed=seed)
    settings = {"force_model": model}  # the analyzer picks the model's backend (egws.analyzer.DEFAULT_METHOD)
    rates: dict[int, float] = {}
    first = None
    for k in workers:
        with make_engine("local", k) as engine:
            start = time.perf_counter()  # start the workers and build their analyzers on 2 candidates each
            evaluate_batch("barrett", "cup", candidates[: 2 * k], engine=engine, **settings)
            startup = time.perf_counter() - start
            start = time.perf_counter()
            table = evaluate_batch("barrett", "cup", candidates, engine=engine, **settings)
            wall = time.perf_counter() - start
        cpu = float(np.nanmean(table["t_cpu"]))
        rates[k] = count / wall
        status, counts = np.unique(table["status"], return_counts=True)
        outcome = dict(zip(status.tolist(), counts.tolist(), strict=True))
        print(
            f"cup spherical, force model {model}, {count} candidates, {k} worker(s): {rates[k]:.1f} candidates/s "
            f"(wall {wall:.1f} s; {count / (wall + startup):.1f} candidates/s counting the {startup:.1f} s start-up "
            f"of the workers); CPU {cpu * 1e3:.1f} ms per candidate, i.e. {k / cpu:.1f} candidates/s on {k} idle "
            f"core(s); {outcome}"
        )
        print(stage_line(table))
        if first is None:
            first = table
        else:
            same = np.array_equal(first.q, table.q, equal_nan=True)
            print(f"  same Q column as with {workers[0]} worker(s): {same}")
    if len(workers) > 1:
        print(f"  speedup {workers[0]} -> {workers[-1]} workers: {rates[workers[-1]] / rates[workers[0]]:.2f}x")


def best_vs_reproduce(count: int, objects: list[str], workers: int, seed: int) -> None:
    from egws.reproduce import CASES, run_cases

    cases = [c for c in CASES if c.object in objects and c.contacts == "stable" and c.table == 1]
    for case, result in zip(cases, run_cases(tuple(cases)), strict=True):
        start = time.perf_counter()
        table = evaluate_batch(
            "barrett", case.object, sample_candidates(count, (case.grasp,), seed=seed), workers=workers
        )
        wall = time.perf_counter() - start
        best = table.top(1)
        q_best, q_case = float(best.q[0]), result.evaluation.q
        verdict = ">=" if q_best >= q_case else "<"
        approach = np.round(best["approach"][0], 3).tolist()
        print(
            f"{case.object:9s} {case.grasp:9s} best of {count}: Q = {q_best:.4g} N {verdict} reproduce pose "
            f"Q = {q_case:.4g} N  ({int(np.count_nonzero(table['force_closure']))} force closure; best approach "
            f"{approach}, roll {np.degrees(best['roll'][0]):.0f} deg; {wall:.0f} s)"
        )


def memory(counts: list[int], chunk: int) -> None:
    """Peak resident memory of this process after datasets of growing size (one worker: the rows pass through it)."""
    import resource
    import tempfile

    from egws.planning import DatasetSettings, write_dataset

    for count in counts:
        settings = DatasetSettings(preshapes=("pinch",), samples_per_object=count, chunk_size=chunk)
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            summary = write_dataset(["box"], f"{tmp}/grasps.parquet", settings, workers=1)
            wall = time.perf_counter() - start
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"dataset of {summary.written} rows in chunks of {chunk}: {wall:.1f} s, peak RSS so far {peak:.0f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("throughput", "best", "memory", "all"), default="all")
    parser.add_argument("--memory-counts", default="100,1000")
    parser.add_argument("--candidates", type=int, default=1000)
    parser.add_argument("--coupled-candidates", type=int, default=1000)
    parser.add_argument("--models", default="paper,coupled")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--best", type=int, default=500)
    parser.add_argument("--best-workers", type=int, default=2)
    parser.add_argument("--objects", default="box,cylinder,cup,arbitrary")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (the machine may be shared)")
    machine_check()
    workers = [int(w) for w in args.workers.split(",")]
    if args.part in ("throughput", "all"):
        for model in args.models.split(","):
            count = args.candidates if model == "paper" else min(args.candidates, args.coupled_candidates)
            throughput(count, workers, model, args.seed)
    if args.part in ("best", "all"):
        best_vs_reproduce(args.best, args.objects.split(","), args.best_workers, args.seed)
    if args.part in ("memory", "all"):
        memory([int(n) for n in args.memory_counts.split(",")], 50)


if __name__ == "__main__":
    main()
