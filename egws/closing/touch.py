r"""The contacts at the end of a closing: one per engaged link at its closest point, and its patch.

Every link within the engagement band of the object (:mod:`egws.closing.engagement`; the tolerance
:math:`\tau` without one) gives one :class:`~egws.closing.GraspContact` at its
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
from .engagement import DEFAULT_ENGAGEMENT_LAW, engagement
from .grasp import GraspContact
from .patches import SINGLE_POINT, convex_intersection, diameter, extreme_points, hull, slab_region
from .separation import EDGE_RADIUS, LocalProjection, core_direction, exact_separation, project_onto

__all__ = ["NORMAL_BLEND", "exact_within", "find_contacts", "near_links", "separation_direction", "surface_normals"]

#: coal's separation of one geometry: triangle (input facet), nearest point [m], normal toward the link, distance.
Separation = tuple[int, FloatArray, FloatArray, float]

#: A link's touching region of a smaller diameter [m] in the tangent plane is a point touch whatever the object
#: clips off it, and so is a clipped polygon: no longer along any axis, :func:`~egws.closing.patches.extreme_points`
#: would give it one point. The relative margin :attr:`~egws.tolerances.Tolerances.hull` (2e-12 m) lies far above
#: the rounding of the clipping and of the change of frame (about 1e-16 m per operation for coordinates of a
#: metre), so the shortcut decides as the full computation, bit for bit (tested); it saves the object's slab,
#: its hull and the clipping for about half the links.
POINT_REGION = SINGLE_POINT * (1.0 - TOL.hull)


#: Gap [m] below which a contact takes its facet's normal (:func:`surface_normals`): far below the tolerance,
#: far above the rounding of a point on a facet (about 1e-17 m for coordinates of a decimetre).
NORMAL_BLEND = 1e-9


def find_contacts(
    collision: HandCollision,
    q: np.ndarray,
    d: np.ndarray,
    place: pin.SE3,
    T_OB: FloatArray,
    tolerance: float,
    *,
    patches: bool = True,
    band: float | None = None,
    law: str = DEFAULT_ENGAGEMENT_LAW,
) -> tuple[tuple[GraspContact, ...], tuple[GraspContact, ...]]:
    r"""Contacts of every link engaged with the object at ``q``: closest points, and patches.

    Without ``band``, the links within ``tolerance`` [m], each of weight 1; with an engagement band :math:`b`
    [m], every link closer than :math:`b`, weighted by :func:`~egws.closing.engagement.engagement` (``law``) of its gap
    (:attr:`GraspContact.engagement`, shared by its patch contacts). ``d`` holds the distances (K,) of every
    collision geometry at ``q`` (exact up to the reach, ``band`` or ``tolerance``, lower bounds above:
    :func:`exact_within`). Without ``band`` each contact's normal is the inward normal :math:`-n_f` of the facet it
    lies on; with one, the closest point and its normal are those of the link with its edges rounded, polished
    (:func:`~egws.closing.separation.exact_separation`), and a patch corner's normal is its facet's blended with
    the closest point's by the patch's size fraction :math:`\phi` (:func:`_link_patch`).
    Returns the closest-point contacts (one per link, in geometry order) and the patch contacts (one or more per
    link, in the same order; none when ``patches`` is False).
    """
    best = _closest_geometries(collision, d, tolerance if band is None else band, band is None)
    normals = np.asarray(collision.target.obj.normals)
    points: list[GraspContact] = []
    corners: list[GraspContact] = []
    separations = [collision.separation(k, q, place, T_OB) for k in best.values()]
    if not separations:
        return (), ()
    if band is not None:  # polished, toward the rounded link's point: coal's normal can be reversed
        separations = [
            _exact_separation(collision, k, q, place, T_OB, s) for k, s in zip(best.values(), separations, strict=True)
        ]
    facets, on_facets = collision.target.contact_facets(
        [s[0] for s in separations], np.array([s[1] for s in separations]), np.array([s[2] for s in separations])
    )
    for (link, k), separation, facet, point in zip(best.items(), separations, facets.tolist(), on_facets, strict=True):
        finger = collision.finger[k]
        weight, inward = _engaged(float(d[k]), separation[2], normals[facet], tolerance, band, law)
        closest = GraspContact(link, frozen(point), frozen(inward), facet, finger, float(d[k]), weight)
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
        corner_points, phi = patch
        for f, x, gap in corner_points:
            normal = -normals[f] if band is None else _corner_normal(collision, k, q, T_OB, x, -normals[f], phi, inward)
            corners.append(GraspContact(link, frozen(x), frozen(normal), f, finger, gap, weight))
    return tuple(points), tuple(corners)


def _corner_normal(
    collision: HandCollision,
    k: int,
    q: np.ndarray,
    T_OB: FloatArray,
    x: FloatArray,
    facet_inward: FloatArray,
    phi: float,
    closest_inward: FloatArray,
) -> FloatArray:
    r"""The inward normal (3,) of a patch corner at ``x`` (3,) [m] on the object, for the engaged model.

    Read from the smooth side, as the closest point's (:func:`~egws.closing.separation.exact_separation`): the
    facet's inward normal ``facet_inward`` where the corner lies inside a face of the object, and at an edge or a
    corner of the object the rounded link's normal seen from ``x`` (geometry ``k``'s core,
    :func:`~egws.closing.separation.core_direction`; a tilted face of the link lying on a rim pushes along its own
    normal). Then blended with the closest point's ``closest_inward`` by the patch's size fraction
    :math:`\phi`: :math:`\phi n_c + (1 - \phi) n_0`, normalised, so that a patch shrinking onto its point takes that
    point's normal.
    """
    _, edge = project_onto(collision.target, x, -facet_inward, 1e-9)
    normal = facet_inward
    if edge is not None:
        M = np.asarray(T_OB) @ collision.forward(q)[k].homogeneous
        toward = core_direction(collision.shapes[k], M, np.asarray(x, dtype=float))
        if toward is not None and float(np.dot(toward, facet_inward)) < 0.0:
            normal = -toward
    blend = phi * normal + (1.0 - phi) * closest_inward
    out: FloatArray = blend / np.linalg.norm(blend)
    return out


def _exact_separation(
    collision: HandCollision, k: int, q: np.ndarray, place: pin.SE3, T_OB: FloatArray, separation: Separation
) -> Separation:
    """Geometry ``k``'s separation with the object's point and the direction toward the link's point, polished.

    The direction is the difference of the two closest points (coal's own normal can come out reversed), polished
    by :func:`~egws.closing.separation.exact_separation` where the link's shape has a closed-form projection; the
    gap stays coal's.
    """
    facet, point, outward, gap = separation
    T = np.asarray(T_OB)
    M = T @ collision.forward(q)[k].homogeneous
    project = LocalProjection(collision.target, point, 2.0 * max(gap, 0.0) + 4.0 * EDGE_RADIUS)
    exact = exact_separation(collision.shapes[k], M, np.asarray(point, dtype=float), outward, project)
    if exact is None:
        _, on_link, _ = collision.witness(k, q, place)
        return facet, point, T[:3, :3] @ on_link + T[:3, 3] - point, gap
    return facet, exact[0], exact[1], gap


def _closest_geometries(collision: HandCollision, d: np.ndarray, reach: float, inclusive: bool) -> dict[str, int]:
    """``{link: its closest geometry}`` of the links with a geometry within ``reach`` [m] (``<=`` or ``<``)."""
    best: dict[str, int] = {}
    for k in collision.every[d <= reach] if inclusive else collision.every[d < reach]:
        link = collision.link[int(k)]
        if link not in best or d[k] < d[best[link]]:
            best[link] = int(k)
    return best


def _engaged(
    gap: float, outward: FloatArray, facet_normal: FloatArray, tolerance: float, band: float | None, law: str
) -> tuple[float, FloatArray]:
    """Weight and inward normal (3,) of a link's closest point at ``gap`` [m]: 1 and the facet's without a band.

    With a band, :func:`~egws.closing.engagement.engagement` of the gap and the separation direction ``outward``
    blended with the facet's outward normal (:func:`surface_normals`): continuous where the closest point crosses
    an edge.
    """
    size = float(np.linalg.norm(outward))
    if band is None or size == 0.0:
        return 1.0 if band is None else float(engagement(gap, tolerance, band, law)), -facet_normal
    direction = outward / size
    blended = surface_normals((max(gap, 0.0) * direction)[None], facet_normal[None])[0]
    return float(engagement(gap, tolerance, band, law)), -blended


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
) -> tuple[list[tuple[int, FloatArray, float]], float] | None:
    r"""Facet, point on the object [m] and gap [m] of each corner of a link's patch, and its size fraction :math:`\phi`.

    None for a point touch. :math:`\phi \in (0, 1]` (:func:`~egws.closing.patches.extreme_points`) scales the
    corners' offsets from the closest point :math:`p_0`; the caller blends each corner's facet normal with the
    closest point's by it, so that a patch shrinking onto its point takes that point's normal too.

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
    chosen, phi = extreme_points(p0 + patch @ basis.T, t1, t2, p0)
    if len(chosen) < 2:
        return None
    limit = np.full(len(chosen), 4.0 * tolerance)
    facets, on_surface, gaps = collision.target.closest_points(chosen, limit, n)
    keep = gaps <= limit
    facets, on_surface = facets[keep], on_surface[keep]
    if len(on_surface) < 2:
        return None
    return [(int(f), x, d_min) for f, x in zip(facets, on_surface, strict=True)], phi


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


def surface_normals(offsets: FloatArray, facet_normals: FloatArray) -> FloatArray:
    r"""Outward unit normals (P, 3) at points :math:`x` off the surface: the direction from the surface, blended.

    A point :math:`x` (a link's nearest point) has its closest point on the object at :math:`c`, on a facet of
    outward normal :math:`n_f`. With :math:`v = \pm (x - c)`, signed so that
    :math:`v \cdot n_f \ge 0`, the normal is
    :math:`(v + \epsilon n_f) / |v + \epsilon n_f|`, :math:`\epsilon` = :data:`NORMAL_BLEND`: the facet normal
    where the corner lies on the surface (a flat face), and where it lies above an edge or a vertex the direction to
    it, which turns continuously through the edge's normal cone as the corner moves, where the facet normal would
    jump from one facet to the next. A direction that leaves the facet's side (:math:`\cdot n_f \le 0`: no point of
    the facet's normal cone; a witness of coal's for a link touching beyond an edge) gives the facet normal.
    ``offsets`` are :math:`x - c` [m] (P, 3), ``facet_normals`` the :math:`n_f`.
    """
    sign = np.where(np.einsum("ij,ij->i", offsets, facet_normals) < 0.0, -1.0, 1.0)[:, None]
    blend = sign * offsets + NORMAL_BLEND * facet_normals
    blend = np.where(np.einsum("ij,ij->i", blend, facet_normals)[:, None] > 0.0, blend, facet_normals)
    out: FloatArray = blend / np.linalg.norm(blend, axis=1)[:, None]
    return out


def exact_within(
    collision: HandCollision, q: np.ndarray, d: np.ndarray, exact: np.ndarray, place: pin.SE3, reach: float
) -> None:
    """Make exact, in place in ``d`` (K,) and ``exact`` (K,), every distance at ``q`` that may be below ``reach`` [m].

    ``d`` holds exact distances where ``exact`` says so and lower bounds elsewhere; a geometry whose bound, or its
    bound to the object's convex hull (:meth:`~egws.closing.collision.HandCollision.hull_bounds`), exceeds
    ``reach`` keeps it.
    """
    candidates = collision.every[(d < reach) & ~exact]
    if not len(candidates):
        return
    bounds = collision.hull_bounds(candidates, q, place)
    d[candidates] = np.maximum(d[candidates], bounds)
    query = candidates[bounds < reach]
    d[query], exact[query] = collision.distances(query, q, place), True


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
