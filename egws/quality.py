r"""The grasp quality Q: the largest force that can push on the weakest facet without breaking the grasp.

Sign convention. A unit force pushing into facet :math:`f` exerts the task wrench :math:`w_f` on the object; to
hold the object the contacts must produce :math:`-w_f`. The facet's scale is

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\} \quad [\text{N}],

the largest push [N] on that facet the grasp can resist, and

.. math::

    Q = \min_f s_f, \qquad f^\star = \arg\min_f s_f \ \text{(the weakest facet)}.

A grasp that is not force closure (the origin is not an interior point of the GWS) has :math:`Q = 0`, with the
reason stated in the result; its facet scales are still reported.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray, as_vector, finite_or_none, frozen, single_threaded_blas
from .backends import METHODS, conic_force_closure, scales_conic, scales_hull, scales_lp
from .contacts import Contact, check_contacts
from .exceptions import InvalidInput
from .gws import ForceLimits, GraspWrenchSpace, check_aggregation
from .mesh import MeshLike, load_object
from .polytope import DegenerateHull, Polytope
from .tws import hull_facets, task_wrench_space

#: Accepted torque-scaling lengths, as multiples of the object's radius about the reference point.
TORQUE_LENGTH_RANGE = (1e-6, 1e6)

#: Facets whose scale is within this relative distance of Q are listed as tied weakest facets.
TIE_TOLERANCE = 1e-6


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
        Index (in the input mesh) of the facet with the smallest scale, or ``None`` if no facet was evaluated.
    weakest_facets
        Every facet tied with the weakest one (relative tolerance :data:`TIE_TOLERANCE`).
    weakest_point
        Centroid of the weakest facet [m], shape (3,), or ``None``.
    direction
        Unit task wrench of the weakest facet, :math:`w_{f^\star} / \|w_{f^\star}\|` (X Y Z Rx Ry Rz, forces and
        torques in N and N*m before normalising), shape (6,), or ``None``.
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
        What could not be computed beside Q (for example epsilon when the hull of the metrics failed).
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
    """Return ``method`` if it names a backend, else raise :class:`~egws.exceptions.InvalidInput`."""
    if method not in METHODS:
        raise InvalidInput(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    return method


def check_length(value: Any, name: str = "torque_length") -> float:
    """Return ``value`` as a finite length > 0 [m], else raise :class:`~egws.exceptions.InvalidInput`."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidInput(f"{name} must be a number [m], got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise InvalidInput(f"{name} must be a finite length > 0 [m], got {value!r}")
    return float(value)


def check_cone_edges(cone_edges: Any) -> int:
    """Return ``cone_edges`` as an int >= 3, else raise :class:`~egws.exceptions.InvalidInput`."""
    if isinstance(cone_edges, bool) or not isinstance(cone_edges, int | np.integer) or cone_edges < 3:
        raise InvalidInput(f"cone_edges must be an integer >= 3, got {cone_edges!r}")
    return int(cone_edges)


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
) -> QualityResult:
    r"""Quality Q of a grasp: ray shooting from every facet's task wrench to the grasp wrench space boundary.

    Parameters
    ----------
    mesh
        The object: a mesh file path, a :class:`trimesh.Trimesh`, or an :class:`~egws.mesh.ObjectModel` from
        :func:`~egws.mesh.load_object` (load once, evaluate many grasps).
    contacts
        The contacts, in the mesh's frame (positions [m], inward normals, ``max_force`` [N]).
    reference
        Reference point of the torques [m], shape (3,); default the object's centre of mass.
    gws
        ``"l1"`` (shared normal-force budget, the paper's convention) or ``"linf"`` (independent bounds).
    cone_edges
        Edges M of the linearised friction pyramid (``"hull"``, ``"lp"``, and epsilon / volume).
    method
        ``"hull"`` (Qhull facets, vectorised), ``"lp"`` (the paper's eq. (5), one LP per facet) or ``"conic"``
        (exact Coulomb cones, one SOCP for all facets).
    torque_length
        L [m] of the torque scaling used by epsilon and volume; default
        :meth:`~egws.mesh.ObjectModel.default_torque_length` (Dex-Net's). Q does not depend on it.
    prune
        Evaluate only the facets whose task wrench is a vertex of the TWS hull (the paper's steps 2-3). Q and
        the weakest facet are unchanged; the other facets' forces are ``nan``.
    metrics
        Compute Ferrari-Canny epsilon and the GWS volume from the linearised hull. With ``"linf"`` that hull is
        a Minkowski sum whose facet count grows quickly with the contacts (seconds for four contacts); pass
        ``False`` to skip it with ``"lp"`` or ``"conic"`` (epsilon and volume are then ``nan``).
    limits
        Linear limits on the contact forces replacing the aggregation's normal-force bounds, for example the
        shared joint torques of :func:`egws.bounds.coupled_limits`; ``method="conic"`` only. Epsilon and volume
        still describe the pyramid set of ``gws``.

    Returns
    -------
    QualityResult
        Q [N], the weakest facet, point and direction, every facet's force and the classic metrics.

    Raises
    ------
    InvalidInput
        Bad mesh, contacts, reference point, aggregation, method or cone size.
    SolverFailed
        The LP or SOCP solver failed (``"lp"`` and ``"conic"`` only).
    """
    with single_threaded_blas():
        return _evaluate(mesh, contacts, reference, gws, cone_edges, method, torque_length, prune, metrics, limits)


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
) -> QualityResult:
    start = time.perf_counter()
    obj = load_object(mesh)
    items = check_contacts(contacts)
    aggregation = check_aggregation(gws)
    check_method(method)
    edges = check_cone_edges(cone_edges)
    if limits is not None and method != "conic":
        raise InvalidInput(f"force limits need method='conic', got method={method!r}")
    if limits is not None and limits.normal.shape[0] != len(items):
        raise InvalidInput(f"force limits must have one row per contact ({len(items)}), got {limits.normal.shape[0]}")
    ref = obj.center_of_mass if reference is None else as_vector(reference, "reference", error=InvalidInput)
    length = obj.default_torque_length(ref) if torque_length is None else check_length(torque_length)
    size = float(np.max(np.linalg.norm(obj.vertices - ref, axis=1)))
    if not TORQUE_LENGTH_RANGE[0] * size <= length <= TORQUE_LENGTH_RANGE[1] * size:
        raise InvalidInput(
            f"torque_length {length!r} m is not comparable to the object's size {size:.3g} m (accepted: "
            f"{TORQUE_LENGTH_RANGE[0]:g} to {TORQUE_LENGTH_RANGE[1]:g} times it); torques would vanish or dominate"
        )
    tws = task_wrench_space(obj, ref)
    space = GraspWrenchSpace.build(items, ref, aggregation, edges, length)
    W = space.scale(tws.wrenches)
    rows = hull_facets(W, tws.valid) if prune else np.flatnonzero(tws.valid)
    after_tws = time.perf_counter()

    # Force closure of the pyramids is a property of the cones' image, the same for l1 and linf, so the small l1
    # hull decides it; the linf hull is built only when the hull backend or the metrics need it.
    closure_hull, closure_problem = _try_polytope(lambda: space.closure_polytope)
    polytope: Polytope | None = None
    hull_problem: str | None = None
    if method == "hull" or metrics:
        polytope, hull_problem = _try_polytope(lambda: space.polytope)
    after_gws = time.perf_counter()

    forces = np.full(tws.facet_count, np.nan)
    if method == "hull":
        if polytope is not None:  # else there is nothing to shoot rays at; the reason says why
            forces[rows] = scales_hull(space, W[rows])
    elif method == "lp":
        forces[rows] = scales_lp(space, W[rows])
    else:
        forces[rows] = scales_conic(space, W[rows], limits=limits)
    after_rays = time.perf_counter()

    if method == "conic":
        closure = conic_force_closure(space)
    else:
        closure = closure_hull is not None and closure_hull.contains_origin_strictly()
    notes: list[str] = []
    if not closure:
        reason: str | None = _closure_reason(closure_hull, closure_problem, method)
    elif method == "hull" and polytope is None:
        reason = f"Q unknown, reported as 0: Qhull could not build the grasp wrench space ({hull_problem})"
    else:
        reason = None

    weakest_facet: int | None = None
    ties: tuple[int, ...] = ()
    evaluated = rows[~np.isnan(forces[rows])]
    if evaluated.size:
        values = forces[evaluated]
        best = float(values.min())
        weakest_facet = int(evaluated[int(np.argmin(values))])
        ties = tuple(int(f) for f in evaluated[values <= best + TIE_TOLERANCE * max(abs(best), 1e-12)])
    q = float(forces[weakest_facet]) if (closure and weakest_facet is not None) else 0.0
    direction = None if weakest_facet is None else frozen(tws.direction(weakest_facet))
    point = None if weakest_facet is None else frozen(obj.centroids[weakest_facet])
    epsilon, volume = float("nan"), float("nan")
    if polytope is not None and metrics:
        epsilon, volume = polytope.inscribed_radius(), polytope.volume
    elif metrics:
        notes.append(f"epsilon and volume unavailable: {hull_problem}")
    end = time.perf_counter()
    return QualityResult(
        q=q,
        force_closure=bool(closure),
        reason=reason,
        weakest_facet=weakest_facet,
        weakest_facets=ties,
        weakest_point=point,
        direction=direction,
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


def _try_polytope(get: Callable[[], Polytope]) -> tuple[Polytope | None, str | None]:
    try:
        return get(), None
    except DegenerateHull as exn:
        return None, str(exn)


def _closure_reason(polytope: Polytope | None, hull_problem: str | None, method: str) -> str:
    """Why a grasp is not force closure, from its l1 pyramid hull (or the exact-cone test)."""
    if method == "conic":
        return (
            "not force closure: the exact friction cones do not span every wrench "
            "(no internal force strictly inside every cone, or fewer than 6 independent wrench directions)"
        )
    if polytope is None:
        return f"not force closure: degenerate grasp wrench space ({hull_problem})"
    if polytope.dim < 6:
        return (
            f"not force closure: the contact wrenches span only a {polytope.dim}-dimensional subspace "
            "of the 6-D wrench space"
        )
    return "not force closure: the origin lies on the boundary of the grasp wrench space"
