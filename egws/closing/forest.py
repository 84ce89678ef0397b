r"""A large mesh's triangles as a forest of small coal BVHs over spatial chunks, each built on its first query.

Building one coal ``BVHModelOBBRSS`` costs about 7 us per triangle (1.4 s at 200k facets), while a closing asks
the object's BVH only a few dozen distances, near the few places the fingers touch. :class:`BVHForest` splits the
triangles into chunks of at most :data:`CHUNK_TRIANGLES` by median cuts of their centroids along the longest side
(a k-d tree), keeps each chunk's bounding box, and builds a chunk's BVH only when a query cannot rule the chunk out:

.. math::

    d(S, M) = \min_c d(S, M_c), \qquad d(S, M_c) \ge d(S, B_c) \ge |x_S - B_c| - \rho_S,

with :math:`B_c` the chunk's box, :math:`x_S, \rho_S` the shape's bounding sphere. Chunks are visited by
increasing sphere bound; one whose sphere bound, or box distance less :data:`BOX_SLACK` (plus
:data:`BOX_SLACK_RELATIVE` of it: both GJK results are accurate to about 1e-6 m), is not below the best distance so
far is skipped. Each chunk's BVH holds the mesh's own coordinates in the object frame, so a positive distance is
the minimum of coal's per-triangle distances as with one BVH (only between triangles tied to the last bit, the
closest point on a shared edge, may another one be reported). An intersecting shape gets the negative distance of
the first chunk found to intersect it, as one BVH gives that of the first node it finds (its bounding volumes'
distances, never negative, then rule out every other): a depth of some intersecting triangle, not the deepest.

coal's query of a shape against a BVH tests every triangle whose bounding volume meets the shape's (its box in
the mesh frame): a finger link over a fine scan meets hundreds, each a GJK run (about 5 ms a query at 200k
facets). A shape with a distance field :math:`f` (:mod:`egws.closing.fields`: a box, cylinder, capsule or sphere)
is sieved instead. Each chunk's triangles are cut into leaves of at most :data:`LEAF_TRIANGLES` (on the chunk's
first query), each inside a sphere :math:`(c_j, r_j)`, and each triangle lies in the sphere of its centroid
:math:`g_t` and farthest corner :math:`\rho_t`. The field at a point of the surface (a centroid, a corner) is an
upper bound :math:`u` of the distance, first read at the centroids of the leaf of least :math:`f(c_j) - r_j` in the
chunk of least bound :math:`\max(|x_S - B_c| - \rho_S,\ f(m_c) - h_c)` (:math:`m_c, h_c` the centre and half
diagonal of its box). Then, each set kept when its lower bound is at most :math:`u` plus :data:`BOX_SLACK` (and
:data:`BOX_SLACK_RELATIVE` of it), :math:`u` lowered at every stage: the chunks by their bound, their leaves by
:math:`f(c_j) - r_j`, the triangles by the tangent plane of :math:`f` at their centroid
(:func:`~egws.closing.fields.plane_bounds`, within second order of the distance). coal is asked the kept
triangles one by one in the order of their bounds, while the bound less the margin is below the best
distance. Each is asked as a one-triangle BVH of its corners (kept for the next queries), which is coal's own
leaf test of the chunk's BVH: the same distance, witness points and normal, the nearest of the same triangles
(ties as above). A shape found to intersect a triangle is asked of the chunks' BVHs as above, for their negative
distance.
"""

from __future__ import annotations

from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from .fields import Field, field_of, gradients, plane_bounds

__all__ = [
    "BOX_SLACK",
    "BOX_SLACK_RELATIVE",
    "CHUNK_TRIANGLES",
    "LEAF_TRIANGLES",
    "MOTION_MARGIN",
    "SINGLE_TRIANGLES",
    "BVHForest",
    "chunk_triangles",
]

#: Most triangles of one chunk: a 200k-facet scan is cut into 64 chunks, of which a closing builds about ten.
CHUNK_TRIANGLES = 4096

#: Margin [m] taken off a distance to a chunk's box before it rules the chunk out (GJK's accuracy on both sides).
BOX_SLACK = 1e-5

#: Relative part of the margin of :data:`BOX_SLACK`.
BOX_SLACK_RELATIVE = 1e-3

#: Most triangles of a leaf of a chunk's sieve (:class:`BVHForest`): about 2 mm across at 200k facets.
LEAF_TRIANGLES = 32

#: Most one-triangle BVHs kept for the sieve's next queries (about 1.7 KB each: at most 14 MB); past it they are
#: dropped and built again as asked (7 us each).
SINGLE_TRIANGLES = 8192


#: Margin [m] beyond a sieved query's bound within which its triangles are kept for the same shape's next queries:
#: while the shape has moved by at most half of it relative to the object, only those can hold its nearest.
MOTION_MARGIN = 2e-4


def _slack(d: float) -> float:
    """The margin [m] of :data:`BOX_SLACK` at a distance ``d`` [m]."""
    return BOX_SLACK + BOX_SLACK_RELATIVE * abs(d)


def chunk_triangles(centroids: FloatArray, size: int | None = None) -> list[np.ndarray]:
    """Indices of the triangles of each chunk: halves at the median centroid along the longest side, until small.

    The longest side is read from about 1024 of a chunk's centroids (a spread sample).

    Parameters
    ----------
    centroids
        Triangle centroids [m], shape (T, 3) (or any points, shape (T, d)).
    size
        Most triangles of a chunk (>= 1); default :data:`CHUNK_TRIANGLES`.
    """
    size = CHUNK_TRIANGLES if size is None else int(size)
    columns = np.ascontiguousarray(np.asarray(centroids, dtype=float).T)  # (3, T): row-wise reductions are fast
    chunks, todo = [], [np.arange(len(columns[0]))]
    while todo:
        index = todo.pop()
        if len(index) <= size:
            chunks.append(index)
            continue
        sample = columns[:, index[:: max(1, len(index) // 1024)]]  # about 1024 centroids tell the longest side
        axis = int(np.argmax(sample.max(axis=1) - sample.min(axis=1)))
        half = len(index) // 2
        order = np.argpartition(columns[axis, index], half)
        todo.extend([index[order[half:]], index[order[:half]]])
    return chunks


class _Leaves(NamedTuple):
    """A chunk's triangles cut into leaves (:data:`LEAF_TRIANGLES`), each within a sphere."""

    rows: np.ndarray  # (n,) the chunk's rows of ``triangles``, leaf by leaf
    leaf: np.ndarray  # (n,) the leaf of each
    centres: FloatArray  # (m, 3) [m] the centre of each leaf's corner box
    radii: FloatArray  # (m,) [m] the largest distance of a leaf's corner from its centre


class _Recent(NamedTuple):
    """A shape's last full sieve: where it was and the triangles within :data:`MOTION_MARGIN` of its bound."""

    shape: coal.ShapeBase  # held, so that its id names it
    rotation: FloatArray  # (3, 3) the object frame's rotation in the shape's then
    centre: FloatArray  # (3,) [m] the shape's bounding-sphere centre then, object frame
    rows: np.ndarray  # the rows kept


class BVHForest:
    r"""Triangles in spatial chunks, each with its bounding box and a coal BVH built on first need.

    Parameters
    ----------
    vertices
        Vertex positions [m] in the object frame, shape (V, 3).
    triangles
        Vertex indices of each triangle, shape (T, 3).
    size
        Most triangles of a chunk; default :data:`CHUNK_TRIANGLES`.
    """

    def __init__(self, vertices: FloatArray, triangles: np.ndarray, size: int | None = None) -> None:
        self.vertices = np.asarray(vertices, dtype=float)
        self.triangles = np.asarray(triangles)
        corners = self.vertices[self.triangles]  # (T, 3, 3)
        self._centroid = corners.mean(axis=1)  # (T, 3): a point of each triangle
        self._offsets = corners - self._centroid[:, None, :]  # (T, 3, 3): its corners less its centroid
        self.chunks = chunk_triangles(self._centroid, size)
        a, b, c = corners[:, 0].T, corners[:, 1].T, corners[:, 2].T  # (3, T) each
        low, high = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
        self.lower = np.array([low[:, c].min(axis=1) for c in self.chunks])  # (C, 3)
        self.upper = np.array([high[:, c].max(axis=1) for c in self.chunks])
        self._boxes = [coal.Box(*np.maximum(u - lo, 1e-12)) for lo, u in zip(self.lower, self.upper, strict=True)]
        self._box_at = [
            coal.Transform3s(np.eye(3), 0.5 * (lo + u)) for lo, u in zip(self.lower, self.upper, strict=True)
        ]
        self._middle = 0.5 * (self.lower + self.upper)  # (C, 3) box centres
        self._half_diagonal = 0.5 * np.linalg.norm(self.upper - self.lower, axis=1)  # (C,)
        self._bvh: list[coal.BVHModelOBBRSS | None] = [None] * len(self.chunks)
        self._leaves: list[_Leaves | None] = [None] * len(self.chunks)
        self._singles: dict[int, coal.BVHModelOBBRSS] = {}  # row -> its one-triangle BVH
        self._recent: dict[int, _Recent] = {}  # id of a shape -> its last full sieve
        self._box_result = coal.DistanceResult()

    @property
    def built(self) -> int:
        """How many chunks have their BVH built."""
        return sum(b is not None for b in self._bvh)

    def bvh(self, c: int) -> coal.BVHModelOBBRSS:
        """Chunk ``c``'s BVH (its triangles and their corners, at the mesh's coordinates), built on the first call."""
        model = self._bvh[c]
        if model is None:
            used, local = np.unique(self.triangles[self.chunks[c]], return_inverse=True)
            model = coal.BVHModelOBBRSS()
            model.beginModel(len(self.chunks[c]), len(used))
            model.addVertices(self.vertices[used])
            model.addTriangles(local.reshape(-1, 3))
            model.endModel()
            self._bvh[c] = model
        return model

    def leaves(self, c: int) -> _Leaves:
        """Chunk ``c``'s leaves (median cuts of its centroids, as :func:`chunk_triangles`), built on the first call."""
        found = self._leaves[c]
        if found is None:
            chunk = self.chunks[c]
            corners = self.vertices[self.triangles[chunk]]  # (n, 3, 3)
            parts = chunk_triangles(corners.mean(axis=1), LEAF_TRIANGLES)
            order = np.concatenate(parts)
            leaf = np.repeat(np.arange(len(parts)), [len(p) for p in parts])
            boxes = [corners[p].reshape(-1, 3) for p in parts]
            centres = np.array([0.5 * (b.min(axis=0) + b.max(axis=0)) for b in boxes])
            radii = np.array([np.linalg.norm(b - m, axis=1).max() for b, m in zip(boxes, centres, strict=True)])
            found = self._leaves[c] = _Leaves(chunk[order], leaf, centres, radii)
        return found

    def single(self, row: int) -> coal.BVHModelOBBRSS:
        """A BVH of triangle ``row`` alone (its corners at the mesh's coordinates), kept for the next queries."""
        model = self._singles.get(row)
        if model is None:
            if len(self._singles) >= SINGLE_TRIANGLES:
                self._singles.clear()
            model = coal.BVHModelOBBRSS()
            model.beginModel(1, 3)
            model.addVertices(self.vertices[self.triangles[row]])
            model.addTriangles(np.array([[0, 1, 2]]))
            model.endModel()
            self._singles[row] = model
        return model

    def distance(
        self,
        place: pin.SE3,
        shape: coal.ShapeBase,
        placement: pin.SE3,
        request: coal.DistanceRequest,
        centre: FloatArray,
        radius: float,
    ) -> tuple[float, coal.DistanceResult | None, int]:
        r"""Distance [m] of ``shape`` to the triangles (negative: intersecting), coal's result and the triangle.

        ``place`` places the object and ``placement`` the shape, as in ``coal.distance``; ``centre`` (3,) [m] (object
        frame) and ``radius`` [m] bound the shape. Returns the distance, the result of the query that found the
        nearest triangle (its witness points and normal) and that triangle's row of ``triangles``. A shape with a
        distance field is sieved (module docstring), unless it intersects the mesh.
        """
        gap = np.linalg.norm(np.maximum(np.maximum(self.lower - centre, centre - self.upper), 0.0), axis=1) - radius
        field = field_of(shape)
        if field is not None:
            found = self._sieve(place, shape, placement, request, field, (gap, centre, radius))
            if found is not None:
                return found
        return self._descend(place, shape, placement, request, gap)

    def _sieve(
        self,
        place: pin.SE3,
        shape: coal.ShapeBase,
        placement: pin.SE3,
        request: coal.DistanceRequest,
        field: Field,
        sphere: tuple[FloatArray, FloatArray, float],
    ) -> tuple[float, coal.DistanceResult | None, int] | None:
        """The sieved distance of :meth:`distance` (module docstring); None when the shape intersects a triangle.

        ``sphere`` holds the chunks' bounding-sphere bounds (C,) [m], the shape's sphere centre (3,) [m] and radius.
        """
        local = placement.actInv(place)  # the object frame in the shape's
        R, t = np.asarray(local.rotation), np.asarray(local.translation)
        rows, lower = self._candidates(shape, R, t, field, sphere)
        best, found, triangle = np.inf, None, -1
        spare = coal.DistanceResult()
        for i in np.argsort(lower, kind="stable").tolist():
            if lower[i] - _slack(lower[i]) >= best:
                break
            row = int(rows[i])
            spare.clear()
            d = float(coal.distance(self.single(row), place, shape, placement, request, spare))
            if not d >= 0.0:  # intersecting (or a failed GJK): as the chunks' BVHs do
                return None
            if d < best:
                best, triangle = d, row
                found, spare = spare, (coal.DistanceResult() if found is None else found)
        return best, found, triangle

    def _candidates(
        self,
        shape: coal.ShapeBase,
        R: FloatArray,
        t: FloatArray,
        field: Field,
        sphere: tuple[FloatArray, FloatArray, float],
    ) -> tuple[np.ndarray, FloatArray]:
        r"""The rows (n,) that may hold the nearest triangle, and their plane bounds [m] (n,) (module docstring).

        ``R`` (3, 3) and ``t`` (3,) take the object frame to the shape's, whose distance field is ``field``. The
        shape's last full sieve is reused while it has moved by at most :math:`\delta = \|R - R_0\|_F \rho +
        |x - x_0| \le` :data:`MOTION_MARGIN` / 2 since (:math:`x, \rho` its bounding sphere): each triangle's
        distance has moved by at most :math:`\delta`, and those left out were more than the margin beyond its bound.
        """
        gap, centre, radius = sphere
        recent = self._recent.get(id(shape))
        if recent is not None and recent.shape is shape:
            moved = float(np.linalg.norm(R - recent.rotation)) * radius + float(np.linalg.norm(centre - recent.centre))
            if moved <= 0.5 * MOTION_MARGIN:
                rows, lower, upper = self._plane_bounds(recent.rows, R, t, field)
                keep = lower <= upper + _slack(upper)
                return rows[keep], lower[keep]
        rows, lower, upper = self._plane_bounds(self._near_leaves(R, t, field, gap), R, t, field)
        kept = lower <= upper + _slack(upper) + MOTION_MARGIN
        self._recent[id(shape)] = _Recent(shape, R, np.array(centre, dtype=float), rows[kept])
        keep = lower <= upper + _slack(upper)
        return rows[keep], lower[keep]

    def _near_leaves(self, R: FloatArray, t: FloatArray, field: Field, gap: FloatArray) -> np.ndarray:
        r"""The rows of the leaves of bound at most the upper bound :math:`u` plus its slack and :data:`MOTION_MARGIN`.

        :math:`u` starts from the centroids of the leaf of least bound in the chunk of least bound (a centroid is a
        point of its triangle); ``gap`` (C,) holds the chunks' bounding-sphere bounds [m].
        """
        bound = np.maximum(gap, field.distance(self._middle @ R.T + t) - self._half_diagonal)
        first = self.leaves(int(np.argmin(bound)))
        least = int(np.argmin(field.distance(first.centres @ R.T + t) - first.radii))
        upper = float(np.min(field.distance(self._centroid[first.rows[first.leaf == least]] @ R.T + t)))
        reach = upper + _slack(upper) + MOTION_MARGIN
        chunks = [self.leaves(c) for c in np.flatnonzero(bound <= reach).tolist()]
        f = field.distance(np.concatenate([leaves.centres for leaves in chunks]) @ R.T + t)
        f -= np.concatenate([leaves.radii for leaves in chunks])
        near = np.split(f <= reach, np.cumsum([len(leaves.radii) for leaves in chunks])[:-1])
        return np.concatenate([leaves.rows[n[leaves.leaf]] for leaves, n in zip(chunks, near, strict=True)])

    def _plane_bounds(
        self, rows: np.ndarray, R: FloatArray, t: FloatArray, field: Field
    ) -> tuple[np.ndarray, FloatArray, float]:
        """The rows, their plane bounds [m] and the least field value at their centroids [m] (an upper bound)."""
        local = self._centroid[rows] @ R.T + t
        f = field.distance(local)
        lower = plane_bounds(f, gradients(field, local, f) @ R, self._offsets[rows])  # gradients in the object frame
        return rows, lower, float(f.min(initial=np.inf))

    def _descend(
        self,
        place: pin.SE3,
        shape: coal.ShapeBase,
        placement: pin.SE3,
        request: coal.DistanceRequest,
        gap: FloatArray,
    ) -> tuple[float, coal.DistanceResult | None, int]:
        """The distance of :meth:`distance` from the chunks' BVHs, nearest box first (module docstring)."""
        best, found, triangle = np.inf, None, -1
        for c in np.argsort(gap, kind="stable").tolist():
            if gap[c] >= best:
                break
            self._box_result.clear()
            box = float(
                coal.distance(self._boxes[c], place * self._box_at[c], shape, placement, request, self._box_result)
            )
            if box - BOX_SLACK - BOX_SLACK_RELATIVE * abs(box) >= best:
                continue
            result = coal.DistanceResult()
            d = float(coal.distance(self.bvh(c), place, shape, placement, request, result))
            if d < best:
                best, found, triangle = d, result, int(self.chunks[c][result.b1])
            if best < 0.0:  # intersecting: as one BVH, whose bounds (>= 0) then rule out every other node
                break
        return best, found, triangle
