"""The planner's worker processes under signals and odd start folders, with real subprocesses.

Each test starts ``python -m egws`` in its own session (a process group, as a terminal's job), waits for the
worker processes to appear, signals it as Ctrl-C (SIGINT to the group) or ``kill`` (SIGTERM to the parent) does,
and checks the one line, the exit status and that no process of the group is left. Every wait is bounded and
whatever is left is killed at the end.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from egws.exceptions import Interrupted

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads process groups from /proc")

ROOT = Path(__file__).resolve().parents[1]


def group(pgid: int) -> list[int]:
    """Live (not zombie) processes of the process group ``pgid``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()  # state, ppid, pgrp, ...
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry))
    return found


def wait_for(condition: object, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():  # type: ignore[operator]
            return True
        time.sleep(0.1)
    return False


@contextmanager
def egws(args: list[str], cwd: Path, code: str | None = None) -> Iterator[subprocess.Popen[str]]:
    """``python -m egws ARGS`` (or ``python -c CODE ARGS``) in a new session; the group is killed at the end."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "egws"] if code is None else [sys.executable, "-c", code]
    process = subprocess.Popen(
        [*command, *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        yield process
    finally:
        for pid in group(process.pid):
            os.kill(pid, signal.SIGKILL)
        process.wait(30)


def interrupt(process: subprocess.Popen[str], how: str) -> tuple[int, str]:
    """Once the parent and its two workers run, send Ctrl-C or SIGTERM; the exit status and stderr."""
    # parent, resource tracker, forkserver and two workers; then a moment for the workers' initializer
    assert wait_for(lambda: len(group(process.pid)) >= 5 or process.poll() is not None, 90), "no workers started"
    assert process.poll() is None, process.communicate()[1]
    time.sleep(1.0)
    if how == "ctrl-c":
        os.killpg(process.pid, signal.SIGINT)
    else:
        os.kill(process.pid, signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert wait_for(lambda: not group(process.pid), 20), f"processes left: {group(process.pid)}"
    return process.returncode, err


PLAN = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "2000", "--workers", "2", "--json"]


@pytest.mark.skipif(
    signal.getsignal(signal.SIGINT) is signal.SIG_IGN,
    reason="SIGINT is ignored in this process (started as a background job without job control), and its children "
    "inherit that: Ctrl-C cannot reach them",
)
def test_plan_interrupted_by_ctrl_c_says_one_line_and_leaves_no_process(tmp_path: Path) -> None:
    with egws(PLAN, tmp_path) as process:
        code, err = interrupt(process, "ctrl-c")
    assert code == 130, err
    assert re.fullmatch(r"egws: interrupted after \d+ of 2000 candidates; nothing written\n", err), err


def test_dataset_terminated_says_how_many_chunks_were_written(tmp_path: Path) -> None:
    """SIGTERM to the parent alone (``kill PID``): the workers, forkserver and resource tracker go too."""
    out = tmp_path / "grasps.parquet"
    args = ["dataset", "box", "--grasp", "spherical", "--samples-per-object", "2000", "--chunk-size", "4"]
    with egws([*args, "--workers", "2", "--out", str(out)], tmp_path) as process:
        code, err = interrupt(process, "term")
    assert code == 143, err
    match = re.fullmatch(rf"egws: interrupted; (\d+) chunks written to {re.escape(str(out))}, rerun to resume\n", err)
    assert match, err
    assert int(match[1]) == len(list(out.glob("part-*.parquet")))


def test_workers_start_from_a_folder_holding_egws_and_warn_once(tmp_path: Path) -> None:
    """Run from the parent of a folder named ``egws`` (the parent of a clone), on an open mesh, two workers.

    The folder shadowed the package in every worker (the forkserver runs ``python -c``, current folder first); the
    mesh warning was printed three times (the command's line and each worker's raw warning).
    """
    trimesh = pytest.importorskip("trimesh")
    (tmp_path / "egws").mkdir()
    (tmp_path / "egws" / "__init__.py").write_text("")
    mesh = trimesh.creation.box((0.06, 0.06, 0.1))
    mesh.update_faces([i for i in range(len(mesh.faces)) if i != 0])  # one triangle missing: open
    mesh.export(tmp_path / "open.stl")
    code = "import sys; sys.path.pop(0); from egws.cli import main; sys.exit(main())"  # the parent: not cwd first
    args = ["plan", "--object", "open.stl", "--grasp", "spherical", "--samples", "1", "--workers", "2", "--json"]
    with egws(args, tmp_path, code=code) as process:
        out, err = process.communicate(timeout=180)
    assert process.returncode == 0, err
    assert json.loads(out)["candidates"] == 1
    assert err.count("not watertight") == 1, err


def test_workers_keep_the_parents_environment() -> None:
    """The forkserver starts with PYTHONSAFEPATH=1; the workers and this process go back to the parent's (unset)."""
    from egws.planning.engines import worker_pool
    from egws.planning.evaluate import warm_up

    assert "PYTHONSAFEPATH" not in os.environ
    with worker_pool(2, warm_up, (None,)) as pool:
        assert pool.submit(os.getenv, "PYTHONSAFEPATH").result(timeout=120) is None
    assert "PYTHONSAFEPATH" not in os.environ


def _run_raising(first: BaseException, then: BaseException):  # noqa: ANN202
    """A command's ``run`` that raises ``first``, and ``then`` while ``first`` is being handled."""

    def run(*_: object) -> int:
        try:
            raise first
        finally:
            raise then  # noqa: B012

    return run


@pytest.mark.parametrize(
    ("first", "then", "status", "line"),
    [
        (Interrupted("interrupted after 3 of 9 candidates"), BrokenPipeError(), 130, "interrupted after 3 of 9"),
        (KeyboardInterrupt(), BrokenPipeError(), 130, "interrupted"),
    ],
)
def test_a_pipe_broken_while_ctrl_c_stops_the_workers_is_still_the_interrupt(
    first, then, status, line, monkeypatch, capsys
) -> None:
    """Ctrl-C reaches the workers too; a pipe to one that broke while the parent stopped them (a BrokenPipeError
    whose context is the interrupt) is the interrupt, 130 with its one line, not the exit 0 of a reader of stdout
    gone (``egws ... | head``)."""
    import importlib

    from egws.cli import main

    monkeypatch.setattr(importlib.import_module("egws.cli.reproduce"), "run", _run_raising(first, then))
    assert main(["reproduce"]) == status
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and line in err, err


def test_stopping_a_pool_whose_wakeup_pipe_broke_still_stops_its_workers() -> None:
    """``stop_pool`` terminates every worker even when the executor's shutdown raises an OSError (its manager
    thread closed the wake-up pipe after seeing a worker die)."""
    from egws.planning.engines import stop_pool

    class Worker:
        def __init__(self) -> None:
            self.calls: list[str] = []

        def terminate(self) -> None:
            self.calls.append("terminate")

        def join(self, _timeout: float | None = None) -> None:
            self.calls.append("join")

        def is_alive(self) -> bool:
            return False

    class Pool:
        def __init__(self) -> None:
            self._processes = {1: Worker(), 2: Worker()}

        def shutdown(self, **_: object) -> None:
            raise BrokenPipeError("the wake-up pipe is closed")

    pool = Pool()
    workers = list(pool._processes.values())
    stop_pool(pool)  # type: ignore[arg-type]
    assert [w.calls for w in workers] == [["terminate", "join"]] * 2
