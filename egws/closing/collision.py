r"""Collision queries of the hand against the object: placements, distances, hull bounds, pair distances.

Frames: the object frame O is the world of a closing; the hand's geometry is placed in the hand's root frame B
(Pinocchio's ``oMg``), and the object in B by :math:`T_{BO} = T_{OB}^{-1}` (``place``). The object's side (its
BVH, convex hull, winding numbers and contact facets) is :mod:`egws.closing.target`.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..hand import Hand, HandState
from .patches import ShapeOutline, shape_outline
from .target import ObjectCollision

__all__ = ["HULL_GJK_TOLERANCE", "HULL_SLACK", "HULL_SLACK_RELATIVE", "PRECISE_GJK_TOLERANCE", "HandCollision"]

#: Margin [m] taken off a distance to the object's convex hull, plus :data:`HULL_SLACK_RELATIVE` of it, so that
#: it stays a lower bound of coal's distance to the object's triangles despite both queries' GJK accuracy
#: (their differences stay below 1e-6 m on the Barrett links).
HULL_SLACK = 1e-5

#: Relative part of the margin of :data:`HULL_SLACK`.
HULL_SLACK_RELATIVE = 1e-3

#: GJK tolerance [m] of the queries against the convex hull. Their values set the closing's advancement steps,
#: so they are resolved well below coal's default (1e-6 m, at which a hull distance moves by about 1e-6 m with
#: the frame the object is given in, and the contacts with it); it costs about 5 % more per query.
HULL_GJK_TOLERANCE = 1e-9


#: A distance [m] at or below this (or NaN) from coal's BVH query is a failed GJK (coal returns -DBL_MAX), not a
#: penetration: the query is asked again at :data:`RETRY_FACTOR` times the GJK tolerance.
FAILED_DISTANCE = -1e300

#: Factor of the GJK tolerance of the retried query (1e-10 for the engaged closing's 1e-12).
RETRY_FACTOR = 100.0

#: GJK tolerance (relative) of the BVH queries of a closing with an engagement band: its links stop at an exact gap
#: (a root-find to 1e-12 m), and coal's default 1e-6 leaves errors of about 2e-8 m at a 50 um gap, and jumps of that
#: size between neighbouring poses. At 1e-10 a link face lying nearly flat on a facet still had its gap wrong by up to
#: 5e-11 m and its witness point off by up to 1e-6 m along the face (the root-find then met a jump and stopped
#: off the target); at 1e-12 both are gone at the same cost. At 1e-13 coal's GJK fails now and then (a distance of
#: -DBL_MAX for a link 50 um away), which :class:`HandCollision` retries at :data:`RETRY_FACTOR` times the
#: tolerance (benchmarks/bench_continuity.py; run on 2026-12-23).
PRECISE_GJK_TOLERANCE = 1e-12


def _below_hull(d: float) -> float:
    """A distance to the convex hull [m] less the margin that keeps it below the distance to the facets."""
    return d - HULL_SLACK - HULL_SLACK_RELATIVE * abs(d)


def _chain_entries(model: pin.Model, joint: int) -> np.ndarray:
    """The configuration entries (n,) of the joints that support ``joint`` (its chain from the root)."""
    chain = [j for j in model.supports[joint] if j > 0]
    return np.array([i for j in chain for i in range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])], dtype=int)


def _bounding_sphere(shape: coal.CollisionGeometry) -> tuple[FloatArray, float]:
    """Centre (3,) in the geometry frame and radius [m] of a shape's bounding sphere (its local AABB's)."""
    clone = shape.clone()  # computeLocalAABB writes into the shape: keep the hand's untouched
    clone.computeLocalAABB()
    return np.asarray(clone.aabb_center, dtype=float), float(clone.aabb_radius)


def _finger_name(hand: Hand, link: str) -> str | None:
    """The name of the finger that moves ``link``, or None (the palm and the links fixed to it)."""
    finger = hand.finger_of(link)
    return None if finger is None else finger.name


def _geometries_of(links: Sequence[str]) -> dict[str, np.ndarray]:
    """``{link: its geometries' indices}`` of the geometries' ``links`` (K,), in the order links first appear."""
    names = np.asarray(links, dtype=object)
    return {link: np.flatnonzero(names == link) for link in dict.fromkeys(links)}


class HandCollision:
    r"""The hand's collision geometries against one object: placements, distances and nearest points.

    Per geometry :math:`k` it keeps the shape, its parent joint, link and finger, and its bounding sphere
    (centre :math:`c_k` in the geometry and joint frames, radius :math:`\rho_k` [m]). Not thread-safe: it owns
    two :class:`~egws.hand.HandState` and two coal requests (the hull's at :data:`HULL_GJK_TOLERANCE`).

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
        # the last two configurations, newest first, as (q's bytes, hand state, placements): a closing step
        # alternates between two
        states = (hand.state(), hand.state())
        self._slots: list[tuple[bytes, HandState, Sequence[pin.SE3]]] = [
            (s.q.tobytes(), s, s.geometry_placements) for s in states
        ]
        self._request = coal.DistanceRequest()
        self._retry = coal.DistanceRequest()  # a failed query (coal's -DBL_MAX) is asked again with this one
        self._retry.gjk_tolerance = RETRY_FACTOR * self._request.gjk_tolerance
        self._hull_request = coal.DistanceRequest()
        self._hull_request.gjk_tolerance = HULL_GJK_TOLERANCE
        self._result = coal.DistanceResult()
        geoms = hand.geometry.geometryObjects
        self.shapes = [g.geometry for g in geoms]
        self.count = len(self.shapes)
        self.every = np.arange(self.count)
        # each geometry's last query against the BVH: its result and (its chain's joint values, placement, distance),
        # so that the same query asked again (a contact's witness, the first-order step) is answered without coal
        self._bvh_results = [coal.DistanceResult() for _ in range(self.count)]
        self._bvh_at: list[tuple[bytes, pin.SE3, float] | None] = [None] * self.count
        self._bvh_facet = [-1] * self.count  # the input facet of each geometry's last nearest triangle
        self.joint = np.array([g.parentJoint for g in geoms], dtype=int)
        # the configuration entries that place each geometry (its chain's joints): the key of its cached query
        self._chain_q = [_chain_entries(hand.model, int(p)) for p in self.joint]
        self.link = tuple(hand.model.frames[g.parentFrame].name for g in geoms)
        self.finger = tuple(_finger_name(hand, link) for link in self.link)
        spheres = [_bounding_sphere(g.geometry) for g in geoms]
        self.local_centre = np.array([c for c, _ in spheres])  # (K, 3) bounding-sphere centre in the geometry frame
        self.joint_centre = np.array([g.placement.act(c) for g, (c, _) in zip(geoms, spheres, strict=True)])
        self.radius = np.array([r for _, r in spheres])  # (K,) bounding-sphere radius [m]
        self.outline: tuple[ShapeOutline | None, ...] = tuple(shape_outline(s) for s in self.shapes)
        self.geoms_of: dict[str, np.ndarray] = _geometries_of(self.link)

    def use_gjk_tolerance(self, tolerance: float) -> None:
        """Set the GJK tolerance of the queries against the object's BVH (coal's default 1e-6, relative).

        Call it before the first query: the kept results (:meth:`distance`) are not recomputed.
        """
        self._request.gjk_tolerance = float(tolerance)
        self._retry.gjk_tolerance = RETRY_FACTOR * float(tolerance)

    def forward(self, q: np.ndarray) -> Sequence[pin.SE3]:
        """Placements :math:`T_{Bk}` of every collision geometry in the hand's root frame for ``q``, length K.

        The placements of the last two configurations are kept: a closing step asks for those at the start of
        the step and at its end in turn (the advancement, the probe and the hand sweep).
        """
        slots = self._slots
        if type(q) is np.ndarray:
            key = q.tobytes()
            if key == slots[0][0]:
                return slots[0][2]
            if key == slots[1][0]:  # the older one becomes the newer
                slots.reverse()
                return slots[0][2]
        _, state, _ = slots.pop()  # the older state takes the new configuration
        placements = state.update(q).geometry_placements
        slots.insert(0, (state.q.tobytes(), state, placements))
        return placements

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
        return np.array([self._to_bvh(k, oMg, place) for k in geoms.tolist()], dtype=float).reshape(-1)

    def distance(self, k: int, q: np.ndarray, place: pin.SE3) -> float:
        """Distance [m] of collision geometry ``k`` to the object (negative: intersecting), as :meth:`distances`."""
        return self._to_bvh(k, self.forward(q), place)

    def _to_bvh(self, k: int, oMg: Sequence[pin.SE3], place: pin.SE3) -> float:
        """Distance [m] of geometry ``k`` (placed by ``oMg``, the last :meth:`forward`) to the object's BVH (coal).

        The result of each geometry's last query is kept: asked again with the same values of the joints that place
        the geometry and the same object placement, the distance (and :meth:`witness`) come from it.
        """
        key, last = self._slots[0][1].q[self._chain_q[k]].tobytes(), self._bvh_at[k]
        if last is not None and last[1] is place and last[0] == key:
            return last[2]
        sphere = (
            None if self.target.forest is None else (place.actInv(oMg[k].act(self.local_centre[k])), self.radius[k])
        )
        d, self._bvh_results[k], self._bvh_facet[k] = self.target.distance(
            place, self.shapes[k], oMg[k], self._request, self._bvh_results[k], sphere
        )
        if not d > FAILED_DISTANCE:  # GJK failed (-DBL_MAX or NaN): asked again at a looser tolerance
            d, self._bvh_results[k], self._bvh_facet[k] = self.target.distance(
                place, self.shapes[k], oMg[k], self._retry, self._bvh_results[k], sphere
            )
        self._bvh_at[k] = (key, place, d)
        return d

    def witness(self, k: int, q: np.ndarray, place: pin.SE3) -> tuple[float, FloatArray, FloatArray]:
        """Distance [m] of geometry ``k`` at ``q``, its nearest point and the unit normal toward it from the object.

        The point and the normal are in the hand's root frame, shape (3,) each: coal's witness of the query, not
        asked again if it was just asked.
        """
        d = self._to_bvh(k, self.forward(q), place)
        result = self._bvh_results[k]
        return d, np.asarray(result.getNearestPoint2(), dtype=float), np.asarray(result.normal, dtype=float)

    def point_velocity(
        self, k: int, q: np.ndarray, point: FloatArray, columns: np.ndarray, rates: np.ndarray
    ) -> FloatArray:
        r"""Velocity (3,) [m per unit of the motion] at ``q`` of a point rigidly attached to geometry ``k``'s link.

        ``point`` (3,) [m] in the hand's root frame; ``rates`` (n,) the speeds of the link's finger's joints at
        positions ``columns`` (n,) of :meth:`~egws.hand.HandState.contact_jacobian`'s columns: :math:`J_p \dot q`.
        """
        self.forward(q)
        J = self._slots[0][1].contact_jacobian(self.link[k], point)
        return np.asarray(J[:, columns] @ rates, dtype=float)

    def hull_bounds(self, geoms: np.ndarray, q: np.ndarray, place: pin.SE3) -> np.ndarray:
        r"""Lower bounds [m] of the distances of geometries ``geoms`` (G,) to the object, shape (G,).

        The object lies in its convex hull :math:`H`, and a translation that frees a geometry from :math:`H`
        frees it from every facet, so its distance to the object's facets (negative: the depth of the deepest
        facet) is at least its signed distance to :math:`H`, less the margin
        :data:`HULL_SLACK` :math:`+` :data:`HULL_SLACK_RELATIVE` :math:`|d_H|`. Convex against convex, a few
        microseconds against the tens of :meth:`distances`; ``-inf`` when the object spans no volume.
        """
        if self.target.hull is None:
            return np.full(len(geoms), -np.inf)
        oMg = self.forward(q)
        return np.array([_below_hull(self._to_hull(k, oMg, place)) for k in geoms.tolist()], dtype=float)

    def hull_bound(self, k: int, q: np.ndarray, place: pin.SE3) -> float:
        """The bound of :meth:`hull_bounds` for one geometry ``k`` [m]."""
        if self.target.hull is None:
            return -np.inf
        return _below_hull(self._to_hull(k, self.forward(q), place))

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
        for i, k in enumerate(geoms.tolist()):
            if hull is not None:
                bound = _below_hull(self._to_hull(k, oMg, place))
                if bound > above:
                    out[i], exact[i] = bound, False
                    continue
            out[i] = self._to_bvh(k, oMg, place)
        return out, exact

    def _to_hull(self, k: int, oMg: Sequence[pin.SE3], place: pin.SE3) -> float:
        """The signed distance [m] of geometry ``k`` (placed by ``oMg``) to the object's convex hull (coal)."""
        self._result.clear()
        hull, request = self.target.hull, self._hull_request
        return float(coal.distance(hull, place, self.shapes[k], oMg[k], request, self._result))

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
        d = self._to_bvh(k, self.forward(q), place)
        result = self._bvh_results[k]
        R, p = np.asarray(T_OB)[:3, :3], np.asarray(T_OB)[:3, 3]
        point = R @ np.asarray(result.getNearestPoint1()) + p
        outward = R @ np.asarray(result.normal)  # from the object toward the link
        return self._bvh_facet[k], point, outward, d

    def outline_in(self, k: int, q: np.ndarray, T_OB: FloatArray) -> FloatArray | None:
        """Corners [m] (m, 3) of geometry ``k``'s polytope (:attr:`outline`) in the object frame, or None."""
        outline = self.outline[k]
        if outline is None:
            return None
        M = np.asarray(T_OB) @ self.forward(q)[k].homogeneous
        return outline.vertices @ M[:3, :3].T + M[:3, 3]
