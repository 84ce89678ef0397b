r"""The exact separation of a link and the object: coal's witness points polished by alternating projections.

coal's GJK converges on a curved shape (a cylinder, a capsule, a sphere) only asymptotically: at its relative
tolerance of 1e-12 the witness points of a fingertip cylinder over an edge of the object are off by a few nm along
the edge, although the distance is right to 1e-16 m. The separation direction :math:`(x - c) / |x - c|` of the two
witnesses divides that error by the gap (50 um at the closing's target): 1e-5 rad of normal between two poses
1e-10 m apart, and Q moves by 1e-4 relative where it should not move by 1e-9.

The pair is therefore polished: from coal's point :math:`c_0` on the object,

.. math::

    x_{k+1} = \Pi_L(c_k), \qquad c_{k+1} = \Pi_O(x_{k+1}),

with :math:`\Pi_L` the closest point of the link's *core*, its shape shrunk by :data:`EDGE_RADIUS` (closed forms
for a box, a cylinder, a capsule and a sphere; :func:`closest_on_shape`), so that the pair is that of the link with
its edges rounded (the normal of a link's edge over an edge of the object then turns by at most
:math:`\delta / (d + \rho)` as the link moves by :math:`\delta`, not by :math:`\delta / d`), and :math:`\Pi_O`
the object's closest point within a few millimetres (:func:`project_onto`). The
direction is then read from the side whose feature is smooth (:func:`exact_separation`). For a convex link the
composition contracts the error by about :math:`d / (d + R)` per round (gap :math:`d`, the core's radius of
curvature :math:`R`), so a few rounds reach the rounding of the coordinates where the problem is well posed. Where
it is not (a flat face over a face, a cylinder nearly parallel to an edge) the point is then found in closed form:
over a face of the object, the core's support point along the face's inward normal and its foot on the face
(:func:`~egws.closing.features.support_point`); on an edge of the object, the edge's point closest to the core, by
bisection (:func:`~egws.closing.features.on_edge`). Where the support point's foot leaves the face (a link lying
across a curved object) and where the edge's point is one of its ends (a vertex), the faces and edges near are
searched for the least distance (:func:`~egws.closing.features.nearest_feature`). Other shapes (convex meshes) keep
coal's witnesses.
"""

from __future__ import annotations

from collections.abc import Callable

import coal
import numpy as np

from ..arrays import FloatArray
from ..proximity import closest_on_triangles
from .features import nearest_feature, on_edge, support_point
from .target import ObjectCollision

__all__ = [
    "EDGE_RADIUS",
    "LocalProjection",
    "POLISH_ROUNDS",
    "POLISH_STEP",
    "ProjectedPoint",
    "Projector",
    "closest_on_shape",
    "core_direction",
    "edge_inset",
    "exact_separation",
    "project_onto",
]

#: Radius [m] to which the edges of a box or a cylinder link are rounded for its contact normal: the normal of a
#: link's edge or rim over an edge of the object turns over this length, not over the gap (50 um), as the link
#: moves. Real fingers' edges are rounded by about a millimetre.
EDGE_RADIUS = 1e-3

#: Largest number of alternating-projection rounds; the loop stops earlier once the object's point moves by less
#: than :data:`POLISH_STEP`.
POLISH_ROUNDS = 2

#: A round that moves the object's point by less than this [m] ends the polish (the rounding of coordinates of a
#: decimetre is about 1e-17 m).
POLISH_STEP = 1e-16


def closest_on_shape(shape: coal.CollisionGeometry, p: FloatArray, inset: float = 0.0) -> FloatArray | None:
    r"""The closest point (3,) [m] of a coal shape (in its own frame), shrunk by ``inset`` [m], to a point ``p`` (3,).

    Box of half sides :math:`h - \rho`: :math:`\mathrm{clip}(p, -(h - \rho), h - \rho)`. Cylinder of radius
    :math:`r - \rho` and half length :math:`l - \rho` about :math:`z`: the radial part scaled to at most
    :math:`r - \rho`, :math:`z` clipped to :math:`[-(l - \rho), l - \rho]`. Capsule (the segment
    :math:`|z| \le l`, radius :math:`r`) and sphere: the closest point of the segment (the centre), moved by
    :math:`r` toward :math:`p` (these are round already: ``inset`` does not apply). None for other shapes, and for
    a point at a capsule's axis or a sphere's centre.
    """
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float) - inset
        return np.clip(p, -h, h)
    if isinstance(shape, coal.Cylinder):
        r, half = float(shape.radius) - inset, float(shape.halfLength) - inset
        radial = float(np.hypot(p[0], p[1]))
        scale = min(1.0, r / radial) if radial > 0.0 else 1.0
        return np.array([p[0] * scale, p[1] * scale, min(max(float(p[2]), -half), half)])
    if isinstance(shape, coal.Capsule | coal.Sphere):
        r = float(shape.radius)
        half = float(shape.halfLength) if isinstance(shape, coal.Capsule) else 0.0
        a = np.array([0.0, 0.0, min(max(float(p[2]), -half), half)])
        offset = p - a
        size = float(np.linalg.norm(offset))
        return None if size == 0.0 else a + (r / size) * offset
    return None


def edge_inset(shape: coal.CollisionGeometry) -> float:
    r"""The inset :math:`\rho` [m] of a shape's core: :data:`EDGE_RADIUS`, at most half its smallest half size."""
    if isinstance(shape, coal.Box):
        return min(EDGE_RADIUS, 0.5 * float(np.min(np.asarray(shape.halfSide, dtype=float))))
    if isinstance(shape, coal.Cylinder):
        return min(EDGE_RADIUS, 0.5 * float(shape.radius), 0.5 * float(shape.halfLength))
    return 0.0


#: The object's closest point (3,) [m] and the edge (2, 3) [m] holding it (its two ends; a vertex twice at a corner),
#: or None when the point lies inside a face (:func:`project_onto`).
ProjectedPoint = tuple[FloatArray, FloatArray | None]

#: Maps a point (3,) [m], a direction (3,) and a bound [m] to its :data:`ProjectedPoint` (:func:`project_onto`): the
#: direction chooses among facets that hold the point equally, the bound limits the search.
Projector = Callable[[FloatArray, FloatArray, float], ProjectedPoint]

#: Added [m] to the distance from a point to a point known on the object, the bound of the search for its closest
#: point (:func:`project_onto`).
BOUND_MARGIN = 1e-9


def exact_separation(
    shape: coal.CollisionGeometry, M: FloatArray, c: FloatArray, direction: FloatArray, project: Projector
) -> tuple[FloatArray, FloatArray] | None:
    r"""The object's contact point (3,) [m] with a link's rounded shape, from coal's ``c`` (3,), and the direction.

    ``M`` (4, 4) places the shape in the frame of ``c`` (the object frame), ``direction`` is coal's (toward the
    link) and ``project`` is :math:`\Pi_O` in that frame; :math:`\Pi_L` projects onto the shape's core (the shape
    shrunk by :func:`edge_inset`), so the pair is that of the shape with its edges rounded. After the rounds of the
    module docstring (:math:`c \leftarrow \Pi_O(\Pi_L(c))`), the direction (3,) from the object toward the link,
    unnormalised, is read from the side whose feature is smooth: :math:`x - c` with :math:`c = \Pi_O(x)` (the
    object's distance gradient at the core's point :math:`x`: the facet's normal) when :math:`c` lies inside a
    facet; otherwise, at an edge or a corner of the object, :math:`\Pi_L(c) - c`, the rounded link's normal at
    :math:`c`, a function of :math:`c` of Lipschitz constant at most :math:`1 / (d + \rho)`. Either is
    insensitive to the error the rounds leave along a flat direction of the problem (a cylinder nearly parallel
    to an edge). None when the shape has no closed-form projection (:func:`closest_on_shape`) or the pair
    degenerates (a point inside the core).
    """
    R, t = M[:3, :3], M[:3, 3]
    inset = edge_inset(shape)

    def core(p: FloatArray) -> FloatArray | None:
        local = closest_on_shape(shape, R.T @ (p - t), inset)
        return None if local is None else R @ local + t

    x, edge = None, None
    for _ in range(POLISH_ROUNDS):
        x = core(c)
        if x is None:
            return None
        gap = float(np.linalg.norm(x - c))  # c lies on the object: its closest point to x is no farther
        moved, edge = project(x, x - c if gap > 0.0 else direction, gap + BOUND_MARGIN)
        step = float(np.linalg.norm(moved - c))
        c = moved
        if step < POLISH_STEP:
            break
    if x is None:
        return None
    if edge is None:  # over a face: the core's lowest point, where the rounds converge slowly (a face nearly parallel)
        out = x - c
        lowest = _on_face(shape, M, inset, (c, out), project)
        if lowest is None and isinstance(project, LocalProjection):  # its foot on another face: every feature near
            near = (*project.triangles(project.facets), float(np.linalg.norm(out)))
            lowest = nearest_feature(shape, M, inset, core, near)
        if lowest is not None:
            c, out = lowest
    else:
        pair = _over_edge(shape, M, inset, core, (edge, project))
        if pair is None:
            return None
        c, out = pair
    if float(np.linalg.norm(out)) == 0.0:
        return None
    return c, out


def _over_edge(
    shape: coal.CollisionGeometry,
    M: FloatArray,
    inset: float,
    core: Callable[[FloatArray], FloatArray | None],
    where: tuple[FloatArray, Projector],
) -> tuple[FloatArray, FloatArray] | None:
    """The object's point (3,) on an edge (2, 3) [m] closest to the core and the direction (3,) toward the core.

    ``where`` holds the edge the rounds ended on and the projection. At one of the edge's ends (a vertex), where
    another edge or a face meeting there may take over, the faces and edges holding it are searched too
    (:func:`~egws.closing.features.nearest_feature`, with a :class:`LocalProjection`), so that the point passes a
    vertex continuously (a fingertip's rim along a cylinder's rim had its closest point jump by 0.2 mm there, and Q
    by 20 %).
    """
    edge, project = where
    c = on_edge(core, edge)
    on_core = core(c)
    if on_core is None:
        return None
    out = on_core - c
    at_end = bool(np.array_equal(c, edge[0]) or np.array_equal(c, edge[1]))
    if at_end and isinstance(project, LocalProjection):  # at a vertex: the faces and edges meeting there
        star = nearest_feature(
            shape, M, inset, core, (*project.triangles(project.holding(c)), float(np.linalg.norm(out)))
        )
        if star is not None:
            return star
    return c, out


def _on_face(
    shape: coal.CollisionGeometry,
    M: FloatArray,
    inset: float,
    pair: tuple[FloatArray, FloatArray],
    project: Projector,
) -> tuple[FloatArray, FloatArray] | None:
    r"""The object's point (3,) under the core's lowest point along the face normal, and the direction (3,).

    ``pair`` holds the rounds' point on the face (3,) and the direction (3,) from it, :math:`n` normalised; None
    when the new point leaves the face (the rounds' pair stands then).
    Against a plane the closest point of a convex core is its support point along :math:`-n`
    (:func:`~egws.closing.features.support_point`), exactly, however nearly parallel a flat side of it lies.
    """
    R, t = M[:3, :3], M[:3, 3]
    c, out = pair
    n = out / float(np.linalg.norm(out))
    local = support_point(shape, R.T @ -n, inset)
    if local is None:
        return None
    x = R @ local + t
    c, edge = project(x, n, float(np.linalg.norm(x - c)) + BOUND_MARGIN)
    if edge is not None or float(np.dot(x - c, n)) <= 0.0:
        return None
    direction = x - c
    if float(np.dot(direction, n)) < (1.0 - 1e-12) * float(np.linalg.norm(direction)):  # another face
        return None
    return c, direction


def core_direction(shape: coal.CollisionGeometry, M: FloatArray, p: FloatArray) -> FloatArray | None:
    r"""The unit direction (3,) from a point ``p`` (3,) [m] toward the closest point of a shape's core, or None.

    :math:`(\Pi_L(p) - p) / |\Pi_L(p) - p|` with :math:`\Pi_L` the core's projection (:func:`edge_inset`,
    :func:`closest_on_shape`), ``M`` (4, 4) the shape's placement in the frame of ``p``: the rounded link's normal
    seen from ``p``. None without a closed form, or for a point inside the core.
    """
    R, t = M[:3, :3], M[:3, 3]
    local = closest_on_shape(shape, R.T @ (p - t), edge_inset(shape))
    if local is None:
        return None
    out = R @ local + t - p
    size = float(np.linalg.norm(out))
    return None if size == 0.0 else out / size


class LocalProjection:
    r""":math:`\Pi_O` near a point ``centre`` (3,) [m] of the object, the triangles within ``radius`` [m] found once.

    A query at ``x`` within ``bound`` whose ball lies inside the searched one (:math:`|x - c| + b \le r`) projects
    onto those triangles only (every triangle within ``bound`` of ``x`` is among them, so the answer is that of
    the whole mesh); any other query searches the mesh. See :func:`project_onto` for what it returns.
    """

    def __init__(self, target: ObjectCollision, centre: FloatArray, radius: float) -> None:
        self.target, self.centre, self.radius = target, np.asarray(centre, dtype=float), float(radius)
        _, near = target._near_triangles(self.centre[None, :], np.array([self.radius]))
        self.facets = target.facet_of_triangle[near]

    def triangles(self, facets: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """The corners (k, 3, 3) [m] and outward unit normals (k, 3) of the object's ``facets`` (k,)."""
        return self.target.triangles[facets], np.asarray(self.target.obj.normals, dtype=float)[facets]

    def holding(self, point: FloatArray) -> np.ndarray:
        """The searched facets (k,) within 1e-12 m of ``point`` (3,) [m] (those meeting at a vertex or an edge)."""
        facets = self.facets
        if not len(facets):
            return facets
        on, _, _ = closest_on_triangles(self.target.obj, np.broadcast_to(point, (len(facets), 3)), facets)
        return facets[np.linalg.norm(on - point, axis=1) <= 1e-12]

    def __call__(self, x: FloatArray, outward: FloatArray, bound: float) -> ProjectedPoint:
        """The :data:`ProjectedPoint` of ``x`` (3,) [m] (facets holding it equally: the one closest to ``outward``)."""
        x = np.asarray(x, dtype=float)
        if float(np.linalg.norm(x - self.centre)) + bound <= self.radius:
            return _projected(self.target, x, outward, self.facets)
        _, near = self.target._near_triangles(x[None, :], np.array([bound + 1e-12]))
        return _projected(self.target, x, outward, self.target.facet_of_triangle[near])


def project_onto(target: ObjectCollision, x: FloatArray, outward: FloatArray, bound: float) -> ProjectedPoint:
    """The object's closest point (3,) [m] to ``x`` (3,) within ``bound`` [m], and the edge it lies on.

    The edge is None when the point lies inside a face: every barycentric of the point in its facet above
    1e-12, or every facet holding it (within 1e-12 m) of the same normal (to 1e-12); otherwise the ends (2, 3) [m]
    of the facet's edge holding it (a vertex twice at a corner). Of facets holding the point equally, the one whose
    outward normal is closest to ``outward`` (3,) is taken (as :meth:`ObjectCollision.closest_points` does); ``x``
    itself, at a corner, when no facet lies within ``bound``.
    """
    x = np.asarray(x, dtype=float)
    _, near = target._near_triangles(x[None, :], np.array([bound + 1e-12]))
    return _projected(target, x, outward, target.facet_of_triangle[near])


def _projected(target: ObjectCollision, x: FloatArray, outward: FloatArray, facets: np.ndarray) -> ProjectedPoint:
    """:func:`project_onto` over the candidate ``facets`` (k,): one vectorised projection."""
    if not len(facets):
        return x, np.vstack([x, x])
    points, bary, tri = closest_on_triangles(target.obj, np.broadcast_to(x, (len(facets), 3)), facets)
    d = np.linalg.norm(points - x, axis=1)
    normals = np.asarray(target.obj.normals)[facets]
    holding = d <= d.min() + 1e-12
    best = int(np.argmax(np.where(holding, normals @ outward, -np.inf)))
    if np.min(bary[best]) > 1e-12 or np.all(normals[holding] @ normals[best] >= 1.0 - 1e-12):
        return points[best], None  # inside a facet, or on an edge between coplanar facets: inside the face
    ends = tri[best][bary[best] > 1e-12]
    return points[best], (np.vstack([ends, ends]) if len(ends) == 1 else ends[:2])
