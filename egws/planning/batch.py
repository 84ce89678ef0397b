r"""Evaluate many candidates in one call: one analyzer per worker process, one row per candidate, in input order.

Everything that depends only on the hand and the object (hand model, collision model, the object's TWS and its
pruning, the compiled force-bound problem) is built once per worker and reused for every candidate it gets. The
rows depend only on the candidates and the settings, never on the worker count or the chunking: each candidate is
evaluated on its own by an analyzer built from the same spec.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import Any

from ..exceptions import Interrupted, InvalidInput
from ..settings import Settings
from .candidates import Candidate
from .engines import DEFAULT_TIMEOUT, Engine, chunk_size, make_engine
from .evaluate import AnalyzerSpec, analyzer_for
from .table import GraspTable, concat

#: ``progress(done, total)``: called after each chunk with the candidates done so far and the total.
Progress = Callable[[int, int], None]


def evaluate_batch(
    hand: str | Path,
    object: str | Path,
    candidates: Sequence[Candidate],
    settings: Settings | None = None,
    *,
    engine: str | Engine = "local",
    workers: int | None = None,
    address: str | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    progress: Progress | None = None,
    **options: Any,
) -> GraspTable:
    r"""Close and evaluate every candidate on the object; one row per candidate, failures included.

    Parameters
    ----------
    hand
        Hand name (``"barrett"``, ``"allegro"``, any :data:`egws.hand.registry.HANDS` key) or a hand file: the
        workers rebuild the hand from it.
    object
        Shipped object name (``"box"``, ``"cylinder"``, ``"cup"``, ``"arbitrary"``) or a mesh path.
    candidates
        The candidates (:func:`~egws.planning.sample_candidates`, or :class:`~egws.planning.Candidate` values).
    settings
        The analyzer's :class:`~egws.settings.Settings` (default ``Settings()``); its ``hand`` is replaced by
        ``hand``. ``gravity`` also computes each grasp's allowable mass against gravity along -z [kg].
    engine
        ``"local"`` (worker processes on this machine) or ``"ray"`` (:data:`~egws.planning.engines.ENGINES`), or
        a running :class:`~egws.planning.Engine` to reuse across calls (its workers and their analyzers stay up;
        the caller closes it).
    workers
        Worker processes (``None``: one per CPU; 1: this process); ignored with a running engine.
    address, timeout
        Ray cluster address and how long it has to answer [s] (ray engine only).
    progress
        Called after each chunk with (candidates done, total).
    **options
        Fields of :class:`~egws.settings.Settings` replacing those of ``settings`` (``force_model="paper"``...).

    Returns
    -------
    GraspTable
        One row per candidate in the order given: Q [N], status and reason, pose, joint positions, weakest
        facet and direction, allowable mass, timings. The same rows whatever ``workers`` and ``engine``.

    Raises
    ------
    InvalidInput
        Unknown hand, object, preshape or engine, or bad settings (checked once, before any worker starts).
    EngineUnavailable
        The ray engine without Ray, or a cluster that does not answer.
    """
    chosen = (settings or Settings()).replace(hand=str(hand), **options)
    spec = AnalyzerSpec.of(chosen, object)
    return run_batch(
        spec, candidates, engine=engine, workers=workers, address=address, timeout=timeout, progress=progress
    )


def run_batch(
    spec: AnalyzerSpec,
    candidates: Sequence[Candidate],
    *,
    engine: str | Engine = "local",
    workers: int | None = None,
    address: str | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    progress: Progress | None = None,
) -> GraspTable:
    """:func:`evaluate_batch` for an :class:`~egws.planning.AnalyzerSpec` (same rows, same errors).

    Ctrl-C (or SIGTERM under the ``egws`` command) stops the workers at once and raises
    :class:`~egws.exceptions.Interrupted` (a ``KeyboardInterrupt``) saying how many candidates were done.
    """
    items = list(candidates)
    if not items:
        raise InvalidInput("candidates must hold at least one candidate")
    check_preshapes(spec, (c.preshape for c in items))
    if isinstance(workers, int) and not isinstance(workers, bool) and workers > len(items):
        workers = len(items)  # a worker without a candidate would only pay its start-up
    runner: AbstractContextManager[Engine] = (
        nullcontext(engine) if isinstance(engine, Engine) else make_engine(engine, workers, address, timeout)
    )
    tables = []
    done = 0
    try:
        with runner as running:
            size = chunk_size(len(items), running.workers)
            for table in running.map((spec, chunk) for chunk in _chunks(items, size)):
                tables.append(table)
                done += len(table)
                if progress is not None:
                    progress(done, len(items))
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted after {done} of {len(items)} candidates; nothing written") from None
    return concat(tables)


def check_preshapes(spec: AnalyzerSpec, preshapes: Iterable[str]) -> None:
    """Build the analyzer of ``spec`` in this process and resolve every preshape: bad input fails here, once.

    Raises
    ------
    InvalidInput
        An unknown hand, object or preshape, or bad analyzer settings.
    """
    scene = analyzer_for(spec).scene
    for name in dict.fromkeys(preshapes):
        scene.start_configuration(name)


def _chunks(items: Sequence[Candidate], size: int) -> Iterator[Sequence[Candidate]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]
