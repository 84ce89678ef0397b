r"""Refine the best rows of a batch: the analytic-gradient ascent of :mod:`egws.explain.refine`, in the workers.

:func:`refine_top` takes the ``count`` force-closure rows of highest Q, evaluates their candidates again with
``refine`` steps of :func:`~egws.explain.refine.refine_pose` (the spec's ``refine`` field, run by each worker
after the closing), and puts the refined rows in place of the originals: same candidate ids, the refined palm
pose, configuration and Q (never lower: a step is taken only when the re-closed Q is larger).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..exceptions import InvalidInput
from .batch import Progress, run_batch
from .candidates import Candidate
from .engines import Engine
from .evaluate import AnalyzerSpec
from .table import COLUMNS, GraspTable


def best_closures(table: GraspTable, count: int) -> np.ndarray:
    """Row indices of the ``count`` force-closure rows of highest Q (the table's ranking), shape (<= count,)."""
    order = table.ranking()
    return np.asarray(order[np.asarray(table["force_closure"])[order]][:count])


def refine_top(
    spec: AnalyzerSpec,
    table: GraspTable,
    candidates: Sequence[Candidate],
    count: int,
    steps: int = 5,
    *,
    engine: str | Engine = "local",
    workers: int | None = None,
    progress: Progress | None = None,
) -> GraspTable:
    """The table with its ``count`` best force-closure rows refined by ``steps`` steps each (see the module).

    Raises
    ------
    InvalidInput
        ``count`` or ``steps`` below 1, or a row whose candidate is not in ``candidates``.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidInput(f"refine count must be an integer >= 1, got {count!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise InvalidInput(f"refine steps must be an integer >= 1, got {steps!r}")
    rows = best_closures(table, count)
    if rows.size == 0:
        return table
    by_id = {c.id: c for c in candidates}
    missing = [str(table.candidate_id[r]) for r in rows if str(table.candidate_id[r]) not in by_id]
    if missing:
        raise InvalidInput(f"rows without their candidate: {', '.join(missing)}")
    chosen = [by_id[str(table.candidate_id[r])] for r in rows]
    refined = run_batch(replace(spec, refine=steps), chosen, engine=engine, workers=workers, progress=progress)
    return replace_rows(table, rows, refined)


def replace_rows(table: GraspTable, rows: np.ndarray, other: GraspTable) -> GraspTable:
    """``table`` with rows ``rows`` replaced by the rows of ``other`` (same hand, same order)."""
    columns = {name: np.array(table[name]) for name in COLUMNS}
    for name in COLUMNS:
        if columns[name].dtype.kind == "U":
            width = max(columns[name].dtype.itemsize, np.asarray(other[name]).dtype.itemsize) // 4
            columns[name] = columns[name].astype(f"U{max(width, 1)}")
        columns[name][rows] = other[name]
    return GraspTable(columns, table.joint_names, {**table.metadata, "refined_rows": int(len(rows))})
