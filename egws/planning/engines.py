r"""Engines that run the chunks of a batch: ``"local"`` worker processes (the default) or a Ray cluster.

An engine maps :func:`~egws.planning.evaluate.evaluate_chunk` over chunks of candidates and yields the chunks'
tables in submission order, with at most a few chunks per worker in flight, so memory stays flat however many
candidates there are. Engines are looked up by name in :data:`ENGINES`; Ray is imported only by its engine.
"""

from __future__ import annotations

import math
import multiprocessing
import multiprocessing.forkserver
import os
import socket
import warnings
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any
from urllib.parse import urlsplit

from ..exceptions import EgwsError, EgwsWarning, InvalidInput
from .candidates import Candidate
from .evaluate import AnalyzerSpec, evaluate_chunk, warm_up
from .table import GraspTable

#: Chunks kept in flight per worker (enough to hide the hand-off, few enough to keep memory flat).
IN_FLIGHT_PER_WORKER = 2

#: Modules the forkserver imports before it forks any worker, so the workers start with them (copy-on-write)
#: instead of each importing them again: the batch task, the analyzer (pinocchio, coal) and the exact-cone backend
#: (Clarabel, scipy.sparse). Not trimesh: plain OBJ objects (the shipped ones) are read without it. A module that is
#: missing is skipped by the forkserver.
FORKSERVER_PRELOAD = ("egws.planning.evaluate", "egws.analyzer", "egws.backends.conic")

#: Seconds to wait for a Ray address to accept a connection.
DEFAULT_TIMEOUT = 10.0


class EngineUnavailable(InvalidInput):
    """An engine cannot run here: its package is missing or its cluster does not answer (bad input: exit 2)."""


class Engine(ABC):
    """Runs :func:`~egws.planning.evaluate.evaluate_chunk` over chunks; a context manager that frees its workers.

    Parameters
    ----------
    workers
        Worker processes (``None``: one per CPU).
    """

    name: str = ""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise InvalidInput(f"workers must be an integer >= 1, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1

    def map(self, tasks: Iterable[tuple[AnalyzerSpec, Sequence[Candidate]]]) -> Iterator[GraspTable]:
        """The table of every ``(spec, chunk)`` task, in order, with a bounded number of chunks in flight."""
        pending: deque[Any] = deque()
        window = IN_FLIGHT_PER_WORKER * self.workers
        for spec, chunk in tasks:
            pending.append(self.submit(spec, list(chunk)))
            if len(pending) >= window:
                yield self.result(pending.popleft())
        while pending:
            yield self.result(pending.popleft())

    @abstractmethod
    def submit(self, spec: AnalyzerSpec, chunk: list[Candidate]) -> Any:
        """Start evaluating one chunk; returns a handle for :meth:`result`."""

    @abstractmethod
    def result(self, handle: Any) -> GraspTable:
        """Wait for a chunk's table."""

    @abstractmethod
    def close(self) -> None:
        """Free the workers (idempotent)."""

    def abort(self) -> None:
        """Stop at once, dropping the chunks in flight (after an interrupt or an error); default :meth:`close`."""
        self.close()

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> None:
        if kind is None:
            self.close()
        else:  # an interrupt or an error: waiting for the chunks in flight could take minutes
            self.abort()


class LocalEngine(Engine):
    """Worker processes on this machine (:class:`concurrent.futures.ProcessPoolExecutor`); no server to start.

    One worker evaluates in the calling process. More start with the ``forkserver`` context where the platform
    has it (the server imports egws once and forks each worker from it), else ``spawn``; never ``fork``, which
    would copy the parent's threads and solver state. Each worker builds its analyzer once (process initializer).

    Parameters
    ----------
    workers
        Worker processes (``None``: one per CPU).
    address, timeout
        Accepted for a uniform signature; an address is refused (it is for :class:`RayEngine`).
    context
        ``"forkserver"`` or ``"spawn"`` (``None``: forkserver where available).
    """

    name = "local"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        context: str | None = None,
    ) -> None:
        super().__init__(workers)
        self.workers = capped_workers(workers)
        if address:
            raise InvalidInput(f"an address is for the ray engine, not the local one (got {address!r})")
        self.context = check_context(context)
        self._pool: ProcessPoolExecutor | None = None

    def submit(self, spec: AnalyzerSpec, chunk: list[Candidate]) -> Any:
        """Run in this process (one worker) or hand the chunk to the pool."""
        if self.workers == 1:
            return evaluate_chunk(spec, chunk)
        if self._pool is None:
            self._pool = process_pool(self.workers, self.context, warm_up, (spec,))
        return self._pool.submit(evaluate_chunk, spec, chunk)

    def result(self, handle: Any) -> GraspTable:
        """The table itself, or the future's result."""
        if not isinstance(handle, Future):
            done: GraspTable = handle  # evaluated in this process (one worker)
            return done
        try:
            table: GraspTable = handle.result()
        except BrokenProcessPool as exn:
            raise EgwsError(
                "a worker process died (out of memory, or a script that starts workers outside "
                "`if __name__ == '__main__':`)"
            ) from exn
        return table

    def close(self) -> None:
        """Shut the pool down, cancelling chunks not started."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """Terminate the workers now (:func:`stop_pool`): no chunk is waited for, no process is left."""
        pool, self._pool = self._pool, None
        if pool is not None:
            stop_pool(pool)


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def capped_workers(workers: int | None) -> int:
    """``workers`` (``None``: one per CPU), at most :func:`available_cpus`, with a warning when it is capped.

    More processes than CPUs only share the same cores: each builds its own analyzer (memory) and the batch is
    slower, never faster.
    """
    cpus = available_cpus()
    if workers is None:
        return cpus
    if workers > cpus:
        warnings.warn(
            f"--workers {workers} is more than the {cpus} CPUs here: using {cpus} worker processes",
            EgwsWarning,
            stacklevel=3,
        )
        return cpus
    return workers


def check_context(context: str | None) -> str:
    """The start method: ``context``, or ``"forkserver"`` where available, else ``"spawn"`` (never ``"fork"``)."""
    methods = multiprocessing.get_all_start_methods()
    chosen = context or ("forkserver" if "forkserver" in methods else "spawn")
    if chosen not in ("forkserver", "spawn") or chosen not in methods:
        raise InvalidInput(f"context must be forkserver or spawn (available here: {', '.join(methods)})")
    return chosen


@contextmanager
def _safe_path() -> Iterator[None]:
    """``PYTHONSAFEPATH=1`` in the environment for the duration (Python >= 3.11 then puts no folder first)."""
    old = os.environ.get("PYTHONSAFEPATH")
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["PYTHONSAFEPATH"]
        else:
            os.environ["PYTHONSAFEPATH"] = old


def process_pool(
    workers: int, context: str | None, initializer: Callable[..., None], initargs: tuple[Any, ...]
) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes started with ``context`` (:func:`check_context`) and ``initializer``.

    The forkserver is started here with ``PYTHONSAFEPATH=1``: it runs ``python -c``, which would put the current
    folder first on its ``sys.path``, and it imports egws before it forks any worker, so a folder named ``egws``
    in the current folder (the parent of a clone) would shadow the installed package in every worker (Python
    3.11 and 3.12 ignore the parent's ``sys.path`` there). Each worker then restores the parent's environment.
    The forkserver imports :data:`FORKSERVER_PRELOAD` once for every worker.
    """
    ctx = multiprocessing.get_context(check_context(context))
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload(list(FORKSERVER_PRELOAD))
        with _safe_path():
            multiprocessing.forkserver.ensure_running()
    start = (os.environ.get("PYTHONSAFEPATH"), initializer, initargs)
    return ProcessPoolExecutor(workers, mp_context=ctx, initializer=_start_worker, initargs=start)


def _start_worker(safe_path: str | None, initializer: Callable[..., None], initargs: tuple[Any, ...]) -> None:
    """Worker initializer: the parent's ``PYTHONSAFEPATH`` (``None``: unset), then ``initializer(*initargs)``."""
    if safe_path is None:
        os.environ.pop("PYTHONSAFEPATH", None)
    else:
        os.environ["PYTHONSAFEPATH"] = safe_path
    initializer(*initargs)


@contextmanager
def worker_pool(
    workers: int, initializer: Callable[..., None], initargs: tuple[Any, ...], context: str | None = None
) -> Iterator[ProcessPoolExecutor]:
    """:func:`process_pool` as a context: shut down at the end, its workers terminated on an error or Ctrl-C."""
    pool = process_pool(workers, context, initializer, initargs)
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def stop_pool(pool: ProcessPoolExecutor, grace: float = 5.0) -> None:
    """Cancel what has not started and terminate every worker (SIGTERM, then SIGKILL after ``grace`` [s]).

    ``ProcessPoolExecutor.shutdown`` would wait for the chunks in flight; its worker processes are read from the
    executor's ``_processes`` (Python 3.11 to 3.13 have no public way to stop running workers).
    """
    processes = list(pool._processes.values())
    try:
        pool.shutdown(wait=False, cancel_futures=True)
    except OSError:  # the pool's wake-up pipe closed under it (its manager saw a worker die): terminate them anyway
        pass
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(grace)
        if process.is_alive():
            process.kill()
            process.join()


class RayEngine(Engine):
    """The same chunks as Ray tasks, on an existing cluster or on a local one bound to 127.0.0.1.

    Parameters
    ----------
    workers
        CPUs of the local instance and chunks in flight (``None``: one per CPU).
    address
        An existing cluster (``host:port`` of its GCS, or ``ray://host:port`` for Ray Client); ``None`` starts
        a local instance on the loopback interface, without dashboard, and stops it on :meth:`close`.
    timeout
        Seconds the address has to accept a TCP connection.

    Raises
    ------
    EngineUnavailable
        Ray is not installed, or nothing answers at ``address`` within ``timeout``.
    """

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None, timeout: float = DEFAULT_TIMEOUT):
        super().__init__(workers)
        self._ray = import_ray()
        self._started = False
        if not self._ray.is_initialized():
            if address:
                check_address(address, timeout)
                self._ray.init(address=address, log_to_driver=False)
            else:
                self._ray.init(
                    address="local",
                    num_cpus=self.workers,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                    object_store_memory=80 * 1024**2,
                    log_to_driver=False,
                )
            self._started = True
        self._task = self._ray.remote(num_cpus=1)(evaluate_chunk)

    def submit(self, spec: AnalyzerSpec, chunk: list[Candidate]) -> Any:
        """Submit one Ray task."""
        return self._task.remote(spec, chunk)

    def result(self, handle: Any) -> GraspTable:
        """``ray.get`` of the task, its failure re-raised as an :class:`EgwsError`."""
        try:
            table: GraspTable = self._ray.get(handle)
        except self._ray.exceptions.RayTaskError as exn:  # the task's own exception, as the local engine raises it
            cause = exn.cause
            if isinstance(cause, EgwsError):
                raise cause from exn
            raise EgwsError(f"a Ray task failed: {type(cause).__name__}: {cause}") from exn
        except self._ray.exceptions.RayError as exn:
            raise EgwsError(f"a Ray task failed: {str(exn).splitlines()[-1]}") from exn
        return table

    def close(self) -> None:
        """Stop the local instance this engine started."""
        if self._started:
            self._ray.shutdown()
            self._started = False


def import_ray() -> Any:
    """The ray module, imported on first use."""
    try:
        import ray
    except ImportError as exn:
        raise EngineUnavailable("the ray engine needs Ray: pip install 'ray[default]'") from exn
    return ray


def check_address(address: str, timeout: float = DEFAULT_TIMEOUT) -> None:
    """Raise :class:`EngineUnavailable` unless ``host:port`` (or ``ray://host:port``) accepts a TCP connection."""
    if address == "auto":
        return
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError as exn:
        raise InvalidInput(f"Ray address must be host:port, got {address!r}") from exn
    if not host or port is None:
        raise InvalidInput(f"Ray address must be host:port, got {address!r}")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exn:
        raise EngineUnavailable(f"no Ray cluster answers at {address} within {timeout:g} s ({exn})") from exn


#: Engines by name; ``make_engine`` builds one.
ENGINES: dict[str, Callable[..., Engine]] = {"local": LocalEngine, "ray": RayEngine}


def make_engine(
    name: str = "local", workers: int | None = None, address: str | None = None, timeout: float = DEFAULT_TIMEOUT
) -> Engine:
    """The engine called ``name`` (:data:`ENGINES`) with ``workers`` processes.

    Raises
    ------
    InvalidInput
        An unknown engine, or an address for an engine that does not take one.
    EngineUnavailable
        See :class:`RayEngine`.
    """
    if name not in ENGINES:
        raise InvalidInput(f"unknown engine {name!r}; available: {', '.join(ENGINES)}")
    return ENGINES[name](workers=workers, address=address, timeout=timeout)


def chunk_size(count: int, workers: int, largest: int = 64) -> int:
    """Candidates per chunk: about four chunks per worker, between 1 and ``largest``."""
    return max(1, min(largest, math.ceil(count / (4 * workers))))
