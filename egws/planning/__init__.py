"""Grasp planning: sample candidates, evaluate them in batches over worker processes, rank them, store datasets.

Pipeline: :func:`sample_candidates` (approaches over the sphere, rolls, standoffs, offsets) ->
:func:`evaluate_batch` (one analyzer per worker, one row per candidate in a :class:`GraspTable`) ->
:meth:`GraspTable.top` / :meth:`GraspTable.to_pandas` / :meth:`GraspTable.to_arrow`, or
:func:`write_dataset` (many objects into one resumable Parquet dataset). pyarrow and Ray are imported only by the
features that need them.
"""

from .batch import evaluate_batch
from .candidates import Candidate
from .dataset import DatasetSettings, DatasetSummary, read_dataset, write_dataset
from .engines import ENGINES, Engine, EngineUnavailable, LocalEngine, RayEngine, make_engine
from .evaluate import AnalyzerSpec, evaluate_candidate, evaluate_candidates
from .sampling import fibonacci_sphere, sample_candidates
from .table import GraspTable, PyarrowMissing, concat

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
