"""Hands benchmark: the force-closure fraction of each registered hand's default preshapes on the shipped objects.

What ``egws plan --hand NAME --object OBJ`` samples without ``--grasp`` (the hand's default preshapes,
:attr:`egws.hand.Hand.default_preshapes`: ones that close): ``--candidates`` candidates per hand and object (default
300, split evenly over the preshapes; ``egws plan``'s default guided sampling, or ``--sampler lattice``, seed 0, the
CLI's default standoff),
evaluated in this process with the default analyzer (coupled force model, friction 0.5). Prints, per hand and
object, the force-closure fraction and the median time per candidate (its ``t_total``); per hand, the fraction over
every object and per preshape. Target (issue 22): at least 10 % per hand.

    python benchmarks/bench_hands.py
    python benchmarks/bench_hands.py --hands panda --objects box,cup --candidates 120
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from egws.analyzer import GraspAnalyzer
from egws.hand.registry import HANDS, load_hand
from egws.objects import PAPER_OBJECTS, object_path
from egws.planning import evaluate_candidates, sample_candidates


def run_hand(name: str, objects: list[str], candidates: int, sampler: str = "guided") -> tuple[int, int]:
    """Print one hand's rows; return its force closures and candidates over every object."""
    hand = load_hand(name)
    preshapes = hand.default_preshapes
    per = max(1, candidates // len(preshapes))
    print(
        f"{name}: default preshapes {', '.join(preshapes)}, palm axis {hand.palm_axis} of {hand.palm_frame!r}, "
        f"{sampler} sampling"
    )
    closures, total = 0, 0
    by_preshape: dict[str, list[int]] = {p: [0, 0] for p in preshapes}
    for obj in objects:
        analyzer = GraspAnalyzer(hand, object_path(obj))
        guided = {"scene": analyzer.scene, "friction": analyzer.friction} if sampler == "guided" else {}
        batch = sample_candidates(per, preshapes, seed=0, sampler=sampler, **guided)
        columns = evaluate_candidates(analyzer, batch).columns
        median = float(np.median(np.asarray(columns["t_total"], dtype=float)))
        fc = np.asarray(columns["force_closure"], dtype=bool)
        shapes = np.asarray(columns["preshape"])
        for p in preshapes:
            by_preshape[p][0] += int(fc[shapes == p].sum())
            by_preshape[p][1] += int((shapes == p).sum())
        closures, total = closures + int(fc.sum()), total + len(fc)
        print(
            f"  {obj:10s} force closure {int(fc.sum()):4d} / {len(fc):4d} = {fc.mean():6.1%}"
            f"   (median {1e3 * median:.1f} ms per candidate)"
        )
    shares = ", ".join(f"{p} {k} / {n} = {k / n:.1%}" for p, (k, n) in by_preshape.items())
    print(f"  {'all':10s} force closure {closures:4d} / {total:4d} = {closures / total:6.1%}   by preshape: {shares}")
    return closures, total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hands", default=",".join(HANDS), help="comma-separated hand names (default: all)")
    parser.add_argument("--objects", default=",".join(PAPER_OBJECTS), help="comma-separated shipped objects")
    parser.add_argument("--candidates", type=int, default=300, help="candidates per hand and object (default 300)")
    parser.add_argument(
        "--sampler", choices=("lattice", "guided"), default="guided", help="egws plan --sampler (default guided)"
    )
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; {args.candidates} candidates per hand and object")
    results = {}
    for name in args.hands.split(","):
        results[name] = run_hand(name, args.objects.split(","), args.candidates, args.sampler)
    print("summary (target >= 10 % per hand):")
    for name, (closures, total) in results.items():
        verdict = "meets" if closures >= 0.1 * total else "misses"
        print(f"  {name:8s} {closures:4d} / {total:4d} = {closures / total:6.1%}  {verdict} the 10 % target")


if __name__ == "__main__":
    main()
