"""Grasp planning: sample candidates, evaluate them in batches over worker processes, rank them, store datasets.

Pipeline: :func:`sample_candidates` (approaches over the sphere, rolls, standoffs, offsets) ->
:func:`evaluate_batch` (one analyzer per worker, one row per candidate in a :class:`GraspTable`) ->
:meth:`GraspTable.top` / :meth:`GraspTable.to_pandas` / :meth:`GraspTable.to_arrow`, or
:func:`write_dataset` (many objects into one resumable Parquet dataset). pyarrow and Ray are imported only by the
features that need them. The names below are imported on first use, so that ``egws plan --help`` (which reads
the samplers' names) loads no engine, table or dataset code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

__all__ = [
    "ENGINES",
    "AnalyzerSpec",
    "Candidate",
    "DatasetSettings",
    "DatasetSummary",
    "Engine",
    "EngineUnavailable",
    "GraspTable",
    "LocalEngine",
    "PyarrowMissing",
    "RayEngine",
    "concat",
    "evaluate_batch",
    "evaluate_candidate",
    "evaluate_candidates",
    "fibonacci_sphere",
    "make_engine",
    "read_dataset",
    "sample_candidates",
    "write_dataset",
]

#: Public name -> module that defines it.
_EXPORTS: dict[str, str] = {
    "evaluate_batch": "egws.planning.batch",
    "Candidate": "egws.planning.candidates",
    "DatasetSettings": "egws.planning.dataset",
    "DatasetSummary": "egws.planning.dataset",
    "read_dataset": "egws.planning.dataset",
    "write_dataset": "egws.planning.dataset",
    "ENGINES": "egws.planning.engines",
    "Engine": "egws.planning.engines",
    "EngineUnavailable": "egws.planning.engines",
    "LocalEngine": "egws.planning.engines",
    "RayEngine": "egws.planning.engines",
    "make_engine": "egws.planning.engines",
    "AnalyzerSpec": "egws.planning.evaluate",
    "evaluate_candidate": "egws.planning.evaluate",
    "evaluate_candidates": "egws.planning.evaluate",
    "fibonacci_sphere": "egws.planning.sampling",
    "sample_candidates": "egws.planning.sampling",
    "GraspTable": "egws.planning.table",
    "PyarrowMissing": "egws.planning.table",
    "concat": "egws.planning.table",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:  # the names as a type checker and an IDE see them
    from .batch import evaluate_batch
    from .candidates import Candidate
    from .dataset import DatasetSettings, DatasetSummary, read_dataset, write_dataset
    from .engines import ENGINES, Engine, EngineUnavailable, LocalEngine, RayEngine, make_engine
    from .evaluate import AnalyzerSpec, evaluate_candidate, evaluate_candidates
    from .sampling import fibonacci_sphere, sample_candidates
    from .table import GraspTable, PyarrowMissing, concat
