"""What a user pays for one grasp evaluation: the approach search, the closing and the evaluation, cold and warm.

One call is ``GraspAnalyzer.grasp(preshape, approach=..., roll=..., offset=...)`` at a reproduce case, the path of
``egws evaluate --approach``: the approach-pose search, the closing from the preshape, the contact Jacobians, the
force bounds and Q, all timed together (no stage reuses a result that an untimed call computed). Table 1's box
pinch and cup spherical grasps, under the paper's model (eq. (4) per contact, l1 hull) and the default coupled
model (exact cones, conic backend).

- cold: a fresh interpreter per run: ``import egws`` and the modules of the analyzer, building the analyzer (hand
  URDF, collision model, object), then the first call, which also builds the object's task wrench space, hulls and
  the solver's problems; medians over ``--cold`` processes. This is what one ``egws evaluate`` pays beyond the
  interpreter's start-up; the paper's Table 1 time of the case stands beside it.
- warm: the same call repeated on one analyzer in one process (the object's caches filled): the cost per grasp in
  a loop or a planner; medians over ``--repeats`` calls, stage by stage.

Prints medians and ratios measured in this run; asserts nothing about time.

Run: python benchmarks/bench_evaluate.py [--repeats N] [--cold N]
"""

from __future__ import annotations

import argparse

from _timing import fresh_process, load_line, median_ms

from egws.analyzer import GraspAnalyzer
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT

STAGES = ("closing", "jacobians", "bounds", "quality", "total")
#: One case per object: Table 1's box pinch and cup spherical grasps.
LABELS = ("T1 box pinch (stable)", "T1 cup spherical (stable)")
MODELS = ("paper", "coupled")

#: A fresh process: imports, the analyzer, the first call; prints its times [s] as JSON.
COLD = """
import json, time
start = time.perf_counter()
from egws.analyzer import GraspAnalyzer
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT
imported = time.perf_counter()
case = next(c for c in CASES if c.label == {label!r})
analyzer = GraspAnalyzer(
    barrett_hand(torque_limits=TORQUE_LIMIT), object_path(case.object), friction=FRICTION, force_model={model!r}
)
built = time.perf_counter()
result = analyzer.grasp(case.grasp, approach=case.approach, roll=case.roll, offset=case.offset)
done = time.perf_counter()
print(json.dumps({{"import": imported - start, "analyzer": built - imported, "first": done - built, "q": result.q}}))
"""


def warm(label: str, model: str, repeats: int) -> tuple[dict[str, float], float]:
    """Per-stage medians [ms] of the repeated call on one analyzer, and its Q [N]."""
    case = next(c for c in CASES if c.label == label)
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    analyzer = GraspAnalyzer(hand, object_path(case.object), friction=FRICTION, force_model=model)

    def call():
        return analyzer.grasp(case.grasp, approach=case.approach, roll=case.roll, offset=case.offset)

    result = call()  # fills the object's caches
    samples: dict[str, list[float]] = {stage: [] for stage in STAGES}
    for _ in range(repeats):
        timings = call().timings
        for stage in STAGES:
            samples[stage].append(timings[stage])
    return {stage: median_ms(values) for stage, values in samples.items()}, result.q


def cold(label: str, model: str, runs: int) -> tuple[dict[str, float], float]:
    """Medians [ms] of the fresh-process times (import, analyzer, first call, their sum) and the Q [N]."""
    rows = [fresh_process(COLD.format(label=label, model=model)) for _ in range(runs)]
    medians = {key: median_ms([row[key] for row in rows]) for key in ("import", "analyzer", "first")}
    medians["whole"] = median_ms([row["import"] + row["analyzer"] + row["first"] for row in rows])
    return medians, rows[0]["q"]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="warm calls per case and model (default 30)")
    parser.add_argument("--cold", type=int, default=5, help="fresh processes per case and model (default 5)")
    args = parser.parse_args()
    print(load_line())
    print(f"warm: the same call on one analyzer, medians of {args.repeats} [ms] (closing includes the approach search)")
    print(f"{'case':28s} {'model':8s} " + " ".join(f"{s:>9s}" for s in STAGES) + "      Q [N]")
    warm_totals: dict[tuple[str, str], float] = {}
    for label in LABELS:
        for model in MODELS:
            medians, q = warm(label, model, args.repeats)
            warm_totals[label, model] = medians["total"]
            print(f"{label:28s} {model:8s} " + " ".join(f"{medians[s]:9.3f}" for s in STAGES) + f"  {q:9.6g}")
    print(f"cold: a fresh process per run, medians of {args.cold} [ms]")
    print(f"{'case':28s} {'model':8s} {'import':>9s} {'analyzer':>9s} {'1st call':>9s} {'whole':>9s}  paper Table 1")
    for label in LABELS:
        paper_ms = 1e3 * next(c for c in CASES if c.label == label).paper.time_s
        for model in MODELS:
            medians, q = cold(label, model, args.cold)
            ratio = medians["first"] / warm_totals[label, model]
            print(
                f"{label:28s} {model:8s} "
                + " ".join(f"{medians[k]:9.1f}" for k in ("import", "analyzer", "first", "whole"))
                + f"  {paper_ms:.0f} ms; first call / warm call {ratio:.1f}x; Q = {q:.6g} N"
            )


if __name__ == "__main__":
    main()
