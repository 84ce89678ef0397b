"""Timing helpers shared by the benchmarks: medians, fresh-process (cold) runs, the machine's load."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def median_ms(values: Sequence[float]) -> float:
    """Median of times in seconds, in milliseconds."""
    return 1e3 * statistics.median(values)


def timed(run: Callable[[], Any]) -> tuple[float, Any]:
    """(seconds, result) of one call."""
    start = time.perf_counter()
    result = run()
    return time.perf_counter() - start, result


def child_env() -> dict[str, str]:
    """This environment with the checkout first on PYTHONPATH, so that a child process imports the same egws."""
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


def fresh_process(code: str, timeout: float = 600.0) -> dict[str, Any]:
    """Run ``code`` in a new interpreter (nothing imported, nothing cached) and return the JSON object it prints
    on its last line of stdout."""
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=child_env(), timeout=timeout, cwd=REPO
    )
    if run.returncode != 0:
        raise RuntimeError(f"the child process failed:\n{run.stderr.strip()}")
    result: dict[str, Any] = json.loads(run.stdout.strip().splitlines()[-1])
    return result


def wall_of(command: Sequence[str], timeout: float = 600.0) -> float:
    """Wall time [s] of a command run to completion (its output discarded); it must exit 0."""
    start = time.perf_counter()
    subprocess.run(
        list(command),
        check=True,
        env=child_env(),
        cwd=REPO,
        timeout=timeout,
        capture_output=True,
        stdin=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def load_line() -> str:
    """The load average against the core count: a shared machine's times spread."""
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (the machine may be shared)"
