"""Start-up of the ``egws`` command against the interpreter's: every ``--help``, a one-candidate plan, an evaluation.

The unit is the wall time of ``python -c "import numpy"`` (the least any egws command pays). Each run of a
command is paired with a run of the unit just before it, so that a shared machine's drifting load stretches both:
every figure is the median over ``--runs`` fresh processes and the ratio the median of the runs' ratios.

- ``egws --help`` and ``egws COMMAND --help`` for every command: target under 3x.
- ``egws plan --object box --samples 1`` with one worker, and with two: target under 12x.
- The planner's fixed start-up: the whole command's time minus its candidates over the marginal rate,
  :math:`t(N) - N (t(N) - t(1)) / (N - 1)` from runs with 1 and N candidates (one worker), each run measured in
  units of the run of the unit before it (the median of the runs' fixed start-ups in those units): target under 12x.
- ``egws evaluate --object cup --grasp spherical``, for scale.

Commands run as ``python -m egws`` with this interpreter and this checkout first on ``PYTHONPATH``. The checkout's
modules are byte-compiled first (``compileall``), as ``pip install`` does and as Python itself does on a first run:
an environment with ``PYTHONDONTWRITEBYTECODE=1`` would otherwise compile about a hundred egws modules from source at
every start, which no installed copy pays. ``--source`` times that case instead (the checkout's ``__pycache__``
folders removed, ``PYTHONDONTWRITEBYTECODE=1``). Prints medians and ratios measured in this run; asserts nothing
about time.

Run: python benchmarks/bench_startup.py [--runs N] [--candidates N] [--source]
"""

from __future__ import annotations

import argparse
import compileall
import os
import shutil
import statistics
import sys
from collections.abc import Sequence

from _timing import REPO, load_line, wall_of

from egws.cli import COMMANDS

HELP_TARGET = 3.0
PLAN_TARGET = 12.0
PLAN = ("plan", "--object", "box", "--grasp", "pinch", "--seed", "1", "--json")


UNIT = (sys.executable, "-c", "import numpy")


def paired(command: Sequence[str], runs: int) -> tuple[list[float], list[float]]:
    """Wall times [s] of ``runs`` fresh runs of ``command`` and their ratios to the unit, each run timed right after
    a run of :data:`UNIT`."""
    times, ratios = [], []
    for _ in range(runs):
        unit = wall_of(UNIT)
        seconds = wall_of(command, timeout=900.0)
        times.append(seconds)
        ratios.append(seconds / unit)
    return times, ratios


def medians(runs: tuple[list[float], list[float]]) -> tuple[float, float]:
    """Median wall time [s] and median ratio of :func:`paired` runs."""
    return statistics.median(runs[0]), statistics.median(runs[1])


def fixed_startup(one: tuple[list[float], list[float]], many: tuple[list[float], list[float]], n: int) -> float:
    r"""Median over the runs of the fixed start-up in units, :math:`r_1 - (r_N - r_1) / (N - 1)`, :math:`r` a run's
    ratio to the unit (the time formula :math:`t(N) - N (t(N) - t(1)) / (N - 1)` in units of the unit's run)."""
    return statistics.median(r1 - (rn - r1) / (n - 1) for r1, rn in zip(one[1], many[1], strict=True))


def prepare_bytecode(source: bool) -> str:
    """Byte-compile the checkout's egws modules, or (``source``) remove their bytecode and write none; says which."""
    package = REPO / "egws"
    if source:
        for folder in package.rglob("__pycache__"):
            shutil.rmtree(folder)
        os.environ["PYTHONDONTWRITEBYTECODE"] = "1"  # the children inherit it (_timing.child_env)
        return "bytecode: none (--source: every start compiles the egws modules from source)"
    compileall.compile_dir(str(package), quiet=1)
    return "bytecode: the egws modules compiled first (compileall), as an installed copy has them"


def egws(*args: str) -> list[str]:
    return [sys.executable, "-m", "egws", *args]


def line(label: str, seconds: float, ratio: float, target: float | None) -> str:
    verdict = "" if target is None else f"  (target < {target:.0f}x: {'met' if ratio < target else 'MISSED'})"
    return f"  {label:44s} {1e3 * seconds:8.0f} ms  {ratio:5.2f}x{verdict}"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per command (default 5)")
    parser.add_argument("--candidates", type=int, default=33, help="N of the marginal rate (default 33)")
    parser.add_argument("--source", action="store_true", help="time the egws modules compiled from source each start")
    args = parser.parse_args()
    print(load_line())
    print(prepare_bytecode(args.source))
    unit = statistics.median(wall_of(UNIT) for _ in range(args.runs))
    print(f"unit: python -c 'import numpy' {1e3 * unit:.0f} ms (median of {args.runs}); ratios to the run before each")
    print("help:")
    helps = {"egws --help": medians(paired(egws("--help"), args.runs))}
    for name in COMMANDS:
        helps[f"egws {name} --help"] = medians(paired(egws(name, "--help"), args.runs))
    for label, (seconds, ratio) in helps.items():
        print(line(label, seconds, ratio, HELP_TARGET))
    print(f"  slowest help {max(r for _, r in helps.values()):.2f}x (target < {HELP_TARGET:.0f}x)")
    print("plan and evaluate:")
    one = paired(egws(*PLAN, "--samples", "1", "--workers", "1"), args.runs)
    two = paired(egws(*PLAN, "--samples", "1", "--workers", "2"), args.runs)
    many = paired(egws(*PLAN, "--samples", str(args.candidates), "--workers", "1"), args.runs)
    evaluate = paired(egws("evaluate", "--object", "cup", "--grasp", "spherical"), args.runs)
    t_one, t_many = statistics.median(one[0]), statistics.median(many[0])
    marginal = (t_many - t_one) / (args.candidates - 1)  # [s] per candidate
    print(line("egws plan --samples 1 --workers 1", *medians(one), PLAN_TARGET))
    print(line("egws plan --samples 1 --workers 2", *medians(two), PLAN_TARGET))
    print(line(f"egws plan --samples {args.candidates} --workers 1", *medians(many), None))
    print(f"  marginal cost {1e3 * marginal:.1f} ms per candidate ({1.0 / marginal:.0f} candidates/s on one worker)")
    fixed = t_many - args.candidates * marginal
    print(
        line(
            "planner fixed start-up (t(N) - N x marginal)",
            fixed,
            fixed_startup(one, many, args.candidates),
            PLAN_TARGET,
        )
    )
    print(line("egws evaluate --object cup --grasp spherical", *medians(evaluate), None))


if __name__ == "__main__":
    main()
