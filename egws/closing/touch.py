r"""The contacts at the end of a closing: one per touching link at its closest point, and its patch.

Every link within the tolerance :math:`\tau` of the object gives one :class:`~egws.closing.GraspContact` at its
closest point (:attr:`~egws.closing.Grasp.contacts`, the paper's contacts) and its patch contacts
(:attr:`~egws.closing.Grasp.patches`): the corners or ends of its touching region (:mod:`egws.closing.patches`),
or the closest point alone when the region is smaller than :data:`~egws.closing.patches.SINGLE_POINT`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..contacts import tangent_basis
from ..tolerances import TOL
from .collision import HandCollision
from .grasp import GraspContact
from .patches import SINGLE_POINT, convex_intersection, diameter, extreme_points, hull, slab_region

__all__ = ["find_contacts", "near_links", "separation_direction"]

#: coal's separation of one geometry: triangle (input facet), nearest point [m], normal toward the link, distance.
Separation = tuple[int, FloatArray, FloatArray, float]

#: A link's touching region of a smaller diameter [m] in the tangent plane is a point touch whatever the object
#: clips off it, and so is a clipped polygon: no longer along any axis, :func:`~egws.closing.patches.extreme_points`
#: would give it one point. The relative margin :attr:`~egws.tolerances.Tolerances.hull` (2e-12 m) lies far above
#: the rounding of the clipping and of the change of frame (about 1e-16 m per operation for coordinates of a
#: metre), so the shortcut decides as the full computation, bit for bit (tested); it saves the object's slab,
#: its hull and the clipping for about half the links.
POINT_REGION = SINGLE_POINT * (1.0 - TOL.hull)


def find_contacts(
    collision: HandCollision,
    q: np.ndarray,
    d: np.ndarray,
    place: pin.SE3,
    T_OB: FloatArray,
    tolerance: float,
    *,
    patches: bool = True,
) -> tuple[tuple[GraspContact, ...], tuple[GraspContact, ...]]:
    """Contacts of every link within ``tolerance`` [m] of the object at ``q``: closest points, and patches.

    ``d`` holds the distances (K,) of every collision geometry at ``q`` (exact up to ``tolerance``, lower
    bounds above); each contact's normal is the inward normal :math:`-n_f` of the facet it lies on. Returns the
    closest-point contacts (one per link, in geometry order) and the patch contacts (one or more per link, in
    the same order; none when ``patches`` is False).
    """
    best: dict[str, int] = {}
    for k in collision.every[d <= tolerance]:
        link = collision.link[int(k)]
        if link not in best or d[k] < d[best[link]]:
            best[link] = int(k)
    normals = np.asarray(collision.target.obj.normals)
    points: list[GraspContact] = []
    corners: list[GraspContact] = []
    separations = [collision.separation(k, q, place, T_OB) for k in best.values()]
    if not separations:
        return (), ()
    facets, on_facets = collision.target.contact_facets(
        [s[0] for s in separations], np.array([s[1] for s in separations]), np.array([s[2] for s in separations])
    )
    for (link, k), separation, facet, point in zip(best.items(), separations, facets.tolist(), on_facets, strict=True):
        finger = collision.finger[k]
        closest = GraspContact(link, frozen(point), frozen(-normals[facet]), facet, finger, float(d[k]))
        points.append(closest)
        if not patches:
            continue
        # a link no finger moves (the palm) keeps one point: its structural bound is per contact
        patch = None
        if finger is not None:
            closest_geometry = (k, separation, normals[facet])
            patch = _link_patch(collision, closest_geometry, d, q, place, T_OB, tolerance)
        if patch is None:
            corners.append(closest)
            continue
        for f, x, gap in patch:
            corners.append(GraspContact(link, frozen(x), frozen(-normals[f]), f, finger, gap))
    return tuple(points), tuple(corners)


def separation_direction(outward: FloatArray, fallback: FloatArray) -> FloatArray:
    """The unit separation direction (3,) from the object toward a link: coal's ``outward`` normalised.

    coal reports a zero (or non-finite) normal where a geometry touches or grazes the object at a point it cannot
    orient (mesh fingers on a mesh object); the direction is then ``fallback`` (a unit vector: the object's facet
    normal at the contact, or the link's closest geometry's direction), so that a slab has a height to be measured
    along and the link keeps its contact.
    """
    norm = float(np.linalg.norm(outward))
    if not np.isfinite(norm) or norm <= 1e-12:
        return np.asarray(fallback, dtype=float)
    return np.asarray(outward, dtype=float) / norm


def _link_patch(
    collision: HandCollision,
    closest: tuple[int, Separation, FloatArray],
    d: np.ndarray,
    q: np.ndarray,
    place: pin.SE3,
    T_OB: FloatArray,
    tolerance: float,
) -> list[tuple[int, FloatArray, float]] | None:
    r"""Facet, point on the object [m] and gap [m] of each corner of a link's patch; None for a point touch.

    ``closest`` is the link's closest geometry, its separation (point :math:`p_0` on the object, gap
    :math:`d_{\min}`) and the outward normal of the object's facet there; :math:`n` is the unit separation direction
    toward the link (:func:`separation_direction`, the facet normal where coal's is zero), along which another
    geometry of the link with a zero separation direction is measured too. Each geometry :math:`g` of the link with gap
    :math:`d_g \le d_{\min} + \tau / 2` adds its slab region (:func:`~egws.closing.patches.slab_region`, width
    :math:`\tau / 2 - (d_g - d_{\min})` along its own separation direction). In the tangent plane
    :math:`(t_1, t_2) \perp n` at :math:`p_0`, the hull of those regions is clipped by the hull of the object's
    surface within :math:`\tau / 2` below the plane (:meth:`~egws.closing.target.ObjectCollision.slab_points`),
    so that a link reaching beyond the object's edge touches only over the object; the clipped polygon's
    corners (:func:`~egws.closing.patches.extreme_points`) move to their closest points on the object. Fewer
    than two corners (a region shorter than :data:`~egws.closing.patches.SINGLE_POINT`) make a point touch, as does
    a link region or a clipped polygon of a diameter below :data:`POINT_REGION` (without computing the rest).
    Every corner carries the link's gap :math:`d_{\min}`.
    """
    k0, (_, p0, outward0, d_min), facet_normal = closest
    n = separation_direction(outward0, facet_normal)
    regions = _slab_regions(collision, (k0, closest[1], n), d, q, place, T_OB, tolerance)
    if not regions:
        return None
    region = np.vstack(regions)
    t1, t2 = tangent_basis(n)
    basis = np.column_stack([t1, t2])
    flat = (region - p0) @ basis
    subject = hull(flat)
    if diameter(subject) < POINT_REGION:
        return None
    radius = float(np.max(np.linalg.norm(region - p0, axis=1)))
    below = collision.target.slab_points(p0, n, radius, 0.5 * tolerance)  # the object's half of the band
    patch = convex_intersection(subject, hull((below - p0) @ basis) if len(below) else np.zeros((0, 2)))
    if len(patch) < 2 or diameter(patch) < POINT_REGION:
        return None
    chosen = extreme_points(p0 + patch @ basis.T, t1, t2)
    if len(chosen) < 2:
        return None
    limit = np.full(len(chosen), 4.0 * tolerance)
    facets, on_surface, gaps = collision.target.closest_points(chosen, limit, n)
    keep = gaps <= limit
    facets, on_surface = facets[keep], on_surface[keep]
    if len(on_surface) < 2:
        return None
    return [(int(f), x, d_min) for f, x in zip(facets, on_surface, strict=True)]


def _slab_regions(
    collision: HandCollision,
    closest: tuple[int, Separation, FloatArray],
    d: np.ndarray,
    q: np.ndarray,
    place: pin.SE3,
    T_OB: FloatArray,
    tolerance: float,
) -> list[FloatArray]:
    """The non-empty slab regions (p, 3) [m] of a link's geometries (see :func:`_link_patch`).

    ``closest`` is the link's closest geometry, its separation and its unit separation direction :math:`n`.
    """
    k0, separation, n = closest
    d_min = separation[3]
    half = 0.5 * tolerance  # the link's and the object's share of the band
    regions = []
    for k in collision.geoms_of[collision.link[k0]].tolist():
        if collision.outline[k] is None or d[k] > d_min + half:  # d[k] is exact or a lower bound
            continue
        _, _, outward, gap = separation if k == k0 else collision.separation(k, q, place, T_OB)
        width = half - (gap - d_min)
        corners = collision.outline_in(k, q, T_OB)
        if corners is None or width < 0.0:
            continue
        direction = n if k == k0 else separation_direction(outward, n)
        region = slab_region(corners, collision.outline[k].edges, direction, width)
        if len(region):
            regions.append(region)
    return regions


def near_links(
    collision: HandCollision, q: np.ndarray, d: np.ndarray, place: pin.SE3, tolerance: float, near: float
) -> dict[str, float]:
    """Links not within ``tolerance`` of the object but within ``near`` [m]: ``{link: gap [m]}``, geometry order.

    ``d`` (K,) holds the distances of every geometry at ``q``, exact up to ``tolerance`` and lower bounds above;
    the geometries whose bound is within ``near``, and stays so against the object's convex hull
    (:meth:`~egws.closing.collision.HandCollision.hull_bounds`), are evaluated.
    """
    touching = {collision.link[int(k)] for k in collision.every[d <= tolerance]}
    candidates = np.array([k for k in collision.every[d <= near] if collision.link[int(k)] not in touching], dtype=int)
    candidates = candidates[collision.hull_bounds(candidates, q, place) <= near]
    gaps = collision.distances(candidates, q, place) if len(candidates) else np.zeros(0)
    out: dict[str, float] = {}
    for k, gap in zip(candidates.tolist(), gaps.tolist(), strict=True):
        if gap <= near:
            link = collision.link[k]
            out[link] = min(gap, out.get(link, np.inf))
    return out
