r"""The object's side of the collision queries: its coal BVH, its convex hull and its facet lookups.

:class:`ObjectCollision` is built once per object (:class:`~egws.closing.ClosingScene`), its hull by
:mod:`egws.closing.hull`; the hand's side is :class:`~egws.closing.collision.HandCollision`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import coal
import numpy as np

from ..arrays import FloatArray
from ..mesh import ObjectModel
from ..proximity import closest_on_triangles, surface_data
from .forest import BVHForest
from .hull import object_hull

__all__ = [
    "FOREST_FACETS",
    "TREE_TRIANGLES",
    "ObjectCollision",
    "winding_numbers",
]


#: Meshes with more valid facets than this get a :class:`~egws.closing.forest.BVHForest` (chunk BVHs built on
#: their first query) instead of one BVH, whose build (about 7 us per facet) would dominate a first evaluation.
FOREST_FACETS = 50_000

#: Meshes with more valid facets than this find the triangles near a point with a k-d tree of their centroids
#: (:meth:`ObjectCollision.slab_points`, :meth:`ObjectCollision.closest_points`) instead of testing every one.
TREE_TRIANGLES = 20_000


def winding_numbers(points: FloatArray, triangles: FloatArray) -> FloatArray:
    r"""Generalised winding numbers of points with respect to a triangle mesh, shape (P,).

    .. math::

        w(x) = \frac{1}{4\pi} \sum_f \Omega_f(x), \qquad
        \tan\frac{\Omega_f}{2} = \frac{a \cdot (b \times c)}
        {|a||b||c| + (a \cdot b)|c| + (b \cdot c)|a| + (c \cdot a)|b|},

    with :math:`a, b, c` the vertices of facet :math:`f` minus :math:`x` (van Oosterom and Strackee): about 1
    inside a closed outward mesh, 0 outside.

    Parameters
    ----------
    points
        Query points [m], shape (P, 3).
    triangles
        Vertices of each facet [m], shape (F, 3, 3).
    """
    if len(points) == 0:
        return np.zeros(0)
    rel = triangles[None, :, :, :] - points[:, None, None, :]  # (P, F, 3, 3)
    a, b, c = rel[..., 0, :], rel[..., 1, :], rel[..., 2, :]
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    det = _dot(a, np.cross(b, c))
    denom = la * lb * lc + _dot(a, b) * lc + _dot(b, c) * la + _dot(c, a) * lb
    return np.sum(2.0 * np.arctan2(det, denom), axis=1) / (4.0 * np.pi)


def merge_coincident(vertices: FloatArray, decimals: int = 12) -> np.ndarray:
    """One index per distinct vertex rounded to ``decimals`` (their rank in lexicographic order), shape (V,).

    The inverse of ``np.unique(np.round(vertices, decimals), axis=0)``, by one lexicographic sort of the columns.
    """
    if len(vertices) == 0:
        return np.zeros(0, dtype=np.intp)
    x, y, z = np.round(np.asarray(vertices, dtype=float), decimals).T
    order = np.lexsort((z, y, x))
    xs, ys, zs = x[order], y[order], z[order]
    start = np.r_[True, (xs[1:] != xs[:-1]) | (ys[1:] != ys[:-1]) | (zs[1:] != zs[:-1])]
    merged = np.empty(len(order), dtype=np.intp)
    merged[order] = np.cumsum(start) - 1
    return merged


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    """Row-wise dot product of two (P, F, 3) arrays, shape (P, F)."""
    return np.einsum("pfi,pfi->pf", u, v)


class ObjectCollision:
    """The object's coal BVH (zero-area facets left out) and its facet lookups, built once per object.

    Parameters
    ----------
    obj
        The object model, in its own frame [m].
    """

    def __init__(self, obj: ObjectModel) -> None:
        self.obj = obj
        vertices, faces = np.asarray(obj.vertices, dtype=float), np.asarray(obj.faces)
        valid = np.flatnonzero(np.asarray(obj.valid))
        self.facet_of_triangle = valid  # (T,) input facet of each BVH triangle
        self.bvh: coal.BVHModelOBBRSS | None = None
        self.forest: BVHForest | None = None
        if len(valid) > FOREST_FACETS:
            self.forest = BVHForest(vertices, faces[valid])
        else:
            self.bvh = coal.BVHModelOBBRSS()
            self.bvh.beginModel(len(valid), len(vertices))
            self.bvh.addVertices(vertices)
            self.bvh.addTriangles(faces[valid])
            self.bvh.endModel()
        self.triangles = vertices[faces]  # (F, 3, 3)
        self.lower, self.upper = np.min(vertices, axis=0), np.max(vertices, axis=0)
        # valid facets around each vertex (coincident vertices merged), as CSR arrays
        self._merged_vertex = merge_coincident(vertices)
        self.hull = object_hull(vertices, faces[valid], np.asarray(obj.normals)[valid], self._merged_vertex)
        corners = self._merged_vertex[faces[valid]].reshape(-1)
        order = np.argsort(corners, kind="stable")
        self._vertex_facets = np.repeat(valid, 3)[order]
        self._vertex_start = np.searchsorted(corners[order], np.arange(self._merged_vertex.max() + 2))
        self._around: dict[int, np.ndarray] = {}  # facet -> the valid facets sharing a corner with it
        # bounding spheres of the BVH's triangles, for the nearest-point search of closest_points
        triangles = self.triangles[valid]
        self._centroid = triangles.mean(axis=1)
        self._reach = np.linalg.norm(triangles - self._centroid[:, None, :], axis=-1).max(axis=1)
        self._tree: Any = None  # a k-d tree of the centroids of a large mesh, built on its first use

    def distance(
        self,
        place: coal.Transform3s,
        shape: coal.ShapeBase,
        placement: coal.Transform3s,
        request: coal.DistanceRequest,
        result: coal.DistanceResult,
        sphere: tuple[FloatArray, float] | None,
    ) -> tuple[float, coal.DistanceResult, int]:
        """Distance [m] of ``shape`` to the object's triangles (negative: intersecting), coal's result, the facet.

        ``place`` places the object and ``placement`` the shape, as in ``coal.distance``; ``sphere`` is the shape's
        bounding sphere (centre (3,) [m] in the object frame, radius [m]), read by the forest of a large mesh only
        (:class:`~egws.closing.forest.BVHForest`). One BVH writes into ``result``; the forest returns the result of
        the chunk holding the nearest triangle. The facet is the input facet of coal's nearest triangle.
        """
        if self.forest is not None:
            if sphere is None:
                raise ValueError("the forest of a large mesh needs the shape's bounding sphere")
            d, found, triangle = self.forest.distance(place, shape, placement, request, *sphere)
            return d, found if found is not None else result, int(self.facet_of_triangle[triangle])
        result.clear()
        d = float(coal.distance(self.bvh, place, shape, placement, request, result))
        return d, result, int(self.facet_of_triangle[result.b1])

    def inside(self, points: FloatArray) -> np.ndarray:
        r"""Which points [m] (P, 3) lie inside the object: in its bounding box and of winding number > 1/2."""
        candidates = np.flatnonzero(np.all((points >= self.lower) & (points <= self.upper), axis=1))
        out = np.zeros(len(points), dtype=bool)
        out[candidates] = winding_numbers(points[candidates], self.triangles[self.facet_of_triangle]) > 0.5
        return out

    def slab_points(self, origin: FloatArray, normal: FloatArray, radius: float, width: float) -> FloatArray:
        r"""The object's surface within ``width`` [m] below the plane through ``origin`` normal to ``normal`` (3,).

        Of the triangles whose bounding sphere reaches within ``radius`` [m] of ``origin``, the corners of height
        :math:`h = (v - o) \cdot n \ge -w` and the crossings of their edges with the plane :math:`h = -w`,
        shape (p, 3): the object's side of a contact patch (:mod:`egws.closing.patches`).
        """
        _, near = self._near_triangles(np.asarray(origin, dtype=float)[None, :], np.array([float(radius)]))
        triangles = self.triangles[self.facet_of_triangle[near]]  # (T, 3, 3)
        h = (triangles - origin) @ normal + width  # >= 0 inside the slab
        corners = triangles[h >= 0.0]
        a, b = triangles, np.roll(triangles, -1, axis=1)
        ha, hb = h, np.roll(h, -1, axis=1)
        crossing = ha * hb < 0.0
        t = (ha / np.where(crossing, ha - hb, 1.0))[..., None]
        return np.vstack([corners, (a + t * (b - a))[crossing]])

    def closest_points(
        self, points: FloatArray, bound: FloatArray, outward: FloatArray
    ) -> tuple[np.ndarray, FloatArray, FloatArray]:
        r"""Closest points of the object's surface to points [m] (P, 3): facets (P,), points (P, 3), distances (P,).

        Only the triangles whose bounding sphere (centre :math:`c_t`, radius :math:`\rho_t`) can hold a point
        within ``bound`` (P,) [m], :math:`|x - c_t| - \rho_t \le` bound, are searched: a point farther than its
        bound from the surface gets facet -1, a NaN point and an infinite distance. Of the facets holding a
        closest point (an edge or a vertex), the one whose outward normal is closest to ``outward`` (3,) is given,
        as in :meth:`contact_facet`.
        """
        p, t = self._near_triangles(points, np.asarray(bound, dtype=float) + 1e-12)
        facets = self.facet_of_triangle[t]
        near, _, _ = closest_on_triangles(self.obj, points[p], facets)
        d = np.linalg.norm(near - points[p], axis=1)
        least = np.full(len(points), np.inf)
        np.minimum.at(least, p, d)
        holding = d <= least[p] + 1e-9
        score = np.where(holding, np.asarray(self.obj.normals)[facets] @ outward, -np.inf)
        order = np.lexsort((-score, p))
        found = np.isfinite(least)
        first = order[np.searchsorted(p[order], np.flatnonzero(found))]
        facet_out, point_out = np.full(len(points), -1, dtype=int), np.full((len(points), 3), np.nan)
        facet_out[found], point_out[found], least[found] = facets[first], near[first], d[first]
        return facet_out, point_out, least

    def _near_triangles(self, points: FloatArray, limits: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        r"""Pairs (point, triangle) with :math:`|x_p - c_t| - \rho_t \le` ``limits[p]``, sorted, as (n,) each.

        ``points`` (P, 3) [m], ``limits`` (P,) [m]. A mesh of more than :data:`TREE_TRIANGLES` triangles asks a k-d
        tree of the centroids for the candidates within the limit plus the largest :math:`\rho_t`, then keeps the
        pairs of the same test: the same pairs as testing every triangle.
        """
        if len(self._centroid) <= TREE_TRIANGLES:
            gap = np.linalg.norm(points[:, None, :] - self._centroid[None, :, :], axis=-1) - self._reach[None, :]
            p, t = np.nonzero(gap <= limits[:, None])
            return p, t
        from scipy.spatial import cKDTree

        if self._tree is None:  # proximity's tree holds the same centroids (the valid facets, in order) above its size
            shared = surface_data(self.obj).tree
            self._tree = shared if shared is not None else cKDTree(self._centroid)
        reach = float(self._reach.max())
        found = self._tree.query_ball_point(points, np.maximum(limits, 0.0) + reach)
        p = np.repeat(np.arange(len(points)), [len(f) for f in found])
        t = np.concatenate([np.sort(np.asarray(f, dtype=np.intp)) for f in found] + [np.zeros(0, np.intp)])
        if t.size:
            gap = np.linalg.norm(points[p, None, :] - self._centroid[t][:, None, :], axis=-1)[:, 0] - self._reach[t]
            keep = gap <= limits[p]
            p, t = p[keep], t[keep]
        return p, t

    def contact_facet(self, facet: int, point: FloatArray, outward: FloatArray) -> tuple[int, FloatArray]:
        """The facet a contact lies on, and the point [m] projected onto it.

        coal reports one triangle; when the closest point lies on an edge or a vertex, every facet meeting
        there holds it, and the one whose outward normal is closest to the separation direction ``outward``
        (shape (3,)) is chosen (for a link lying flat over a face near its edge: the face, not the side).
        """
        facets, points = self.contact_facets([facet], np.asarray(point)[None, :], np.asarray(outward)[None, :])
        return int(facets[0]), points[0]

    def contact_facets(
        self, facets: Sequence[int], points: FloatArray, outwards: FloatArray
    ) -> tuple[np.ndarray, FloatArray]:
        """:meth:`contact_facet` of several contacts at once: coal's facets (C,), points and directions (C, 3).

        One projection onto every candidate facet of every contact; returns the facets (C,) and the projected
        points [m] (C, 3).
        """
        groups = [self._corner_sharing(int(f)) for f in facets]
        owner = np.repeat(np.arange(len(groups)), [len(g) for g in groups])
        projected, _, _ = closest_on_triangles(self.obj, points[owner], np.concatenate(groups))
        gap = np.linalg.norm(projected - points[owner], axis=1)
        normals = np.asarray(self.obj.normals)
        out_facets, out_points = np.empty(len(groups), dtype=int), np.empty((len(groups), 3))
        start = 0
        for c, candidates in enumerate(groups):
            rows = slice(start, start + len(candidates))
            start += len(candidates)
            holding = gap[rows] <= gap[rows].min() + 1e-9
            score = np.where(holding, normals[candidates] @ outwards[c], -np.inf)
            best = int(np.argmax(score))
            out_facets[c], out_points[c] = candidates[best], projected[rows][best]
        return out_facets, out_points

    def _corner_sharing(self, facet: int) -> np.ndarray:
        """The valid facets sharing a corner with ``facet`` (itself included), found once per facet."""
        candidates = self._around.get(facet)
        if candidates is None:
            merged = self._merged_vertex[np.asarray(self.obj.faces[facet])]
            around = [self._vertex_facets[self._vertex_start[v] : self._vertex_start[v + 1]] for v in merged]
            candidates = self._around[facet] = np.unique(np.concatenate(around))
        return candidates
