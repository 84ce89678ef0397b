r"""One process's share of a batch: a picklable recipe for the analyzer, built once per process, and its rows.

A worker receives an :class:`AnalyzerSpec` (names, paths and numbers only, so it pickles in a few hundred bytes)
and a list of candidates; it builds the :class:`~egws.analyzer.GraspAnalyzer` once (hand model, object, its
collision model and TWS) and keeps it for every later chunk of the same spec, then closes and evaluates each
candidate. Whatever goes wrong with one candidate becomes its row's ``status`` and ``reason``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..arrays import single_threaded_blas
from ..exceptions import EgwsError, InvalidInput
from .candidates import ID_LENGTH, Candidate
from .table import COLUMNS, WIDTHS, GraspTable, egws_version

#: Analyzers kept per process (one per object of a dataset, the oldest dropped first).
CACHE_SIZE = 4

_CACHE: dict[AnalyzerSpec, Any] = {}


@dataclass(frozen=True)
class AnalyzerSettings:
    """The analyzer's settings for every object of a batch or a dataset: the hand by name or path, contacts and Q.

    Attributes
    ----------
    hand
        A hand name of :data:`egws.hand.registry.HANDS` (``"barrett"``, ``"allegro"``...) or a URDF path.
    torque_limit
        Every joint's torque limit [N*m], ``"default"`` (the hand's: 1 N*m on every Barrett joint, as in the
        paper) or ``"urdf"`` (the URDF's limits); see :func:`egws.hand.registry.load_hand`.
    friction, gws, cone_edges, method, force_model
        As in :class:`~egws.analyzer.GraspAnalyzer`; ``None`` for ``method`` or ``force_model`` leaves the choice
        to the analyzer (its default force model, and the backend of that model).
    gravity
        Whether to compute the allowable mass against gravity along -z (a fraction of a millisecond per grasp).
    palm_frame, tip_frames
        Frames of a URDF hand (``None``: the hand's own); see :func:`egws.hand.registry.load_hand`.
    """

    hand: str = "barrett"
    torque_limit: float | str = "default"
    friction: float = 0.5
    gws: str = "l1"
    cone_edges: int = 8
    method: str | None = None
    force_model: str | None = None
    gravity: bool = True
    palm_frame: str | None = None
    tip_frames: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.tip_frames is not None:
            object.__setattr__(self, "tip_frames", tuple(self.tip_frames))
        object.__setattr__(self, "hand", str(self.hand))
        if not isinstance(self.torque_limit, str):
            object.__setattr__(self, "torque_limit", float(self.torque_limit))

    def for_object(self, obj: str | Path) -> AnalyzerSpec:
        """The analyzer recipe of these settings on one object."""
        return AnalyzerSpec(object=str(obj), **{f.name: getattr(self, f.name) for f in fields(AnalyzerSettings)})

    def settings(self) -> dict[str, Any]:
        """The analyzer settings as a JSON-ready dict, with the egws version."""
        return {**{f.name: getattr(self, f.name) for f in fields(AnalyzerSettings)}, "egws_version": egws_version()}


@dataclass(frozen=True)
class AnalyzerSpec(AnalyzerSettings):
    """Everything a worker needs to rebuild the analyzer: the settings and the object by name or path.

    Attributes
    ----------
    object
        A shipped object name (:data:`egws.objects.PAPER_OBJECTS`) or a mesh path.
    """

    object: str = "box"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "object", str(self.object))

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
            raise InvalidInput(f"object must be one of {', '.join(PAPER_OBJECTS)} or a mesh file, got {self.object!r}")
        return path

    def build(self) -> Any:
        """A new :class:`~egws.analyzer.GraspAnalyzer` for this spec."""
        from ..analyzer import GraspAnalyzer
        from ..hand.registry import load_hand

        chosen: dict[str, Any] = {"method": self.method, "force_model": self.force_model}
        return GraspAnalyzer(
            load_hand(self.hand, self.torque_limit, self.palm_frame, self.tip_frames),
            self.object_path(),
            friction=self.friction,
            gws=self.gws,
            cone_edges=self.cone_edges,
            **{k: v for k, v in chosen.items() if v is not None},
        )


def analyzer_for(spec: AnalyzerSpec) -> Any:
    """The analyzer for ``spec`` in this process, built on first use and kept (at most :data:`CACHE_SIZE`)."""
    analyzer = _CACHE.get(spec)
    if analyzer is None:
        analyzer = spec.build()
        while len(_CACHE) >= CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[spec] = analyzer
    return analyzer


def warm_up(spec: AnalyzerSpec | None) -> None:
    """Process initializer: build the analyzer of ``spec`` before the first chunk arrives."""
    if spec is not None:
        analyzer_for(spec)


def evaluate_chunk(spec: AnalyzerSpec, candidates: Sequence[Candidate]) -> GraspTable:
    """Rows of ``candidates`` with this process's analyzer for ``spec`` (the task every engine runs)."""
    return evaluate_candidates(analyzer_for(spec), candidates, spec)


def evaluate_candidate(analyzer: Any, candidate: Candidate) -> Any:
    """Close and evaluate one candidate with ``analyzer``: its :class:`~egws.analyzer.GraspQuality` (errors raised).

    The value behind a table row, for pictures or a closer look at a few ranked candidates.
    """
    return analyzer.grasp(candidate.preshape, candidate.palm_pose(analyzer.scene))


def spec_of(analyzer: Any) -> AnalyzerSpec:
    """The spec that describes an analyzer built by hand: its hand's name, its mesh's path and its settings.

    The names fill the ``hand`` and ``object`` columns; they rebuild the analyzer in another process only when
    they are a registry name (:data:`egws.hand.registry.HANDS`) and a readable mesh path.
    """
    source = analyzer.object.source
    return AnalyzerSpec(
        hand=analyzer.hand.name,
        object=str(source) if source is not None else "mesh",
        friction=analyzer.friction,
        gws=analyzer.gws,
        cone_edges=analyzer.cone_edges,
        method=analyzer.method,
        force_model=analyzer.force_model,
    )


def evaluate_candidates(analyzer: Any, candidates: Sequence[Candidate], spec: AnalyzerSpec | None = None) -> GraspTable:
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
            _evaluate_row(analyzer, candidate, row, cols, spec.gravity)
    resolved = {"method": analyzer.method, "force_model": analyzer.force_model}  # the defaults the analyzer chose
    return GraspTable(cols, joints, {**spec.settings(), **resolved})


def _evaluate_row(analyzer: Any, candidate: Candidate, row: int, cols: dict[str, np.ndarray], gravity: bool) -> None:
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
        if gravity:
            stage, tick = "gravity", time.perf_counter()
            cols["allowable_mass"][row] = analyzer.gravity(result, worst=False).allowable_mass
            cols["t_gravity"][row] = time.perf_counter() - tick
    except EgwsError as exn:
        cols["status"][row], cols["reason"][row] = "failed", f"{stage}: {exn}"
        cols["q"][row] = np.nan
    except Exception as exn:  # a bug or a library's own error: kept in the row, never lost with the other rows
        cols["status"][row], cols["reason"][row] = "error", f"{stage}: {type(exn).__name__}: {exn}"
        cols["q"][row] = np.nan
    cols["t_total"][row] = time.perf_counter() - start
    cols["t_cpu"][row] = time.process_time() - cpu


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
