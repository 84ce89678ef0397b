r"""The ray-shooting problem of a grasp: built (checked contacts, GWS, TWS, the facets to shoot from), then solved.

:func:`build_quality_problem` checks the inputs and builds the wrench spaces; :func:`solve_quality_problem` finds
the force-closure verdict (in one place), shoots the rays of the backend, picks the weakest facet and computes
Ferrari-Canny epsilon and the GWS volume. :func:`egws.quality.grasp_quality` is the two in one call.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import FloatArray, as_vector, frozen
from .backends import BACKENDS, Backend
from .closure import CLOSURE_TESTS, ClosureVerdict, quick_closure
from .contacts import Contact, check_contacts
from .exceptions import InvalidInput, ProblemTooLarge
from .gws import GraspWrenchSpace, check_aggregation
from .limits import ForceLimits
from .mesh import MeshLike, ObjectModel, load_object
from .polytope import DegenerateHull, Polytope
from .result import QualityResult
from .surface import check_contacts as check_on_surface
from .tolerances import TOL
from .tws import TaskWrenchSpace, prune_facets, scaled_wrenches, task_wrench_space
from .validation import check_choice, check_cone_edges, check_length

__all__ = ["TIE_TOLERANCE", "TORQUE_LENGTH_RANGE", "QualityProblem", "build_quality_problem", "check_method",
           "solve_quality_problem"]  # fmt: skip

#: Facet indices, shape (R,).
IndexArray = NDArray[np.intp]

#: Accepted torque-scaling lengths, as multiples of the object's radius about the reference point.
TORQUE_LENGTH_RANGE = (1e-6, 1e6)

#: Facets whose scale is within this relative distance of Q are listed as tied weakest facets.
TIE_TOLERANCE = TOL.tie


def check_method(method: str) -> str:
    """Return ``method`` if it names a backend of :data:`~egws.backends.BACKENDS`, else raise InvalidInput."""
    return check_choice(method, "method", BACKENDS)


@dataclass(frozen=True)
class QualityProblem:
    r"""A grasp's ray-shooting problem, built and checked, not solved: what :func:`solve_quality_problem` takes.

    Attributes
    ----------
    obj
        The object (its TWS and caches).
    space
        The linearised grasp wrench space of the checked contacts about ``reference``.
    backend
        The ray-shooting backend.
    limits
        The shared force limits (coupled model), or None.
    tws
        The task wrench space about ``reference``.
    wrenches
        The task wrenches in the GWS's scaled coordinates :math:`D_L w_f`, shape (F, 6).
    rows
        The facets to shoot rays from (every valid facet, or the pruned set), shape (R,).
    notes
        What checking the contacts and pruning said.
    built
        Seconds the build took.
    """

    obj: ObjectModel
    space: GraspWrenchSpace
    backend: Backend
    limits: ForceLimits | None
    tws: TaskWrenchSpace
    wrenches: FloatArray
    rows: IndexArray
    notes: tuple[str, ...]
    built: float


def build_quality_problem(
    mesh: MeshLike,
    contacts: Sequence[Contact],
    *,
    reference: ArrayLike | None = None,
    gws: str = "l1",
    cone_edges: int = 8,
    method: str = "hull",
    torque_length: float | None = None,
    prune: bool = False,
    limits: ForceLimits | None = None,
    surface_tolerance: float | None = None,
    flip_normals: bool = False,
    facets: Sequence[int | None] | None = None,
) -> QualityProblem:
    """Check the inputs of :func:`grasp_quality` and build its GWS and TWS (the parameters are that function's).

    Raises
    ------
    InvalidInput
        As :func:`grasp_quality`.
    """
    start = time.perf_counter()
    obj = load_object(mesh)
    items = check_contacts(contacts)
    aggregation = check_aggregation(gws)
    backend = BACKENDS[check_method(method)]
    edges = check_cone_edges(cone_edges)
    items, surface_notes = check_on_surface(
        obj, items, tolerance=surface_tolerance, flip_normals=flip_normals, facets=facets
    )
    notes = list(surface_notes)
    backend.check_limits(limits)
    if limits is not None and limits.normal.shape[0] != len(items):
        raise InvalidInput(f"force limits must have one row per contact ({len(items)}), got {limits.normal.shape[0]}")
    ref, length = _check_reference(obj, reference, torque_length)
    tws = task_wrench_space(obj, ref)
    space = GraspWrenchSpace.build(items, ref, aggregation, edges, length)
    rows = np.flatnonzero(tws.valid)
    if prune:
        pruning = prune_facets(obj, ref)
        rows = pruning.rows
        notes.extend([pruning.note] if pruning.note else [])
    built = time.perf_counter() - start
    W = scaled_wrenches(obj, ref, space.torque_length)  # space.scale(tws.wrenches), cached on the object
    return QualityProblem(obj, space, backend, limits, tws, W, rows, tuple(notes), built)


def _check_reference(obj: ObjectModel, reference: ArrayLike | None, torque_length: float | None) -> tuple[Any, float]:
    """The reference point [m] and the torque-scaling length [m], checked against the object's size."""
    ref = obj.center_of_mass if reference is None else as_vector(reference, "reference", error=InvalidInput)
    key = ref.tobytes()  # both lengths depend on the object and the point only: computed once per pair
    if torque_length is None:
        length = obj.memo(("torque_length", key), lambda: obj.default_torque_length(ref))
    else:
        length = check_length(torque_length)
    size = obj.memo(("reach", key), lambda: float(np.max(np.linalg.norm(obj.vertices - ref, axis=1))))
    if not TORQUE_LENGTH_RANGE[0] * size <= length <= TORQUE_LENGTH_RANGE[1] * size:
        raise InvalidInput(
            f"torque_length {length!r} m is not comparable to the object's size {size:.3g} m (accepted: "
            f"{TORQUE_LENGTH_RANGE[0]:g} to {TORQUE_LENGTH_RANGE[1]:g} times it); torques would vanish or dominate"
        )
    return ref, length


def _metrics_polytope(
    space: GraspWrenchSpace, backend: Backend, metrics: bool, notes: list[str]
) -> tuple[Polytope | None, str | None]:
    """The linearised hull if the backend or the metrics need it; a hull too large to build is refused or noted."""
    if not (backend.uses_hull or metrics):
        return None, None
    try:
        space.check_hull_size()
    except ProblemTooLarge as exn:
        if backend.uses_hull:
            raise
        notes.append(f"epsilon and volume skipped: {exn}")
        return None, None
    try:
        return space.polytope, None
    except DegenerateHull as exn:
        if metrics:
            notes.append(f"epsilon and volume unavailable: {exn}")
        return None, str(exn)


def solve_quality_problem(
    problem: QualityProblem, *, metrics: bool = True, all_facets: bool = False, start: float | None = None
) -> QualityResult:
    """Solve a built problem: the force-closure verdict, the rays, the weakest facet and the classic metrics.

    The verdict comes from one place: :func:`_screen` (a separating axis or the exact-cone test before any ray,
    where they settle it), else :func:`_shoot` (the rays of a backend that decides closure, or its own test).
    ``metrics``, ``all_facets`` as in :func:`grasp_quality`; ``start`` is when the call began (default: now).

    Raises
    ------
    SolverFailed, ProblemTooLarge, DegenerateHull
        As :func:`grasp_quality`.
    """
    clock = [time.perf_counter() - problem.built if start is None else start]
    space, backend, notes = problem.space, problem.backend, list(problem.notes)
    verdict = _screen(space, backend, all_facets)
    skip = verdict is not None and not all_facets
    polytope, hull_problem = (None, None)
    if backend.uses_hull and not skip:
        polytope, hull_problem = _metrics_polytope(space, backend, metrics, notes)
    clock.append(time.perf_counter())
    forces = np.full(problem.tws.facet_count, np.nan)
    verdict, axes = _shoot(
        problem, forces, verdict, skip, polytope is not None or not backend.uses_hull, all_facets, notes
    )
    if metrics and polytope is None and not backend.uses_hull and (verdict.force_closure or all_facets):
        polytope, hull_problem = _metrics_polytope(space, backend, metrics, notes)
    clock.append(time.perf_counter())
    if verdict.force_closure and backend.uses_hull and polytope is None:  # a failure, never Q = 0 of a closed grasp
        raise DegenerateHull(f"Q unknown: Qhull could not build the grasp wrench space ({hull_problem})")
    classic = _classic_metrics(polytope, metrics, verdict, notes)
    return _result(problem, verdict, forces, classic, notes, clock, axes)


def _shoot(
    problem: QualityProblem,
    forces: FloatArray,
    verdict: ClosureVerdict | None,
    skip: bool,
    ready: bool,
    all_facets: bool,
    notes: list[str],
) -> tuple[ClosureVerdict, FloatArray | None]:
    """Shoot the rays of ``problem.rows`` into ``forces`` (in place) unless ``skip`` or not ``ready``.

    Returns the verdict and the backend's unit axis scales (:attr:`~egws.backends.base.RayOutcome.axes`, None
    when it has none).

    ``ready``: there is a set to shoot at (a hull backend without its hull has none; the reason says why). The
    verdict is the one given, else the rays' own (a backend that decides closure), else the backend's test.
    """
    rows, backend = problem.rows, problem.backend
    axes = None
    if skip:
        notes.append("facet forces not computed: not force closure (all_facets=True computes them)")
    elif ready:
        W = problem.wrenches if rows.size == len(problem.wrenches) else problem.wrenches[rows]  # rows sorted, unique
        outcome = backend.shoot(backend.build(problem.space, W, problem.limits, all_facets=all_facets))
        forces[rows] = outcome.scales
        axes = outcome.axes
        notes.extend(outcome.notes)
        verdict = outcome.verdict if verdict is None else verdict
    return (CLOSURE_TESTS[backend.closure](problem.space) if verdict is None else verdict), axes


def _screen(space: GraspWrenchSpace, backend: Backend, all_facets: bool) -> ClosureVerdict | None:
    """A non-closure verdict found before any ray, or None.

    First a separating axis (microseconds), then, for a backend that does not decide closure itself, one small SOCP
    (cones that do not close leave their pyramids open too).
    """
    verdict = quick_closure(space)
    if verdict is None and not all_facets and not backend.decides_closure:
        exact = CLOSURE_TESTS["exact"](space)
        verdict = None if exact.force_closure else exact
    return verdict


def _classic_metrics(
    polytope: Polytope | None, metrics: bool, verdict: ClosureVerdict, notes: list[str]
) -> tuple[float, float]:
    """Ferrari-Canny epsilon [N] and the GWS volume [N^6] of the linearised hull (``nan`` where not computed)."""
    if polytope is not None and metrics:
        return polytope.inscribed_radius(), polytope.volume
    if metrics and not verdict.force_closure:  # nothing is held: no ball around the origin fits
        notes.append("volume not computed: not force closure (all_facets=True computes it)")
        return 0.0, float("nan")
    return float("nan"), float("nan")


def _weakest(rows: IndexArray, forces: FloatArray, verdict: ClosureVerdict) -> tuple[int | None, tuple[int, ...]]:
    """The weakest facet and the facets tied with it (within :data:`TIE_TOLERANCE`); none when nothing is held."""
    evaluated = rows[~np.isnan(forces[rows])]
    if not (verdict.force_closure and evaluated.size):
        return None, ()
    values = forces[evaluated]
    best = float(values.min())
    ties = tuple(int(f) for f in evaluated[values <= best + TIE_TOLERANCE * max(abs(best), TOL.zero_norm)])
    return int(evaluated[int(np.argmin(values))]), ties


def _result(
    problem: QualityProblem,
    verdict: ClosureVerdict,
    forces: FloatArray,
    classic: tuple[float, float],
    notes: list[str],
    clock: list[float],
    axes: FloatArray | None = None,
) -> QualityResult:
    """The :class:`QualityResult` of a solved problem; ``clock`` holds the start and the ends of the GWS and rays.

    ``axes``: the backend's unit axis scales (:attr:`QualityResult.axis_scales`), when it solved them.
    """
    obj, space, tws = problem.obj, problem.space, problem.tws
    weakest_facet, ties = _weakest(problem.rows, forces, verdict)
    end = time.perf_counter()
    start, after_gws, after_rays = clock
    return QualityResult(
        q=0.0 if weakest_facet is None else float(forces[weakest_facet]),
        force_closure=verdict.force_closure,
        reason=verdict.reason,
        weakest_facet=weakest_facet,
        weakest_facets=ties,
        weakest_point=None if weakest_facet is None else frozen(obj.centroids[weakest_facet]),
        direction=None if weakest_facet is None else frozen(tws.direction(weakest_facet)),
        facet_forces=frozen(forces),
        method=problem.backend.name,
        gws=space.aggregation,
        cone_edges=space.cone_edges,
        epsilon=classic[0],
        volume=classic[1],
        torque_length=space.torque_length,
        reference=frozen(space.reference),
        skipped_facets=obj.skipped_facets,
        notes=tuple(notes),
        space=space,
        axis_scales=axes,
        timings={
            "tws": problem.built,
            "gws": after_gws - (start + problem.built),
            "rays": after_rays - after_gws,
            "total": end - start,
        },
    )
