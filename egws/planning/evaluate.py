r"""One process's share of a batch: a picklable recipe for the analyzer, built once per process, and its rows.

A worker receives an :class:`AnalyzerSpec` (names, paths and numbers only, so it pickles in a few hundred bytes)
and a list of candidates; it builds the :class:`~egws.analyzer.GraspAnalyzer` once (hand model, object, its
collision model and TWS) and keeps it for every later chunk of the same spec, then closes and evaluates each
candidate. Whatever goes wrong with one candidate becomes its row's ``status`` and ``reason``.
"""

from __future__ import annotations

import signal
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import single_threaded_blas
from ..exceptions import EgwsError, InvalidInput
from ..settings import Settings
from .candidates import ID_LENGTH, Candidate
from .table import COLUMNS, WIDTHS, GraspTable, egws_version

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..evaluation import GraspQuality

#: Analyzers kept per process (one per object of a dataset, the oldest dropped first).
CACHE_SIZE = 4

_CACHE: dict[AnalyzerSpec, GraspAnalyzer] = {}

#: Whether this process is a worker started by :func:`warm_up` (the analyzers' build warnings are the parent's).
_WORKER = {"quiet": False}


@dataclass(frozen=True)
class AnalyzerSpec(Settings):
    """Everything a worker needs to rebuild the analyzer: the :class:`~egws.settings.Settings` and the object.

    Attributes
    ----------
    object
        A shipped object name (:data:`egws.objects.PAPER_OBJECTS`) or a mesh path.
    hold
        Also compute each row's hold-test capacity (the ``hold_capacity`` column: the smallest force held along the
        six axes, :func:`egws.simulate.hold.hold_capacities`; a few milliseconds per force-closure grasp).
    refine
        Steps of :func:`egws.explain.refine.refine_pose` run on every force-closure grasp before its row is
        filled (0: none); the row then holds the refined pose and its evaluation
        (:func:`egws.planning.refining.refine_top` asks it for the best rows only).
    """

    object: str = "box"
    hold: bool = False
    refine: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "object", str(self.object))

    @classmethod
    def of(cls, settings: Settings, obj: str | Path) -> AnalyzerSpec:
        """The recipe of ``settings`` (their :class:`~egws.settings.Settings` fields) on the object ``obj``."""
        return cls.from_settings(settings, object=str(obj))

    def object_path(self) -> Path:
        """Path of the mesh: the shipped file of a paper object, or the path given.

        Raises
        ------
        InvalidInput
            Neither a shipped name nor an existing file.
        """
        from ..objects import PAPER_OBJECTS, object_path

        if self.object in PAPER_OBJECTS:
            return object_path(self.object)
        path = Path(self.object)
        if not path.is_file():
            known = ", ".join(PAPER_OBJECTS)
            raise InvalidInput(f"object must be one of {known} or an object file, got {self.object!r}")
        return path

    def build(self) -> GraspAnalyzer:
        """A new :class:`~egws.analyzer.GraspAnalyzer` for this spec."""
        return self.analyzer(self.object_path())


def analyzer_for(spec: AnalyzerSpec) -> GraspAnalyzer:
    """The analyzer for ``spec`` in this process, built on first use and kept (at most :data:`CACHE_SIZE`).

    The per-row options (``gravity``, ``hold``, ``refine``) do not change the analyzer: specs that differ only in
    them share one. In a worker process (:func:`warm_up`) the build's warnings (an open mesh...) are not shown:
    the parent built the same analyzer first and showed them once.
    """
    key = replace(spec, gravity=True, hold=False, refine=0)
    analyzer = _CACHE.get(key)
    if analyzer is None:
        with warnings.catch_warnings():
            if _WORKER["quiet"]:
                warnings.simplefilter("ignore")
            analyzer = key.build()
        _share_plans(key, analyzer)
        while len(_CACHE) >= CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = analyzer
    return analyzer


def _share_plans(key: AnalyzerSpec, analyzer: GraspAnalyzer) -> None:
    """Give a new analyzer the preshape closings a cached one of the same hand and settings has prepared.

    They depend on the hand alone (:meth:`egws.closing.ClosingScene.adopt_plans`; the same objects, so the same
    closings bit for bit), and preparing one takes 0.1 to 0.5 s (the self-collision floors of the hand's pairs): a
    worker that plans object after object prepares each preshape once, not once per object. (Sent to the workers
    pickled, the plans would change closings in the last bits: each worker prepares its own.)
    """
    for other_key, other in _CACHE.items():
        if replace(other_key, object=key.object) == key:
            analyzer.scene.adopt_plans(other.scene.prepared_plans())
            return


def warm_up(spec: AnalyzerSpec | None) -> None:
    """Worker process initializer: ignore Ctrl-C, then build the analyzer of ``spec`` before the first chunk arrives.

    Ctrl-C reaches every process of the terminal's group; the parent alone handles it (it stops the workers and
    says what was kept), so a worker neither prints a traceback nor dies in the middle of a chunk's hand-off.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER["quiet"] = True
    if spec is not None:
        analyzer_for(spec)


def evaluate_chunk(spec: AnalyzerSpec, candidates: Sequence[Candidate]) -> GraspTable:
    """Rows of ``candidates`` with this process's analyzer for ``spec`` (the task every engine runs)."""
    return evaluate_candidates(analyzer_for(spec), candidates, spec)


def evaluate_candidate(analyzer: GraspAnalyzer, candidate: Candidate) -> GraspQuality:
    """Close and evaluate one candidate with ``analyzer``: its :class:`~egws.analyzer.GraspQuality` (errors raised).

    The value behind a table row, for pictures or a closer look at a few ranked candidates.
    """
    return analyzer.grasp(candidate.preshape, candidate.palm_pose(analyzer.scene))


def spec_of(analyzer: GraspAnalyzer) -> AnalyzerSpec:
    """The spec that describes an analyzer built by hand: its hand's name, its mesh's path and its settings.

    The names fill the ``hand`` and ``object`` columns; they rebuild the analyzer in another process only when
    they are a registry name (:data:`egws.hand.registry.HANDS`) and a readable mesh path.
    """
    source = analyzer.object.source
    return AnalyzerSpec.of(analyzer.settings.replace(hand=analyzer.hand.name), source if source is not None else "mesh")


def evaluate_candidates(
    analyzer: GraspAnalyzer, candidates: Sequence[Candidate], spec: AnalyzerSpec | None = None
) -> GraspTable:
    """Approach, close, evaluate and (optionally) load with gravity each candidate, in this process.

    Parameters
    ----------
    analyzer
        The :class:`~egws.analyzer.GraspAnalyzer` (built from ``spec``).
    candidates
        The candidates, any number.
    spec
        Names and settings written into the rows and the table's metadata (default :func:`spec_of` the analyzer).

    Returns
    -------
    GraspTable
        One row per candidate, in the order given.
    """
    spec = spec_of(analyzer) if spec is None else spec
    hand = analyzer.hand
    joints = tuple(hand.q_to_dict(np.zeros(hand.nq)))
    n, nq = len(candidates), hand.nq
    cols = _empty_columns(n, nq)
    cols["object"][:] = spec.object
    cols["hand"][:] = spec.hand
    with single_threaded_blas():
        for row, candidate in enumerate(candidates):
            _evaluate_row(analyzer, candidate, row, cols, spec)
    return GraspTable(cols, joints, {**spec.to_dict(), "egws_version": egws_version()})


def _evaluate_row(
    analyzer: GraspAnalyzer, candidate: Candidate, row: int, cols: dict[str, np.ndarray], spec: AnalyzerSpec
) -> None:
    """Fill row ``row`` of ``cols`` with the evaluation of ``candidate``."""
    cols["candidate_id"][row] = candidate.id
    cols["preshape"][row] = candidate.preshape
    if candidate.approach is not None:
        cols["approach"][row] = candidate.approach
    cols["roll"][row] = candidate.roll
    cols["standoff"][row] = candidate.standoff
    cols["offset"][row] = candidate.offset
    stage = "approach"
    cpu = time.process_time()
    start = tick = time.perf_counter()
    try:
        pose = candidate.palm_pose(analyzer.scene)
        cols["pose"][row] = pose.ravel()
        cols["t_approach"][row], stage = time.perf_counter() - tick, "grasp"
        result = analyzer.grasp(candidate.preshape, pose, metrics=False)  # the table has no epsilon or volume
        if spec.refine and result.force_closure:
            stage, tick = "refine", time.perf_counter()
            pose, result = _refined(analyzer, candidate.preshape, pose, result, spec.refine)
            cols["pose"][row] = pose.ravel()
            cols["t_refine"][row] = time.perf_counter() - tick
        cols["joint_positions"][row] = result.grasp.q
        for name in ("closing", "jacobians", "bounds", "quality"):
            cols[f"t_{name}"][row] = result.timings.get(name, np.nan)
        quality = result.quality
        cols["q"][row] = result.q
        cols["force_closure"][row] = result.force_closure
        cols["status"][row] = "ok" if result.force_closure else "no_closure"
        cols["reason"][row] = result.reason or ""
        cols["weakest_facet"][row] = -1 if quality.weakest_facet is None else quality.weakest_facet
        if quality.direction is not None:
            cols["direction"][row] = quality.direction
        cols["n_contacts"][row] = len(result.contacts)
        if spec.gravity:
            stage, tick = "gravity", time.perf_counter()
            cols["allowable_mass"][row] = analyzer.gravity(result, worst=False).allowable_mass
            cols["t_gravity"][row] = time.perf_counter() - tick
        if spec.hold:
            stage, tick = "hold", time.perf_counter()
            cols["hold_capacity"][row] = _hold_capacity(analyzer, result)
            cols["t_hold"][row] = time.perf_counter() - tick
    except EgwsError as exn:
        cols["status"][row], cols["reason"][row] = "failed", f"{stage}: {exn}"
        cols["q"][row] = np.nan
    except Exception as exn:  # a bug or a library's own error: kept in the row, never lost with the other rows
        cols["status"][row], cols["reason"][row] = "error", f"{stage}: {type(exn).__name__}: {exn}"
        cols["q"][row] = np.nan
    cols["t_total"][row] = time.perf_counter() - start
    cols["t_cpu"][row] = time.process_time() - cpu


def _refined(
    analyzer: GraspAnalyzer, preshape: str, pose: np.ndarray, result: GraspQuality, steps: int
) -> tuple[np.ndarray, GraspQuality]:
    """The pose and evaluation after ``steps`` of :func:`~egws.explain.refine.refine_pose` (never a worse Q)."""
    from ..explain.refine import refine_pose

    refinement = refine_pose(analyzer, preshape, pose, steps=steps, metrics=False, start=result)  # no epsilon here
    if refinement.qualities[-1] > result.q:
        return np.array(refinement.poses[-1]), refinement.evaluation
    return pose, result


def _hold_capacity(analyzer: GraspAnalyzer, result: GraspQuality) -> float:
    """The smallest of the six hold-test capacities [N]; 0 without force closure (some push is then unheld)."""
    from ..simulate.hold import hold_capacities

    if not result.force_closure:
        return 0.0
    return float(np.min(hold_capacities(analyzer, result)))


def _empty_columns(n: int, nq: int) -> dict[str, np.ndarray]:
    """Columns of ``n`` rows with their missing values (NaN, -1, False, "")."""
    text = {"candidate_id": f"U{ID_LENGTH}", "status": "U10"}
    cols: dict[str, np.ndarray] = {}
    for name, kind in COLUMNS.items():
        if kind == "U":
            cols[name] = np.full(n, "", dtype=text.get(name, object))
        elif kind == "b":
            cols[name] = np.zeros(n, dtype=bool)
        elif kind == "i":
            cols[name] = np.full(n, -1 if name == "weakest_facet" else 0, dtype=np.int64)
        elif name in WIDTHS:
            cols[name] = np.full((n, WIDTHS[name] or nq), np.nan)
        else:
            cols[name] = np.full(n, np.nan)
    return cols
