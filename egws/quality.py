r"""The grasp quality Q: the largest force that can push on the weakest facet without breaking the grasp.

Sign convention. A unit force pushing into facet :math:`f` exerts the task wrench :math:`w_f` on the object; to
hold the object the contacts must produce :math:`-w_f`. The facet's scale is

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\} \quad [\text{N}],

the largest push [N] on that facet the grasp can resist, and

.. math::

    Q = \min_f s_f, \qquad f^\star = \arg\min_f s_f \ \text{(the weakest facet)}.

A grasp that is not force closure (the origin is not an interior point of the GWS) has :math:`Q = 0`, with the
reason stated in the result, and no weakest facet, point or direction (there is no weakest spot when nothing is
held); its facet scales are still reported.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray, as_vector, finite_or_none, frozen, single_threaded_blas
from .backends import BACKENDS, Backend
from .closure import CLOSURE_TESTS, quick_closure
from .contacts import Contact, check_contacts
from .exceptions import InvalidInput, ProblemTooLarge
from .gws import GraspWrenchSpace, check_aggregation
from .limits import ForceLimits
from .mesh import MeshLike, ObjectModel, load_object
from .polytope import DegenerateHull, Polytope
from .surface import check_contacts as check_on_surface
from .tolerances import TOL
from .tws import prune_facets, task_wrench_space
from .validation import check_choice, check_cone_edges, check_length

__all__ = ["QualityResult", "check_cone_edges", "check_length", "check_method", "grasp_quality"]

#: Accepted torque-scaling lengths, as multiples of the object's radius about the reference point.
TORQUE_LENGTH_RANGE = (1e-6, 1e6)

#: Facets whose scale is within this relative distance of Q are listed as tied weakest facets.
TIE_TOLERANCE = TOL.tie


@dataclass(frozen=True)
class QualityResult:
    r"""Outcome of :func:`grasp_quality`.

    Attributes
    ----------
    q
        The quality :math:`Q = \min_f s_f` [N]; 0 when the grasp is not force closure.
    force_closure
        Whether the origin is an interior point of the grasp wrench space.
    reason
        Why Q is zero (``None`` when the grasp is force closure).
    weakest_facet
        Index (in the input mesh) of the facet with the smallest scale; ``None`` when the grasp is not force
        closure or no facet was evaluated.
    weakest_facets
        Every facet tied with the weakest one (relative tolerance :data:`TIE_TOLERANCE`); empty when
        ``weakest_facet`` is ``None``.
    weakest_point
        Centroid of the weakest facet [m], shape (3,), or ``None`` (as ``weakest_facet``).
    direction
        Unit task wrench of the weakest facet, :math:`w_{f^\star} / \|w_{f^\star}\|` (X Y Z Rx Ry Rz, forces and
        torques in N and N*m before normalising), shape (6,), or ``None`` (as ``weakest_facet``).
    facet_forces
        :math:`s_f` [N] for every facet, shape (F,): ``inf`` where unbounded, ``nan`` for facets not evaluated
        (zero area, or pruned away with ``prune=True``).
    method, gws, cone_edges
        The backend, aggregation and pyramid size used.
    epsilon
        Ferrari-Canny epsilon of the linearised GWS [N]: radius of the largest origin-centred ball inside it, in
        the coordinates :math:`(f, \tau / L)`; 0 if not force closure.
    volume
        Volume of the linearised GWS in the same coordinates [N^6].
    torque_length
        The torque-scaling length L [m].
    reference
        Reference point of all torques [m], shape (3,).
    skipped_facets
        Zero-area facets, which carry no task wrench.
    timings
        Seconds spent per stage: ``tws``, ``gws`` (GWS and its hull), ``rays``, ``total``.
    notes
        What could not be computed beside Q (for example epsilon when the hull of the metrics failed), pruning
        that was skipped, and contacts that were corrected.
    space
        The linearised grasp wrench space the result was computed on (its hull cached), for follow-up queries
        such as the gravity load.
    """

    q: float
    force_closure: bool
    reason: str | None
    weakest_facet: int | None
    weakest_facets: tuple[int, ...]
    weakest_point: FloatArray | None
    direction: FloatArray | None
    facet_forces: FloatArray
    method: str
    gws: str
    cone_edges: int
    epsilon: float
    volume: float
    torque_length: float
    reference: FloatArray
    skipped_facets: tuple[int, ...] = ()
    timings: Mapping[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    space: GraspWrenchSpace | None = field(default=None, repr=False)

    @property
    def facet_count(self) -> int:
        """Number of facets of the mesh."""
        return int(self.facet_forces.shape[0])

    def to_dict(self, facets: bool = False) -> dict[str, Any]:
        """JSON-ready dictionary; infinite and NaN values become ``None`` (JSON null)."""
        out: dict[str, Any] = {
            "q": self.q,
            "force_closure": self.force_closure,
            "reason": self.reason,
            "weakest_facet": self.weakest_facet,
            "weakest_facets": list(self.weakest_facets),
            "weakest_point": None if self.weakest_point is None else self.weakest_point.tolist(),
            "direction": None if self.direction is None else self.direction.tolist(),
            "facet_count": self.facet_count,
            "method": self.method,
            "gws": self.gws,
            "cone_edges": self.cone_edges,
            "epsilon": self.epsilon,
            "volume": self.volume,
            "torque_length": self.torque_length,
            "skipped_facets": list(self.skipped_facets),
            "notes": list(self.notes),
            "time_s": self.timings.get("total", float("nan")),
        }
        if facets:
            out["facet_forces"] = [v if math.isfinite(v) else None for v in self.facet_forces.tolist()]
        return {key: _json_number(value) for key, value in out.items()}


def _json_number(value: Any) -> Any:
    return finite_or_none(value) if isinstance(value, float) else value


def check_method(method: str) -> str:
    """Return ``method`` if it names a backend of :data:`~egws.backends.BACKENDS`, else raise InvalidInput."""
    return check_choice(method, "method", BACKENDS)


def grasp_quality(
    mesh: MeshLike,
    contacts: Sequence[Contact],
    *,
    reference: ArrayLike | None = None,
    gws: str = "l1",
    cone_edges: int = 8,
    method: str = "hull",
    torque_length: float | None = None,
    prune: bool = False,
    metrics: bool = True,
    limits: ForceLimits | None = None,
    surface_tolerance: float | None = None,
    flip_normals: bool = False,
    all_facets: bool = False,
    facets: Sequence[int | None] | None = None,
) -> QualityResult:
    r"""Quality Q of a grasp: ray shooting from every facet's task wrench to the grasp wrench space boundary.

    Parameters
    ----------
    mesh
        The object: a mesh file path, a :class:`trimesh.Trimesh`, or an :class:`~egws.mesh.ObjectModel` from
        :func:`~egws.mesh.load_object` (load once, evaluate many grasps: caches live on it).
    contacts
        The contacts, in the mesh's frame (positions [m] on the surface, inward normals, ``max_force`` [N]).
    reference
        Reference point of the torques [m], shape (3,); default the object's centre of mass.
    gws
        ``"l1"`` (shared normal-force budget, the paper's convention) or ``"linf"`` (independent bounds).
    cone_edges
        Edges M of the linearised friction pyramid (``"hull"``, ``"lp"``, and epsilon / volume), 3 to
        :data:`~egws.validation.MAX_CONE_EDGES`.
    method
        A backend of :data:`~egws.backends.BACKENDS`: ``"hull"`` (Qhull facets, vectorised), ``"lp"`` (the
        paper's eq. (5), one LP per facet) or ``"conic"`` (exact Coulomb cones, one SOCP for all facets).
    torque_length
        L [m] of the torque scaling used by epsilon and volume; default
        :meth:`~egws.mesh.ObjectModel.default_torque_length` (Dex-Net's). Q does not depend on it.
    prune
        Evaluate only the facets whose task wrench is a vertex of the TWS hull (the paper's steps 2-3). Q and
        the weakest facet are unchanged; the other facets' forces are ``nan``. The set is computed once per
        object and reference point and cached on the :class:`~egws.mesh.ObjectModel`; it is skipped, with a
        note, where it would keep most facets or cost too much (:func:`~egws.tws.prune_facets`).
    metrics
        Compute Ferrari-Canny epsilon and the GWS volume from the linearised hull. With ``"linf"`` that hull is
        a Minkowski sum whose size grows as :math:`(M + 1)^k`; beyond :data:`~egws.gws.MAX_LINF_SUMS` the metrics
        are skipped with a note (``"lp"``, ``"conic"``) or the call is refused (``"hull"``). ``False`` skips them
        (epsilon and volume are then ``nan``).
    limits
        Linear limits on the contact forces replacing the aggregation's normal-force bounds, for example the
        shared joint torques of :func:`egws.limits.coupled_limits`; ``method="conic"`` only. Epsilon and volume
        still describe the pyramid set of ``gws``.
    surface_tolerance
        Largest distance [m] of a contact from the surface (:func:`egws.surface.check_contacts`); default a
        fraction of the object's size.
    flip_normals
        Reverse a contact normal that points out of the object, with a warning and a note, instead of refusing it.
    all_facets
        Solve every facet exactly with ``"conic"`` (for a heat map). By default the conic backend solves only the
        facets that can still be the weakest (:mod:`egws.backends.screening`): Q, the weakest facet and its ties
        are the same, the other facets' forces are ``nan`` and a note says how many were solved. The hull and LP
        backends always give every facet.
    facets
        The input facet each contact lies on, where known (a closing's contacts): a contact within the surface
        tolerance of its facet, with that facet's inward normal, is accepted without searching the mesh
        (:func:`egws.surface.check_contacts`).

    Returns
    -------
    QualityResult
        Q [N], the weakest facet, point and direction, every facet's force and the classic metrics.

    Raises
    ------
    InvalidInput
        Bad mesh, contacts (off the surface, normals pointing out), reference point, aggregation, method or cone
        size; :class:`~egws.exceptions.ProblemTooLarge` when the hull or the SOCP would be too large to build.
    SolverFailed
        The LP or SOCP solver failed (``"lp"`` and ``"conic"`` only).
    DegenerateHull
        ``"hull"`` on a force-closure grasp whose hull Qhull could not build: Q is unknown (never reported as 0).
    """
    with single_threaded_blas():
        return _evaluate(
            mesh,
            contacts,
            reference,
            gws,
            cone_edges,
            method,
            torque_length,
            prune,
            metrics,
            limits,
            surface_tolerance,
            flip_normals,
            all_facets,
            facets,
        )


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


def _evaluate(
    mesh: MeshLike,
    contacts: Sequence[Contact],
    reference: ArrayLike | None,
    gws: str,
    cone_edges: int,
    method: str,
    torque_length: float | None,
    prune: bool,
    metrics: bool,
    limits: ForceLimits | None,
    surface_tolerance: float | None,
    flip_normals: bool,
    all_facets: bool,
    facets: Sequence[int | None] | None = None,
) -> QualityResult:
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
    W = space.scale(tws.wrenches)
    rows = np.flatnonzero(tws.valid)
    if prune:
        pruning = prune_facets(obj, ref)
        rows = pruning.rows
        notes.extend([pruning.note] if pruning.note else [])
    after_tws = time.perf_counter()

    # microseconds: an axis that separates every contact's cone proves the grasp holds nothing, before any hull
    verdict = quick_closure(space)
    if verdict is None and not all_facets and not backend.decides_closure:
        # one small SOCP: cones that do not close leave the pyramids inscribed in them open too
        exact = CLOSURE_TESTS["exact"](space)
        verdict = None if exact.force_closure else exact
    skip = verdict is not None and not all_facets
    polytope, hull_problem = (None, None)
    if backend.uses_hull and not skip:
        polytope, hull_problem = _metrics_polytope(space, backend, metrics, notes)
    after_gws = time.perf_counter()

    forces = np.full(tws.facet_count, np.nan)
    if skip:
        notes.append("facet forces not computed: not force closure (all_facets=True computes them)")
    elif polytope is not None or not backend.uses_hull:  # else there is nothing to shoot rays at; the reason says why
        outcome = backend.shoot(backend.build(space, W[rows], limits, all_facets=all_facets))
        forces[rows] = outcome.scales
        verdict = outcome.verdict if verdict is None else verdict
        notes.extend(outcome.notes)
    if verdict is None:
        verdict = CLOSURE_TESTS[backend.closure](space)
    if metrics and polytope is None and not backend.uses_hull and (verdict.force_closure or all_facets):
        polytope, hull_problem = _metrics_polytope(space, backend, metrics, notes)
    after_rays = time.perf_counter()

    reason = verdict.reason
    if verdict.force_closure and backend.uses_hull and polytope is None:  # a failure, never Q = 0 of a closed grasp
        raise DegenerateHull(f"Q unknown: Qhull could not build the grasp wrench space ({hull_problem})")
    weakest_facet: int | None = None
    ties: tuple[int, ...] = ()
    evaluated = rows[~np.isnan(forces[rows])]
    if verdict.force_closure and evaluated.size:  # no weakest spot when nothing is held
        values = forces[evaluated]
        best = float(values.min())
        weakest_facet = int(evaluated[int(np.argmin(values))])
        ties = tuple(int(f) for f in evaluated[values <= best + TIE_TOLERANCE * max(abs(best), TOL.zero_norm)])
    q = 0.0 if weakest_facet is None else float(forces[weakest_facet])
    epsilon, volume = float("nan"), float("nan")
    if polytope is not None and metrics:
        epsilon, volume = polytope.inscribed_radius(), polytope.volume
    elif metrics and not verdict.force_closure:  # nothing is held: no ball around the origin fits
        epsilon = 0.0
        notes.append("volume not computed: not force closure (all_facets=True computes it)")
    end = time.perf_counter()
    return QualityResult(
        q=q,
        force_closure=verdict.force_closure,
        reason=reason,
        weakest_facet=weakest_facet,
        weakest_facets=ties,
        weakest_point=None if weakest_facet is None else frozen(obj.centroids[weakest_facet]),
        direction=None if weakest_facet is None else frozen(tws.direction(weakest_facet)),
        facet_forces=frozen(forces),
        method=method,
        gws=aggregation,
        cone_edges=edges,
        epsilon=epsilon,
        volume=volume,
        torque_length=length,
        reference=frozen(ref),
        skipped_facets=obj.skipped_facets,
        notes=tuple(notes),
        space=space,
        timings={
            "tws": after_tws - start,
            "gws": after_gws - after_tws,
            "rays": after_rays - after_gws,
            "total": end - start,
        },
    )
