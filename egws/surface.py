r"""Contacts against the object's surface: each contact must lie on it and its normal must point into the object.

A wrong contact does not fail downstream: a point 1 m away from a 6 cm box, a contact normal pointing out of the
object, or a mesh in millimetres with contacts in metres all give a plausible, wrong Q. :func:`check_contacts`
refuses them before any wrench is built.

For a contact at :math:`p` [m] the closest point of the surface is

.. math::

    q^\star = \arg\min_{q \in \bigcup_f T_f} \|p - q\|, \qquad d = \|p - q^\star\| \quad [\text{m}],

over the triangles :math:`T_f` of positive area. The contact is on the surface when :math:`d \le \varepsilon`, the
tolerance [m] (default :data:`RELATIVE_TOLERANCE` times the object's size :math:`L`, the diagonal of its bounding
box). Its inward normal :math:`n` must satisfy

.. math::

    n \cdot m < 0, \qquad m = \sum_{f : d_f \le d + \delta} \alpha_f\, n_f,

where :math:`n_f` is the outward normal of facet :math:`f`, :math:`d_f` its distance to :math:`p`, and
:math:`\alpha_f` the angle [rad] the facet spans around its own closest point (:math:`2\pi` inside the facet,
:math:`\pi` on an edge, the facet's corner angle on a vertex): :math:`m` is the angle-weighted pseudo-normal of
Baerentzen and Aanaes (2005), so on a face it is the face's normal, on an edge the sum of the two faces' normals
and on a vertex the angle-weighted sum of the facets meeting there. Every direction of the (negated) normal cone
of a convex edge or vertex passes the test, and every such direction reversed fails it. :math:`\delta` is
:data:`RELATIVE_SNAP` times :math:`L`: facets that close to the nearest count as meeting at the contact.
"""

from __future__ import annotations

import math
import threading
import warnings
import weakref
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .arrays import FloatArray, frozen
from .contacts import Contact
from .contacts import check_contacts as check_contact_items
from .exceptions import EgwsWarning, InvalidContact, InvalidInput
from .mesh import ObjectModel, load_object
from .tolerances import TOL
from .validation import positive_scalar

#: Default surface tolerance as a fraction of the object's size :math:`L` (bounding-box diagonal) (dimensionless):
#: 1 % of :math:`L` is 1.3 mm on the paper's 6 x 6 x 10 cm box, five times the chord error of its 29-section
#: cylinder and a quarter of the cup's 5 mm wall.
RELATIVE_TOLERANCE = 1e-2

#: Facets within this fraction of :math:`L` of the nearest one meet at the contact (edges, vertices) (dimensionless).
RELATIVE_SNAP = 1e-6

#: ``|n . m|`` below this (unit vectors) means the contact normal is tangent to the surface (dimensionless).
TANGENT_TOLERANCE = TOL.orthonormal

#: Unit mix-ups recognised, as (factor, object's unit, contacts' unit): the contact positions times ``factor``
#: lie on the surface when the object is in ``object's unit`` and the contacts in ``contacts' unit``.
UNIT_MIXUPS: tuple[tuple[float, str, str], ...] = (
    (1000.0, "millimetres", "metres"),
    (1e-3, "metres", "millimetres"),
    (100.0, "centimetres", "metres"),
    (1e-2, "metres", "centimetres"),
)

#: Factors of :data:`UNIT_MIXUPS` also suspected when the contacts are not on the rescaled surface but their RMS
#: distance from the origin is within a factor 3 of the rescaled object's (a contact 1 m off a 6 cm box is not).
SUSPECTED_FACTORS = (1000.0, 1e-3)

#: Largest number of point-facet bounds computed at once (8 bytes each, a few arrays): points go in blocks.
BOUND_BLOCK = 1 << 20

#: Largest number of exact point-triangle distances computed at once (about 30 floats each).
PAIR_BLOCK = 1 << 16

#: How many objects keep their precomputed surface data (least recently used dropped first).
CACHE_SIZE = 16


@dataclass(frozen=True)
class _Surface:
    """Per-object bounds data over the facets of positive area (F' of them): 9 floats a facet."""

    index: np.ndarray  # (F',) facet indices in the input mesh
    stacked: FloatArray  # (3, 2 F') [c_f^T | n_f^T]: one product gives p . c_f and p . n_f
    centroid_sq: FloatArray  # (F',) |c_f|^2 [m^2]
    offsets: FloatArray  # (F',) n_f . c_f [m]
    radii: FloatArray  # (F',) largest vertex distance from the centroid [m]
    size: float  # bounding-box diagonal L [m]
    spread: float  # RMS vertex distance from the origin [m]


_CACHE: dict[int, tuple[weakref.ref[ObjectModel], _Surface]] = {}
_CACHE_LOCK = threading.Lock()


def _build_surface(obj: ObjectModel) -> _Surface:
    index = np.flatnonzero(obj.valid)
    faces = obj.faces[index]
    centroids = obj.centroids[index]
    normals = obj.normals[index]
    radii = np.zeros(index.size)
    for corner in range(3):  # one vertex at a time: no (F, 3, 3) temporary on large meshes
        np.maximum(radii, np.linalg.norm(obj.vertices[faces[:, corner]] - centroids, axis=1), out=radii)
    used = np.zeros(obj.vertices.shape[0], dtype=bool)
    used[faces.ravel()] = True
    vertices = obj.vertices[used]
    return _Surface(
        index=frozen(index, np.int64),
        stacked=frozen(np.hstack([centroids.T, normals.T])),
        centroid_sq=frozen(np.einsum("ij,ij->i", centroids, centroids)),
        offsets=frozen(np.einsum("ij,ij->i", normals, centroids)),
        radii=frozen(radii),
        size=float(np.linalg.norm(np.ptp(vertices, axis=0))),
        spread=float(np.sqrt(np.mean(np.einsum("ij,ij->i", vertices, vertices)))),
    )


def _surface(obj: ObjectModel) -> _Surface:
    """The object's precomputed surface data, built once per object (cached by identity, weakly)."""
    key = id(obj)
    with _CACHE_LOCK:
        hit = _CACHE.pop(key, None)
        if hit is not None and hit[0]() is obj:  # a dead reference means the id was reused by a new object
            _CACHE[key] = hit  # most recently used last
            return hit[1]
    data = _build_surface(obj)
    with _CACHE_LOCK:
        _CACHE[key] = (weakref.ref(obj), data)
        while len(_CACHE) > CACHE_SIZE:
            del _CACHE[next(iter(_CACHE))]
    return data


def object_size(obj: ObjectModel) -> float:
    r"""The object's size :math:`L` [m]: the diagonal of the bounding box of its facets of positive area."""
    return _surface(load_object(obj)).size


@dataclass(frozen=True)
class SurfacePoints:
    r"""Closest surface points of a set of query points.

    Attributes
    ----------
    distances
        :math:`d_i = \|p_i - q_i^\star\|` [m], shape (C,).
    points
        Closest points :math:`q_i^\star` [m], shape (C, 3).
    facets
        Index (in the input mesh) of a facet containing :math:`q_i^\star`, shape (C,).
    pseudo_normals
        Unit angle-weighted pseudo-normal :math:`m_i / \|m_i\|` of the facets meeting at :math:`q_i^\star`,
        shape (C, 3) (a zero row where they cancel, as for two facets back to back).
    outside
        Whether :math:`(p_i - q_i^\star) \cdot m_i > 0`, i.e. the point lies outside the object, shape (C,).
    """

    distances: FloatArray
    points: FloatArray
    facets: np.ndarray
    pseudo_normals: FloatArray
    outside: np.ndarray


def _closest_on_triangles(
    obj: ObjectModel, points: FloatArray, facets: np.ndarray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Closest points of triangles ``facets`` (input indices, shape (K,)) to ``points`` (shape (K, 3)), pairwise.

    Ericson, *Real-Time Collision Detection* (2005), section 5.1.5, vectorised: with :math:`d_1 = ab \cdot ap`,
    :math:`d_2 = ac \cdot ap` the other four dot products follow from :math:`|ab|^2, |ac|^2, ab \cdot ac`; the
    Voronoi region of the triangle that contains :math:`p` selects the barycentrics :math:`(u, v, w)`,
    :math:`q = u a + v b + w c`. Returns the points [m], shape (K, 3), the barycentrics, shape (K, 3), and the
    triangles' vertices [m], shape (K, 3, 3).
    """
    tri = obj.vertices[obj.faces[facets]]
    a = tri[:, 0]
    ab, ac = tri[:, 1] - a, tri[:, 2] - a
    ap = points - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    abab, acac, abac = (ab * ab).sum(axis=1), (ac * ac).sum(axis=1), (ab * ac).sum(axis=1)
    d3, d4 = d1 - abab, d2 - abac  # ab . bp, ac . bp
    d5, d6 = d1 - abac, d2 - acac  # ab . cp, ac . cp
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        total = va + vb + vc
        v_in, w_in = vb / total, vc / total
    conditions = [
        (d1 <= 0) & (d2 <= 0),  # vertex a
        (d3 >= 0) & (d4 <= d3),  # vertex b
        (d6 >= 0) & (d5 <= d6),  # vertex c
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),  # edge ab
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),  # edge ac
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),  # edge bc
    ]
    zero, one = np.zeros_like(d1), np.ones_like(d1)
    v = np.select(conditions, [zero, one, zero, t_ab, zero, 1.0 - t_bc], v_in)
    w = np.select(conditions, [zero, zero, one, zero, t_ac, t_bc], w_in)
    bary = np.stack([1.0 - v - w, v, w], axis=1)
    return a + v[:, None] * ab + w[:, None] * ac, bary, tri


def _facet_angles(tri: FloatArray, bary: FloatArray, snap: float) -> FloatArray:
    r"""Angle [rad] each triangle spans around its point of barycentrics ``bary``, shape (K,).

    :math:`2\pi` inside, :math:`\pi` within ``snap`` [m] of one edge, the corner's angle within ``snap`` of two
    edges. ``tri`` holds the vertices [m], shape (K, 3, 3); ``bary`` the barycentrics, shape (K, 3).
    """
    opposite = np.stack([tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 0]], axis=1)  # (K, 3, 3)
    double_area = np.linalg.norm(np.cross(opposite[:, 2], -opposite[:, 1]), axis=1)
    heights = double_area[:, None] / np.linalg.norm(opposite, axis=2)  # altitude from each vertex [m]
    edges = (bary * heights <= snap).sum(axis=1)  # bary_i * height_i: distance to the edge opposite vertex i
    top = np.argmax(bary, axis=1)
    rows = np.arange(tri.shape[0])
    u, v = -opposite[rows, (top + 2) % 3], opposite[rows, (top + 1) % 3]  # the two edges leaving vertex ``top``
    corner = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("ij,ij->i", u, v))
    return np.where(edges == 0, 2.0 * math.pi, np.where(edges == 1, math.pi, corner))


def _candidates(surf: _Surface, p: FloatArray, snap: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Pairs (row of ``p``, facet position in ``surf``) that may hold a point's nearest facet, rows sorted.

    A facet is kept when its lower bound :math:`\max(\|p - c_f\| - r_f,\ |n_f \cdot p - n_f \cdot c_f|)` does
    not exceed the distance to the nearest centroid (which is on the surface, so an upper bound of :math:`d`)
    by more than ``2 snap``.
    """
    count = surf.index.size
    products = p @ surf.stacked  # (C, 2 F'): p . c_f, then p . n_f
    lower = products[:, :count]
    lower *= -2.0
    lower += (p * p).sum(axis=1)[:, None]
    lower += surf.centroid_sq[None, :]
    np.maximum(lower, 0.0, out=lower)
    np.sqrt(lower, out=lower)  # |p - c_f|
    upper = lower.min(axis=1)
    lower -= surf.radii[None, :]
    plane = products[:, count:]
    plane -= surf.offsets[None, :]
    np.abs(plane, out=plane)  # |n_f . p - n_f . c_f|
    np.maximum(lower, plane, out=lower)
    rows, facets = np.nonzero(lower <= upper[:, None] + 2.0 * snap)
    return rows, facets


def _run_starts(rows: np.ndarray) -> np.ndarray:
    """Positions where a new value starts in the sorted ``rows``, shape (number of distinct rows,)."""
    return np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])


def _closest_block(obj: ObjectModel, surf: _Surface, p: FloatArray) -> tuple[FloatArray, ...]:
    """:func:`closest_points` for one block of points: distances, points, facets, pseudo-normals, outside."""
    snap = RELATIVE_SNAP * surf.size
    rows, facets = _candidates(surf, p, snap)
    dist = np.empty(rows.size)
    for start in range(0, rows.size, PAIR_BLOCK):  # distances only, a bounded number of pairs at a time
        part = slice(start, start + PAIR_BLOCK)
        closest, _, _ = _closest_on_triangles(obj, p[rows[part]], surf.index[facets[part]])
        dist[part] = np.linalg.norm(p[rows[part]] - closest, axis=1)
    starts = _run_starts(rows)  # every row has a candidate: its nearest centroid
    nearest = np.minimum.reduceat(dist, starts)
    meets = np.flatnonzero(dist <= nearest[rows] + snap)  # the facets meeting at the closest point (a few a row)
    rows, facets = rows[meets], surf.index[facets[meets]]
    closest, bary, tri = _closest_on_triangles(obj, p[rows], facets)
    weight = _facet_angles(tri, bary, snap)
    starts = _run_starts(rows)
    pseudo = np.add.reduceat(weight[:, None] * obj.normals[facets], starts, axis=0)
    norm = np.linalg.norm(pseudo, axis=1)
    unit = np.divide(pseudo, norm[:, None], out=np.zeros_like(pseudo), where=norm[:, None] > TOL.zero_norm)
    best = np.flatnonzero(dist[meets] == nearest[rows])
    best = best[_run_starts(rows[best])]  # the first minimiser of each row
    points_out = closest[best]
    outside = np.einsum("ij,ij->i", p - points_out, unit) > 0.0
    return nearest, points_out, facets[best], unit, outside


def closest_points(obj: ObjectModel, points: Any) -> SurfacePoints:
    r"""Closest points of the object's surface to ``points`` [m], shape (C, 3), with the pseudo-normal there.

    Exact point-triangle distances are computed for the candidate facets of :func:`_candidates` only; points are
    taken in blocks of at most :data:`BOUND_BLOCK` point-facet bounds and candidates :data:`PAIR_BLOCK` at a time,
    so that memory stays bounded (tens of MB) on meshes of millions of facets.
    """
    obj = load_object(obj)
    surf = _surface(obj)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if p.shape[0] == 0:
        empty = np.zeros((0, 3))
        return SurfacePoints(
            frozen(np.zeros(0)), frozen(empty), frozen(np.zeros(0), np.int64), frozen(empty), frozen(np.zeros(0), bool)
        )
    step = max(1, BOUND_BLOCK // max(surf.index.size, 1))
    parts = [_closest_block(obj, surf, p[k : k + step]) for k in range(0, p.shape[0], step)]
    distances, points_out, facets, unit, outside = (np.concatenate(column) for column in zip(*parts, strict=True))
    return SurfacePoints(
        distances=frozen(distances),
        points=frozen(points_out),
        facets=frozen(facets, np.int64),
        pseudo_normals=frozen(unit),
        outside=frozen(outside, bool),
    )


def _vec(v: FloatArray) -> str:
    return "(" + ", ".join(f"{x + 0.0:.6g}" for x in v) + ")"  # + 0.0 prints -0.0 as 0


def _listed(indices: np.ndarray, singular: str, plural: str) -> str:
    """``"contact 3 is"`` or ``"contacts 1, 2 are"``: the contacts named, with the verb for their count."""
    if indices.size == 1:
        return f"contact {int(indices[0])} {singular}"
    return f"contacts {', '.join(str(int(i)) for i in indices)} {plural}"


def _unit_mixup(obj: ObjectModel, positions: FloatArray, tolerance: float) -> str:
    """Why every contact may be off the surface: a unit mix-up, or ``""`` if none is recognised."""
    surf = _surface(obj)
    for factor, object_unit, contact_unit in UNIT_MIXUPS:
        if np.all(closest_points(obj, positions * factor).distances <= tolerance):
            return (
                f"the object looks like it is in {object_unit} and the contacts in {contact_unit} (the contact "
                f"positions times {factor:g} lie on its surface): give both in metres"
            )
    spread = float(np.sqrt(np.mean((positions * positions).sum(axis=1))))
    for factor, object_unit, contact_unit in UNIT_MIXUPS:
        ratio = spread * factor / surf.spread if surf.spread > 0.0 else 0.0
        if factor in SUSPECTED_FACTORS and 1.0 / 3.0 <= ratio <= 3.0:
            return (
                f"the object looks like it is in {object_unit} and the contacts in {contact_unit} (the contacts "
                f"lie about {factor:g} times too {'close to' if factor > 1 else 'far from'} the origin): give both "
                "in metres"
            )
    return ""


def _off_surface_message(
    obj: ObjectModel, positions: FloatArray, found: SurfacePoints, off: np.ndarray, tolerance: float
) -> str:
    surf = _surface(obj)
    k = int(off[0])
    side = "outside" if found.outside[k] else "inside"
    distance = float(found.distances[k])
    relative = distance / surf.size
    message = (
        f"contact {k} at {_vec(positions[k])} m is {distance:.4g} m {side} the object's surface "
        f"({relative:.3g} x its size {surf.size:.4g} m), more than the surface tolerance {tolerance:.4g} m"
    )
    if off.size > 1:
        message += f"; {_listed(off[1:], 'is', 'are')} off it too"
    if off.size == positions.shape[0]:
        mixup = _unit_mixup(obj, positions, tolerance)
        if mixup:
            message += f"; {mixup}"
    return message


def check_contacts(
    obj: ObjectModel,
    contacts: tuple[Contact, ...],
    *,
    tolerance: float | None = None,
    flip_normals: bool = False,
) -> tuple[tuple[Contact, ...], tuple[str, ...]]:
    r"""Check that every contact lies on the object's surface with its normal pointing into the object.

    Parameters
    ----------
    obj
        The object (an :class:`~egws.mesh.ObjectModel`, or anything :func:`~egws.mesh.load_object` reads).
    contacts
        The contacts, positions [m] in the object's frame, normals inward.
    tolerance
        Largest distance :math:`\varepsilon` [m] of a contact from the surface; ``None`` for
        :data:`RELATIVE_TOLERANCE` times the object's size :math:`L` (its bounding-box diagonal).
    flip_normals
        Reverse a normal that points out of the object (:math:`n \cdot m > 0`) instead of refusing it; each flip
        is returned as a note and issued as an :class:`~egws.exceptions.EgwsWarning`.

    Returns
    -------
    contacts, notes
        The contacts (those flipped replaced by copies with :math:`-n`) and one note per flipped normal
        (``"contact 2: normal flipped to point into the object"``).

    Raises
    ------
    InvalidContact
        A contact is farther than :math:`\varepsilon` from the surface (the message names it, its position, its
        distance in m and in multiples of :math:`L`, and the tolerance; a unit mix-up of the object and the
        contacts is named), a normal is tangent to the surface, or a normal points out of the object and
        ``flip_normals`` is false.
    InvalidInput
        ``tolerance`` is negative or not finite.
    """
    obj = load_object(obj)
    items = check_contact_items(contacts)
    surf = _surface(obj)
    eps = (
        RELATIVE_TOLERANCE * surf.size
        if tolerance is None
        else positive_scalar(tolerance, "surface tolerance", InvalidInput, allow_zero=True, unit="m")
    )
    positions = np.array([c.position for c in items])
    found = closest_points(obj, positions)
    off = np.flatnonzero(found.distances > eps)
    if off.size:
        raise InvalidContact(_off_surface_message(obj, positions, found, off, eps))
    normals = np.array([c.normal for c in items])
    cosines = np.einsum("ij,ij->i", normals, found.pseudo_normals)
    defined = np.linalg.norm(found.pseudo_normals, axis=1) > 0.0
    tangent = np.flatnonzero(defined & (np.abs(cosines) <= TANGENT_TOLERANCE))
    if tangent.size:
        k = int(tangent[0])
        raise InvalidContact(
            f"contact {k}: normal {_vec(normals[k])} is tangent to the surface at {_vec(found.points[k])} m "
            f"(outward surface normal {_vec(found.pseudo_normals[k])}); a contact normal points into the object"
        )
    flipped = np.flatnonzero(defined & (cosines > TANGENT_TOLERANCE))
    if flipped.size and not flip_normals:
        k = int(flipped[0])
        others = f"; {_listed(flipped[1:], 'points', 'point')} out too" if flipped.size > 1 else ""
        raise InvalidContact(
            f"contact {k}: normal {_vec(normals[k])} points out of the object at {_vec(found.points[k])} m "
            f"(outward surface normal {_vec(found.pseudo_normals[k])}, cosine {cosines[k]:+.3g}); contact normals "
            f"point into the object (flip_normals=True reverses them){others}"
        )
    notes = [
        f"contact {k}: normal not checked, the facets meeting at {_vec(found.points[k])} m face opposite ways"
        for k in np.flatnonzero(~defined)
    ]
    result = list(items)
    for j in flipped.tolist():
        result[j] = replace(items[j], normal=-items[j].normal)
        note = f"contact {j}: normal flipped to point into the object"
        warnings.warn(note, EgwsWarning, stacklevel=2)
        notes.append(note)
    return tuple(result), tuple(notes)
