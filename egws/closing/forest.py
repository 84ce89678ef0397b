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
"""

from __future__ import annotations

import coal
import numpy as np

from ..arrays import FloatArray

__all__ = ["BOX_SLACK", "BOX_SLACK_RELATIVE", "CHUNK_TRIANGLES", "BVHForest", "chunk_triangles"]

#: Most triangles of one chunk: a 200k-facet scan is cut into 64 chunks, of which a closing builds about ten.
CHUNK_TRIANGLES = 4096

#: Margin [m] taken off a distance to a chunk's box before it rules the chunk out (GJK's accuracy on both sides).
BOX_SLACK = 1e-5

#: Relative part of the margin of :data:`BOX_SLACK`.
BOX_SLACK_RELATIVE = 1e-3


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
        self.chunks = chunk_triangles(corners.mean(axis=1), size)
        a, b, c = corners[:, 0].T, corners[:, 1].T, corners[:, 2].T  # (3, T) each
        low, high = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
        self.lower = np.array([low[:, c].min(axis=1) for c in self.chunks])  # (C, 3)
        self.upper = np.array([high[:, c].max(axis=1) for c in self.chunks])
        self._boxes = [coal.Box(*np.maximum(u - lo, 1e-12)) for lo, u in zip(self.lower, self.upper, strict=True)]
        self._box_at = [
            coal.Transform3s(np.eye(3), 0.5 * (lo + u)) for lo, u in zip(self.lower, self.upper, strict=True)
        ]
        self._bvh: list[coal.BVHModelOBBRSS | None] = [None] * len(self.chunks)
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

    def distance(
        self,
        place: coal.Transform3s,
        shape: coal.ShapeBase,
        placement: coal.Transform3s,
        request: coal.DistanceRequest,
        centre: FloatArray,
        radius: float,
    ) -> tuple[float, coal.DistanceResult | None, int]:
        r"""Distance [m] of ``shape`` to the triangles (negative: intersecting), coal's result and the triangle.

        ``place`` places the object and ``placement`` the shape, as in ``coal.distance``; ``centre`` (3,) [m] (object
        frame) and ``radius`` [m] bound the shape. Returns the distance, the result of the chunk holding the nearest
        triangle (its witness points and normal) and that triangle's row of ``triangles``.
        """
        gap = np.linalg.norm(np.maximum(np.maximum(self.lower - centre, centre - self.upper), 0.0), axis=1) - radius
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
