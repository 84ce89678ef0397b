r"""The object's convex hull as a coal shape: the closing's cheap screen before the BVH.

:func:`object_hull` is called once per object by :class:`~egws.closing.target.ObjectCollision`. Two things make
Qhull's hull unfit for coal as it comes, and are handled here: a finely subdivided flat face gives Qhull many
coplanar points to merge (:func:`flat_interior` leaves out the corners that cannot be hull corners first), and
Qhull fans a planar face of :math:`n` corners from one corner, which coal refuses beyond
:data:`COAL_MAX_NEIGHBORS` neighbours (:func:`_bounded_valence` re-cuts such faces as zigzag strips).
"""

from __future__ import annotations

import coal
import numpy as np

from ..arrays import FloatArray

__all__ = ["COAL_MAX_NEIGHBORS", "HULL_THINNING", "flat_interior", "object_hull"]


#: Meshes with more distinct corners than this leave out the corners inside flat closed stars
#: (:func:`flat_interior`) before Qhull builds their hull: the same hull, without Qhull's slow merging of the many
#: coplanar points of a finely subdivided flat face (a 2M-facet cylinder: about 1M points, 16 s of Qhull).
HULL_THINNING = 50_000


#: Most neighbours coal keeps for a vertex of a :class:`coal.Convex` (it counts them in an unsigned char and
#: refuses 255 or more with "Too many neighbors").
COAL_MAX_NEIGHBORS = 254


def flat_interior(triangles: np.ndarray, normals: FloatArray, tolerance: float = 1e-9) -> np.ndarray:
    r"""Which vertices lie inside a flat closed star, so that they cannot be corners of the convex hull, shape (V,).

    Vertex :math:`v` qualifies when every edge at it is shared by exactly two of the triangles (its star is a
    closed disc) and the normals :math:`n_f` of its triangles agree, :math:`1 - n_f \cdot n_{f_0} \le` ``tolerance``:
    :math:`v` then lies inside the polygon of its neighbours, a convex combination of other points, and the hull
    of the remaining vertices is the whole hull (to about ``tolerance`` times the star's size, far below
    :data:`~egws.closing.collision.HULL_SLACK`). Open, non-manifold or curved stars are kept.

    Parameters
    ----------
    triangles
        Vertex indices of each triangle (coincident vertices merged), shape (T, 3).
    normals
        Unit normal of each triangle, shape (T, 3).
    tolerance
        Largest :math:`1 - \cos` of the angle between two normals of one flat star.
    """
    count = int(triangles.max()) + 1
    edges = np.sort(np.stack([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]], 1), axis=2)
    keys = np.sort((edges[..., 0] * count + edges[..., 1]).reshape(-1))
    first = np.r_[True, keys[1:] != keys[:-1]]
    odd = keys[first][np.bincount(np.cumsum(first) - 1) != 2]  # the edges not shared by exactly two triangles
    kept = np.zeros(count, dtype=bool)
    kept[odd // count] = kept[odd % count] = True
    corner, corner_normal = triangles.reshape(-1), np.repeat(normals, 3, axis=0)
    reference = np.zeros((count, 3))
    reference[corner] = corner_normal  # any one triangle's normal at each vertex
    bend = np.zeros(count)
    np.maximum.at(bend, corner, 1.0 - np.einsum("ij,ij->i", corner_normal, reference[corner]))
    used = np.zeros(count, dtype=bool)
    used[corner] = True
    return used & ~kept & (bend <= tolerance)


def object_hull(
    vertices: FloatArray, triangles: np.ndarray, normals: FloatArray, merged: np.ndarray
) -> coal.Convex | None:
    """The convex hull of the corners of the object's valid triangles, as a coal shape (None: no hull screen).

    Parameters
    ----------
    vertices
        The object's vertices [m], shape (V, 3).
    triangles
        Vertex indices of its valid triangles, shape (T, 3).
    normals
        Their unit normals, shape (T, 3).
    merged
        One index per distinct vertex (:func:`~egws.closing.target.merge_coincident`), shape (V,). Above
        :data:`HULL_THINNING` corners, those inside flat closed stars (:func:`flat_interior`) are left out first.
    """
    corners = np.flatnonzero(np.bincount(triangles.reshape(-1), minlength=len(vertices)))
    if len(corners) > HULL_THINNING:
        flat = flat_interior(merged[triangles], normals)
        corners = corners[~flat[merged[corners]]]
    return _convex_hull(vertices[corners])


def _convex_hull(points: FloatArray) -> coal.Convex | None:
    """The convex hull of points [m] (N, 3) as a coal shape, or None when coal cannot hold it.

    None when the points span no volume, or when a hull vertex keeps more than :data:`COAL_MAX_NEIGHBORS`
    neighbours after :func:`_bounded_valence` (a fine polar fan); the hull screen is then off and every
    distance goes to the BVH (:meth:`~egws.closing.collision.HandCollision.hull_bounds` gives ``-inf``).
    """
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    index = np.full(len(points), -1, dtype=int)
    index[hull.vertices] = np.arange(len(hull.vertices))
    simplices = index[hull.simplices]  # (T, 3) indices into hull.vertices
    corners = np.asarray(points[hull.vertices], dtype=float)
    if _most_neighbors(simplices) > COAL_MAX_NEIGHBORS:
        simplices = _bounded_valence(corners, simplices, hull.equations)
        if _most_neighbors(simplices) > COAL_MAX_NEIGHBORS:
            return None
    vertices, triangles = coal.StdVec_Vec3s(), coal.StdVec_Triangle()
    for corner in corners:
        vertices.append(corner)
    for a, b, c in simplices.tolist():
        triangles.append(coal.Triangle(a, b, c))
    return coal.Convex(vertices, triangles)


def _most_neighbors(triangles: np.ndarray) -> int:
    """The largest number of distinct edge neighbours of a vertex of triangles (T, 3)."""
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges = np.unique(np.vstack([edges, edges[:, ::-1]]), axis=0)
    return int(np.bincount(edges[:, 0]).max())


def _bounded_valence(corners: FloatArray, triangles: np.ndarray, planes: FloatArray) -> np.ndarray:
    r"""The hull's triangles (T, 3) with every planar face re-triangulated as a zigzag strip, shape (T', 3).

    Qhull triangulates a planar face of :math:`n` corners (the cap of a fine cylinder) as a fan from one corner,
    which then has :math:`n - 1` neighbours. Every triangle is turned outward (``planes`` (T, 4): Qhull's outward
    normals and offsets), and the triangles sharing a plane (equal rows) are merged into their boundary loop
    :math:`v_0 \dots v_{n-1}` and cut along the strip
    :math:`v_0, v_1, v_{n-1}, v_2, v_{n-2}, \dots`: each corner lies in at most three of its triangles.
    A face whose boundary is not one loop is kept as Qhull gave it.
    """
    a, b, c = (corners[triangles[:, i]] for i in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), planes[:, :3]) < 0.0
    triangles = np.where(inward[:, None], triangles[:, ::-1], triangles)  # every triangle turning outward
    _, group = np.unique(planes, axis=0, return_inverse=True)
    group = group.reshape(-1)
    out = [triangles[np.bincount(group)[group] < 3]]
    for g in np.flatnonzero(np.bincount(group) >= 3).tolist():
        face = triangles[group == g]
        loop = _boundary_loop(face)
        out.append(face if loop is None else _zigzag(loop))
    return np.vstack(out)


def _boundary_loop(face: np.ndarray) -> np.ndarray | None:
    """The corners (n,) of the boundary of outward triangles (T, 3) of one plane, in their turning order.

    None when the boundary is not one simple loop.
    """
    directed = {(int(u), int(v)) for t in face.tolist() for u, v in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    after = {u: v for u, v in directed if (v, u) not in directed}
    if not after:
        return None
    start = next(iter(after))
    loop = [start]
    while (nxt := after.get(loop[-1])) is not None and nxt != start and len(loop) <= len(after):
        loop.append(nxt)
    return np.asarray(loop) if nxt == start and len(loop) == len(after) else None


def _zigzag(loop: np.ndarray) -> np.ndarray:
    r"""Triangles (n - 2, 3) cutting a convex loop (n,) along :math:`v_0, v_1, v_{n-1}, v_2, v_{n-2}, \dots`.

    Each triangle lists its corners in the loop's order, so it keeps the loop's orientation.
    """
    n = len(loop)
    k = np.arange(n)
    strip = np.where(k % 2 == 1, (k + 1) // 2, (n - k // 2) % n)  # positions 0, 1, n-1, 2, n-2, ...
    positions = np.sort(np.stack([strip[:-2], strip[1:-1], strip[2:]], axis=1), axis=1)
    return loop[positions]
