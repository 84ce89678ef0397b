r"""Collision queries between the hand and the object: coal BVH, distances, winding numbers, contact facets.

Frames: the object frame O is the world of a closing; the hand's geometry is placed in the hand's root frame B
(Pinocchio's ``oMg``), and the object in B by :math:`T_{BO} = T_{OB}^{-1}` (``place``).
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..hand import Hand
from ..mesh import ObjectModel
from ..proximity import closest_on_triangles
from .patches import ShapeOutline, shape_outline

__all__ = ["HULL_SLACK", "HandCollision", "ObjectCollision", "winding_numbers"]

#: Margin [m] taken off a distance to the object's convex hull, plus :data:`HULL_SLACK_RELATIVE` of it, so that
#: it stays a lower bound of coal's distance to the object's triangles despite both queries' GJK accuracy
#: (their differences stay below 1e-6 m on the Barrett links).
HULL_SLACK = 1e-5

#: Relative part of the margin of :data:`HULL_SLACK`.
HULL_SLACK_RELATIVE = 1e-3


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
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(valid), len(vertices))
        bvh.addVertices(vertices)
        bvh.addTriangles(faces[valid])
        bvh.endModel()
        self.bvh = bvh
        self.hull = _convex_hull(vertices[np.unique(faces[valid])])
        self.triangles = vertices[faces]  # (F, 3, 3)
        self.lower, self.upper = np.min(vertices, axis=0), np.max(vertices, axis=0)
        # valid facets around each vertex (coincident vertices merged), as CSR arrays
        _, merged = np.unique(np.round(vertices, 12), axis=0, return_inverse=True)
        self._merged_vertex = merged.reshape(-1)
        corners = self._merged_vertex[faces[valid]].reshape(-1)
        order = np.argsort(corners, kind="stable")
        self._vertex_facets = np.repeat(valid, 3)[order]
        self._vertex_start = np.searchsorted(corners[order], np.arange(self._merged_vertex.max() + 2))
        self._around: dict[int, np.ndarray] = {}  # facet -> the valid facets sharing a corner with it
        # bounding spheres of the BVH's triangles, for the nearest-point search of closest_points
        triangles = self.triangles[valid]
        self._centroid = triangles.mean(axis=1)
        self._reach = np.linalg.norm(triangles - self._centroid[:, None, :], axis=-1).max(axis=1)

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
        near = np.linalg.norm(self._centroid - origin, axis=1) - self._reach <= radius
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
        gap = np.linalg.norm(points[:, None, :] - self._centroid[None, :, :], axis=-1) - self._reach[None, :]
        p, t = np.nonzero(gap <= np.asarray(bound, dtype=float)[:, None] + 1e-12)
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


def _convex_hull(points: FloatArray) -> coal.Convex | None:
    """The convex hull of points [m] (N, 3) as a coal shape, or None when they span no volume."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    corners, triangles = coal.StdVec_Vec3s(), coal.StdVec_Triangle()
    index = {int(v): i for i, v in enumerate(hull.vertices)}
    for v in hull.vertices.tolist():
        corners.append(np.asarray(points[v], dtype=float))
    for a, b, c in hull.simplices.tolist():
        triangles.append(coal.Triangle(index[a], index[b], index[c]))
    return coal.Convex(corners, triangles)


class HandCollision:
    r"""The hand's collision geometries against one object: placements, distances and nearest points.

    Per geometry :math:`k` it keeps the shape, its parent joint, link and finger, and its bounding sphere
    (centre :math:`c_k` in the geometry and joint frames, radius :math:`\rho_k` [m]). Not thread-safe: it owns
    one :class:`~egws.hand.HandState` and one coal request.

    Parameters
    ----------
    hand
        The hand; its collision geometry (``hand.geometry``) is read, never modified.
    target
        The object's BVH.
    """

    def __init__(self, hand: Hand, target: ObjectCollision) -> None:
        self.hand = hand
        self.target = target
        self._state = hand.state()
        self._placed: Sequence[pin.SE3] = self._state.geometry_placements
        self._placed_at = self._state.q.tobytes()
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        geoms = hand.geometry.geometryObjects
        self.shapes = [g.geometry for g in geoms]
        self.count = len(self.shapes)
        self.every = np.arange(self.count)
        self.joint = np.array([g.parentJoint for g in geoms], dtype=int)
        self.link = tuple(hand.model.frames[g.parentFrame].name for g in geoms)
        self.finger = tuple(None if (f := hand.finger_of(link)) is None else f.name for link in self.link)
        local, radii = [], []
        for g in geoms:
            shape = g.geometry.clone()  # computeLocalAABB writes into the shape: keep the hand's untouched
            shape.computeLocalAABB()
            local.append(np.asarray(shape.aabb_center, dtype=float))
            radii.append(float(shape.aabb_radius))
        self.local_centre = np.array(local)  # (K, 3) bounding-sphere centre in the geometry frame
        self.joint_centre = np.array([g.placement.act(c) for g, c in zip(geoms, local, strict=True)])  # joint frame
        self.radius = np.array(radii)  # (K,) bounding-sphere radius [m]
        self.outline: tuple[ShapeOutline | None, ...] = tuple(shape_outline(s) for s in self.shapes)
        self.geoms_of: dict[str, np.ndarray] = {
            link: np.array([k for k in range(self.count) if self.link[k] == link]) for link in dict.fromkeys(self.link)
        }

    def forward(self, q: np.ndarray) -> Sequence[pin.SE3]:
        """Placements :math:`T_{Bk}` of every collision geometry in the hand's root frame for ``q``, length K.

        The placements of the last ``q`` are kept: the closing asks for them again at the same configuration
        between steps.
        """
        if type(q) is np.ndarray and q.tobytes() == self._placed_at:
            return self._placed
        self._placed = self._state.update(q).geometry_placements
        self._placed_at = self._state.q.tobytes()
        return self._placed

    def distances(self, geoms: np.ndarray, q: np.ndarray, place: pin.SE3) -> np.ndarray:
        """Distances [m] from collision geometries to the object (negative when intersecting), shape (len,).

        Parameters
        ----------
        geoms
            Geometry indices, shape (G,).
        q
            Configuration, shape (nq,).
        place
            Placement :math:`T_{BO}` of the object in the hand's root frame.
        """
        oMg = self.forward(q)
        out = np.empty(len(geoms))
        request, result, bvh, shapes = self._request, self._result, self.target.bvh, self.shapes
        for i, k in enumerate(geoms.tolist()):
            result.clear()
            out[i] = coal.distance(bvh, place, shapes[k], oMg[k], request, result)
        return out

    def distance(self, k: int, q: np.ndarray, place: pin.SE3) -> float:
        """Distance [m] of collision geometry ``k`` to the object (negative: intersecting), as :meth:`distances`."""
        self._result.clear()
        return float(
            coal.distance(self.target.bvh, place, self.shapes[k], self.forward(q)[k], self._request, self._result)
        )

    def hull_bounds(self, geoms: np.ndarray, q: np.ndarray, place: pin.SE3) -> np.ndarray:
        r"""Lower bounds [m] of the distances of geometries ``geoms`` (G,) to the object, shape (G,).

        The object lies in its convex hull :math:`H`, and a translation that frees a geometry from :math:`H`
        frees it from every facet, so its distance to the object's facets (negative: the depth of the deepest
        facet) is at least its signed distance to :math:`H`, less the margin
        :data:`HULL_SLACK` :math:`+` :data:`HULL_SLACK_RELATIVE` :math:`|d_H|`. Convex against convex, a few
        microseconds against the tens of :meth:`distances`; ``-inf`` when the object spans no volume.
        """
        hull = self.target.hull
        if hull is None:
            return np.full(len(geoms), -np.inf)
        oMg = self.forward(q)
        out = np.empty(len(geoms))
        request, result, shapes = self._request, self._result, self.shapes
        for i, k in enumerate(geoms.tolist()):
            result.clear()
            out[i] = coal.distance(hull, place, shapes[k], oMg[k], request, result)
        return out - HULL_SLACK - HULL_SLACK_RELATIVE * np.abs(out)

    def screened_distances(
        self, geoms: np.ndarray, q: np.ndarray, place: pin.SE3, above: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distances [m] (G,) of ``geoms`` (G,) where they may be ``<= above``, and which are exact (G,).

        Each geometry's :meth:`hull_bounds` bound first: one above ``above`` is kept, and the geometry is not
        queried against the BVH (one pass, as :meth:`hull_bounds` then :meth:`distances` on the rest).
        """
        hull = self.target.hull
        oMg = self.forward(q)
        out, exact = np.empty(len(geoms)), np.ones(len(geoms), dtype=bool)
        request, result, bvh, shapes = self._request, self._result, self.target.bvh, self.shapes
        for i, k in enumerate(geoms.tolist()):
            if hull is not None:
                result.clear()
                d = coal.distance(hull, place, shapes[k], oMg[k], request, result)
                bound = d - HULL_SLACK - HULL_SLACK_RELATIVE * abs(d)
                if bound > above:
                    out[i], exact[i] = bound, False
                    continue
            result.clear()
            out[i] = coal.distance(bvh, place, shapes[k], oMg[k], request, result)
        return out, exact

    def hull_bound(self, k: int, q: np.ndarray, place: pin.SE3) -> float:
        """The bound of :meth:`hull_bounds` for one geometry ``k`` [m]."""
        hull = self.target.hull
        if hull is None:
            return -np.inf
        self._result.clear()
        d = coal.distance(hull, place, self.shapes[k], self.forward(q)[k], self._request, self._result)
        return float(d - HULL_SLACK - HULL_SLACK_RELATIVE * abs(d))

    def pair_distances(self, pairs: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Distances [m] between pairs of the hand's own collision geometries at ``q`` (negative: intersecting).

        ``pairs`` holds geometry indices, shape (P, 2); the result has shape (P,).
        """
        oMg = self.forward(q)
        out = np.empty(len(pairs))
        request, result, shapes = self._request, self._result, self.shapes
        for i, (g, h) in enumerate(pairs.tolist()):
            result.clear()
            out[i] = coal.distance(shapes[g], oMg[g], shapes[h], oMg[h], request, result)
        return out

    def pair_bounds(self, pairs: np.ndarray, q: np.ndarray) -> np.ndarray:
        r"""Lower bounds [m] of the pair distances from the bounding spheres, :math:`|c_g - c_h| - \rho_g - \rho_h`.

        ``pairs`` has shape (P, 2); the result (P,).
        """
        if len(pairs) == 0:
            return np.zeros(0)
        oMg = self.forward(q)
        c = np.zeros((self.count, 3))
        for k in np.unique(pairs).tolist():  # the centres of the geometries asked about only
            c[k] = oMg[k].act(self.local_centre[k])
        return (
            np.linalg.norm(c[pairs[:, 0]] - c[pairs[:, 1]], axis=1)
            - self.radius[pairs[:, 0]]
            - self.radius[pairs[:, 1]]
        )

    def box_bounds(self, centres: FloatArray) -> FloatArray:
        r"""Lower bounds [m] of every geometry's distance to the object from its bounding sphere, shape (K,).

        The object lies in its bounding box :math:`B`, so a geometry whose bounding sphere (centre :math:`c_k`
        in the object frame, ``centres`` (K, 3), radius :math:`\rho_k`) has its centre outside :math:`B` is at
        least :math:`\mathrm{dist}(c_k, B) - \rho_k` away; a centre inside the box bounds nothing (``-inf``).
        """
        lower, upper = self.target.lower, self.target.upper
        outside = np.maximum(np.maximum(lower - centres, centres - upper), 0.0)
        gap = np.linalg.norm(outside, axis=1)
        return np.where(gap > 0.0, gap - self.radius, -np.inf)

    def centres(self, q: np.ndarray) -> FloatArray:
        """Bounding-sphere centres of every geometry in the hand's root frame [m], shape (K, 3)."""
        oMg = self.forward(q)
        return np.array([oMg[k].act(self.local_centre[k]) for k in range(self.count)])

    def nearest(self, k: int, q: np.ndarray, place: pin.SE3, T_OB: FloatArray) -> tuple[int, FloatArray, FloatArray]:
        """The object's closest point to geometry ``k`` at ``q``: facet, point [m], outward direction (object frame).

        See :meth:`ObjectCollision.contact_facet` for the facet a point on an edge or a vertex is given.
        """
        facet, point, outward, _ = self.separation(k, q, place, T_OB)
        facet, point = self.target.contact_facet(facet, point, outward)
        return facet, frozen(point), frozen(outward)

    def separation(
        self, k: int, q: np.ndarray, place: pin.SE3, T_OB: FloatArray
    ) -> tuple[int, FloatArray, FloatArray, float]:
        """Separation of geometry ``k``: coal's triangle (input facet), nearest point [m], normal toward it, gap [m].

        Object frame; the point is coal's, not yet moved onto the facet of :meth:`ObjectCollision.contact_facet`.
        """
        oMg = self.forward(q)
        self._result.clear()
        d = coal.distance(self.target.bvh, place, self.shapes[k], oMg[k], self._request, self._result)
        R, p = np.asarray(T_OB)[:3, :3], np.asarray(T_OB)[:3, 3]
        point = R @ np.asarray(self._result.getNearestPoint1()) + p
        outward = R @ np.asarray(self._result.normal)  # from the object toward the link
        return int(self.target.facet_of_triangle[self._result.b1]), point, outward, float(d)

    def outline_in(self, k: int, q: np.ndarray, T_OB: FloatArray) -> FloatArray | None:
        """Corners [m] (m, 3) of geometry ``k``'s polytope (:attr:`outline`) in the object frame, or None."""
        outline = self.outline[k]
        if outline is None:
            return None
        M = np.asarray(T_OB) @ self.forward(q)[k].homogeneous
        return outline.vertices @ M[:3, :3].T + M[:3, 3]
