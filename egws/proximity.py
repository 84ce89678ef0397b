r"""Closest points of a triangle mesh: distances [m] and angle-weighted pseudo-normals, vectorised and cached.

For points :math:`p` the closest point :math:`q^\star` over the triangles of positive area, its distance and the
pseudo-normal :math:`m = \sum_f \alpha_f n_f` of the facets meeting there (Baerentzen and Aanaes, 2005); the checks
of :mod:`egws.surface` build on them. Per-object data (9 floats a facet) is computed once and cached by identity;
on a mesh of more than :data:`LOCAL_FACETS` facets it includes a k-d tree of the centroids, so a point's candidate
facets come from a ball around it instead of a bound on every facet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .arrays import FloatArray, frozen
from .caching import IdentityCache
from .mesh import ObjectModel, load_object
from .tolerances import TOL

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

#: Facets within this fraction of the object's size (its bounding-box diagonal) of the nearest one meet at the
#: point (edges, vertices) (dimensionless).
RELATIVE_SNAP = 1e-6

#: Largest number of point-facet bounds computed at once (8 bytes each, a few arrays): points go in blocks.
BOUND_BLOCK = 1 << 20

#: Largest number of exact point-triangle distances computed at once (about 30 floats each).
PAIR_BLOCK = 1 << 16

#: How many objects keep their precomputed surface data (least recently used dropped first).
CACHE_SIZE = 16

#: Above this many facets a point's candidates come from a k-d tree of the centroids (:func:`_local_candidates`):
#: bounding all 200k facets of a scan took about 4 ms a point, the ball a fraction of a millisecond.
LOCAL_FACETS = 20_000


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
    tree: cKDTree | None  # of the centroids, above LOCAL_FACETS facets


_SURFACES = IdentityCache(CACHE_SIZE)


def _build_surface(obj: ObjectModel) -> _Surface:
    from scipy.spatial import cKDTree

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
        tree=cKDTree(centroids, balanced_tree=False, compact_nodes=False) if index.size > LOCAL_FACETS else None,
    )


def surface_data(obj: ObjectModel) -> _Surface:
    """The object's precomputed surface data, built once per object (cached by identity, weakly)."""
    return _SURFACES.get(obj, "surface", lambda: _build_surface(obj))


def object_size(obj: ObjectModel) -> float:
    r"""The object's size :math:`L` [m]: the diagonal of the bounding box of its facets of positive area."""
    return surface_data(load_object(obj)).size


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


def closest_on_triangles(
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
    v, w = v_in, w_in  # the first region that holds wins (np.select's order; where() is faster on few rows)
    for region, v_region, w_region in reversed(
        list(zip(conditions, [0.0, 1.0, 0.0, t_ab, 0.0, 1.0 - t_bc], [0.0, 0.0, 1.0, 0.0, t_ac, t_bc], strict=True))
    ):
        v, w = np.where(region, v_region, v), np.where(region, w_region, w)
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


def _local_candidates(surf: _Surface, tree: cKDTree, p: FloatArray, snap: float) -> tuple[np.ndarray, np.ndarray]:
    r""":func:`_candidates` from the k-d ``tree`` of the centroids, searched within :math:`u + r_{\max} + 2\,\delta`.

    The ball holds the facets whose centroid lies that close to the point, with :math:`u` the distance to the
    nearest centroid and :math:`r_{\max}` the largest facet radius: a facet outside it has
    :math:`\|p - c_f\| - r_f > u + 2\,\delta`, so :func:`_candidates` drops it too. The bound of :func:`_candidates`
    then filters the ball; within a row the facets keep their order, so every result (the facets meeting at the
    point, their pseudo-normal, the first minimiser) is the same.
    """
    upper, _ = tree.query(p)
    balls = tree.query_ball_point(p, upper + float(surf.radii.max()) + 2.0 * snap, return_sorted=True)
    rows = np.repeat(np.arange(len(p)), [len(b) for b in balls])
    facets = np.concatenate([np.asarray(b, dtype=np.int64) for b in balls])
    q = p[rows]
    centres = surf.stacked[:, : surf.index.size].T[facets]
    lower = np.linalg.norm(q - centres, axis=1) - surf.radii[facets]
    plane = np.abs(np.einsum("ij,ji->i", q, surf.stacked[:, surf.index.size + facets]) - surf.offsets[facets])
    keep = np.maximum(lower, plane) <= upper[rows] + 2.0 * snap
    return rows[keep], facets[keep]


def _run_starts(rows: np.ndarray) -> np.ndarray:
    """Positions where a new value starts in the sorted ``rows``, shape (number of distinct rows,)."""
    return np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])


def _closest_block(obj: ObjectModel, surf: _Surface, p: FloatArray) -> tuple[FloatArray, ...]:
    """:func:`closest_points` for one block of points: distances, points, facets, pseudo-normals, outside."""
    snap = RELATIVE_SNAP * surf.size
    tree = surf.tree
    rows, facets = _candidates(surf, p, snap) if tree is None else _local_candidates(surf, tree, p, snap)
    dist = np.empty(rows.size)
    for start in range(0, rows.size, PAIR_BLOCK):  # distances only, a bounded number of pairs at a time
        part = slice(start, start + PAIR_BLOCK)
        closest, _, _ = closest_on_triangles(obj, p[rows[part]], surf.index[facets[part]])
        dist[part] = np.linalg.norm(p[rows[part]] - closest, axis=1)
    starts = _run_starts(rows)  # every row has a candidate: its nearest centroid
    nearest = np.minimum.reduceat(dist, starts)
    meets = np.flatnonzero(dist <= nearest[rows] + snap)  # the facets meeting at the closest point (a few a row)
    rows, facets = rows[meets], surf.index[facets[meets]]
    closest, bary, tri = closest_on_triangles(obj, p[rows], facets)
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
    surf = surface_data(obj)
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
