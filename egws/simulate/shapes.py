r"""The object as MuJoCo collides it: convex pieces that follow the mesh surface exactly, and its inertia.

MuJoCo collides the convex hull of every mesh geom, so a non-convex object (the cup) must be cut into convex
pieces. Here the pieces follow the surface exactly: the facets are grown into patches that are convex (every
patch vertex lies behind the plane of every patch facet, and the patch's normals stay within 60 degrees), and each
patch becomes the hull of its vertices and of the same vertices moved inward along their normals by a thickness
:math:`t` (at most 0.45 of the wall thickness there, measured by a ray cast through the mesh). A patch of a convex
surface offset inward stays behind its facets' planes, so the outer side of every piece is the mesh itself: a probe
touching a piece touches the object where egws put the contact. A mesh of more than :data:`LARGE_MESH_FACETS`
facets is cut into at most :data:`MAX_PIECES` compact clusters instead (:func:`_clusters`): a bounded model, whose
pieces' outer sides lie outside a rough or curved surface by the clusters' concavity.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..arrays import FloatArray
from ..mesh import ObjectModel
from ._mujoco import SimulationError

#: A point is behind a facet's plane when its signed distance is below this fraction of the object's size.
PLANE_TOLERANCE = 1e-7

#: Normals of one patch stay within this angle of the seed's normal [rad].
PATCH_SPREAD = np.radians(60.0)

#: Facets per patch at most (small pieces keep MuJoCo's collision fast and local).
PATCH_FACETS = 48


#: Meshes with more facets grow their collision pieces only near the contacts (see :func:`collision_pieces`).
LARGE_MESH_FACETS = 20_000

#: Most collision pieces of a large mesh: beyond :data:`LARGE_MESH_FACETS` facets, facets are grouped into at most
#: this many compact clusters (:func:`~egws.closing.forest.chunk_triangles`) instead of convex patches, whose count
#: grows with the mesh's resolution (a 200k-facet scan: about 13,000 pieces within 3 cm of six contacts).
MAX_PIECES = 256

#: Entries of one block of the vertex-by-facet distance matrix of :func:`is_convex` (64 MiB of float64).
BLOCK_ENTRIES = 1 << 23


def is_convex(obj: ObjectModel) -> bool:
    r"""Whether every vertex lies behind every facet's plane (within :data:`PLANE_TOLERANCE` of the size).

    A closed mesh is convex exactly when it fills its convex hull: :math:`V_{hull} - V \le \varepsilon A_{hull}`
    with :math:`\varepsilon` the plane tolerance [m] (a vertex :math:`\varepsilon` below the hull removes at most
    :math:`\varepsilon A_{hull}` of volume). An open mesh is checked plane by plane: the largest
    :math:`n_f \cdot v - n_f \cdot c_f` over the vertices is reached at a vertex of their hull, so only the hull's
    vertices are tested, against blocks of facets of at most :data:`BLOCK_ENTRIES` entries, stopping at the first
    block with a vertex in front. Neither builds the vertices x facets matrix (28 GiB at 89,649 x 42,498).
    """
    from scipy.spatial import ConvexHull, QhullError

    size = float(np.ptp(obj.vertices, axis=0).max())
    tolerance = PLANE_TOLERANCE * size
    try:
        hull = ConvexHull(np.asarray(obj.vertices))
    except QhullError:  # flat or degenerate: no hull, and no convex solid
        return False
    if obj.watertight:
        return bool(hull.volume - obj.volume <= tolerance * hull.area)
    points = np.asarray(obj.vertices)[hull.vertices]
    normals, centroids = obj.normals[obj.valid], obj.centroids[obj.valid]
    offsets = np.einsum("fx,fx->f", normals, centroids)
    block = max(1, BLOCK_ENTRIES // len(points))
    for start in range(0, len(normals), block):
        distances = points @ normals[start : start + block].T - offsets[start : start + block]
        if np.any(distances > tolerance):
            return False
    return True


def _wall_thickness(obj: ObjectModel, facets: np.ndarray) -> FloatArray:
    """Distance [m] from each facet's centroid, inward along its normal, to the mesh's other side."""
    mesh = obj.to_trimesh()
    size = float(np.ptp(obj.vertices, axis=0).max())
    origins = obj.centroids[facets] - 1e-6 * size * obj.normals[facets]
    directions = -obj.normals[facets]
    thickness = np.full(len(facets), size)
    locations, rays, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=True)
    if len(rays):
        distance = np.einsum("rx,rx->r", locations - origins[rays], directions[rays])
        keep = distance > 1e-6 * size
        np.minimum.at(thickness, rays[keep], distance[keep])
    return thickness


def _near_facets(obj: ObjectModel, facets: np.ndarray, near: FloatArray, radius: float) -> np.ndarray:
    """Which of ``facets`` have a vertex within ``radius`` [m] of one of the points ``near`` (p, 3), shape (k,)."""
    from scipy.spatial import cKDTree

    close = np.zeros(len(obj.vertices), dtype=bool)
    for hits in cKDTree(np.asarray(obj.vertices)).query_ball_point(near, radius):
        close[hits] = True
    return np.flatnonzero(np.any(close[np.asarray(obj.faces)[facets]], axis=1))


def _patches(obj: ObjectModel, depth: FloatArray, facets: np.ndarray) -> list[list[int]]:
    """Facets grown into convex patches (breadth first over shared edges) no deeper than ``depth`` [m] per facet.

    A patch accepts a neighbour when every patch vertex stays behind every patch facet's plane and no deeper
    than the patch's smallest ``depth`` below it, so that the piece's hull never leaves the wall.
    """
    mesh = obj.to_trimesh()
    size = float(np.ptp(obj.vertices, axis=0).max())
    neighbours: dict[int, list[int]] = {int(f): [] for f in facets}
    for a, b in mesh.face_adjacency:
        if a in neighbours and b in neighbours:
            neighbours[int(a)].append(int(b))
            neighbours[int(b)].append(int(a))
    assigned: set[int] = set()
    patches: list[list[int]] = []
    for seed in neighbours:
        if seed in assigned:
            continue
        patch, queue = [seed], deque(neighbours[seed])
        assigned.add(seed)
        deepest = float(depth[seed])
        cos_spread = np.cos(PATCH_SPREAD)
        while queue and len(patch) < PATCH_FACETS:
            candidate = queue.popleft()
            if candidate in assigned or obj.normals[candidate] @ obj.normals[seed] < cos_spread:
                continue
            trial = [*patch, candidate]
            points = obj.vertices[np.unique(obj.faces[trial])]
            planes = np.einsum("fx,fx->f", obj.normals[trial], obj.centroids[trial])
            signed = points @ obj.normals[trial].T - planes
            limit = min(deepest, float(depth[candidate]))
            if np.all(signed <= PLANE_TOLERANCE * size) and np.all(signed >= -limit):
                deepest = limit
                patch.append(candidate)
                assigned.add(candidate)
                queue.extend(neighbours[candidate])
        patches.append(patch)
    return patches


def _clusters(obj: ObjectModel, facets: np.ndarray) -> list[list[int]]:
    r"""``facets`` (n,) in at most :math:`2\,` :data:`MAX_PIECES` compact clusters of similar normals.

    Median cuts (:func:`~egws.closing.forest.chunk_triangles`) of the points :math:`(c_f, \ell n_f)` with
    :math:`\ell` half the object's size, so that the two sides of a thin wall fall apart, into clusters of at most
    :math:`\lceil n / \text{MAX\_PIECES} \rceil` facets; while there are fewer than :math:`2\,` ``MAX_PIECES``,
    a cluster whose normals leave :data:`PATCH_SPREAD` of their mean is halved again. A cluster of a curved or
    rough surface is not convex: its piece's outer side, the hull of its corners, lies outside the mesh by the
    cluster's concavity (a 200k-facet scan with 0.2 mm noise: about that much), where the patches of a coarser
    mesh follow it exactly.
    """
    from ..closing.forest import chunk_triangles

    facets = np.asarray(facets, dtype=int)
    if facets.size == 0:
        return []
    normals = np.asarray(obj.normals)
    length = 0.5 * float(np.ptp(obj.vertices, axis=0).max())
    points = np.hstack([np.asarray(obj.centroids), length * normals])
    todo = [facets[c] for c in chunk_triangles(points[facets], max(1, -(-len(facets) // MAX_PIECES)))]
    out: list[list[int]] = []
    while todo:
        group = todo.pop()
        mean = normals[group].sum(axis=0)
        spread = float((normals[group] @ (mean / max(float(np.linalg.norm(mean)), 1e-300))).min())
        if len(group) > 1 and spread < np.cos(PATCH_SPREAD) and len(out) + len(todo) + 2 <= 2 * MAX_PIECES:
            todo.extend(group[c] for c in chunk_triangles(points[group], (len(group) + 1) // 2))
            continue
        out.append(group.tolist())
    return out


def collision_pieces(
    obj: ObjectModel, thickness: float, near: FloatArray | None = None, radius: float = np.inf
) -> list[FloatArray]:
    """Vertex sets [m] of the convex pieces MuJoCo collides, in the object frame.

    Parameters
    ----------
    obj
        The object.
    thickness
        Inward thickness :math:`t` of each piece [m] (capped at 0.45 of the local wall thickness).
    near
        Points [m], shape (p, 3): only pieces with a vertex within ``radius`` of one of them are returned.
    radius
        See ``near`` [m].

    Returns
    -------
    list of numpy.ndarray
        One (v, 3) array per piece: the whole mesh's vertices for a convex object.
    """
    if is_convex(obj):
        return [np.asarray(obj.vertices)]
    facets = np.flatnonzero(obj.valid)
    if near is not None and np.isfinite(radius) and obj.facet_count > LARGE_MESH_FACETS:
        facets = facets[_near_facets(obj, facets, np.asarray(near, dtype=float), radius)]
    depths = np.zeros(obj.facet_count)
    depths[facets] = np.minimum(thickness, 0.45 * _wall_thickness(obj, facets))
    pieces = []
    groups = _clusters(obj, facets) if obj.facet_count > LARGE_MESH_FACETS else _patches(obj, depths, facets)
    for patch in groups:
        index = np.unique(obj.faces[patch])
        points = obj.vertices[index]
        if near is not None and np.min(np.linalg.norm(points[:, None] - np.asarray(near)[None], axis=2)) > radius:
            continue
        depth = float(depths[patch].min())
        vertex_normals = np.zeros_like(points)
        corners = np.searchsorted(index, np.asarray(obj.faces)[patch].reshape(-1))  # facet by facet, as a loop
        np.add.at(vertex_normals, corners, np.repeat(obj.normals[patch] * obj.areas[patch][:, None], 3, axis=0))
        vertex_normals /= np.linalg.norm(vertex_normals, axis=1, keepdims=True)
        pieces.append(np.vstack([points, points - depth * vertex_normals]))
    return pieces


def inertia(obj: ObjectModel, mass: float) -> FloatArray:
    r"""Inertia tensor [kg*m^2] about the centre of mass, shape (3, 3), of the object at uniform density.

    A description file's inertia (:attr:`~egws.mesh.ObjectModel.inertia`) is scaled from its mass to ``mass``; a
    watertight mesh uses its volume integrals scaled to ``mass``; an open one the solid box of its extents,
    :math:`I_{xx} = m (d_y^2 + d_z^2) / 12`.
    """
    if obj.inertia is not None and obj.mass:
        scaled: FloatArray = np.asarray(obj.inertia, dtype=float) * (mass / obj.mass)
        return scaled
    if obj.watertight:
        mesh = obj.to_trimesh()
        tensor = np.asarray(mesh.moment_inertia, dtype=float) * (mass / float(mesh.mass))
        return np.asarray(0.5 * (tensor + tensor.T), dtype=float)
    d = np.ptp(obj.vertices, axis=0)
    return np.diag(
        mass / 12.0 * np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2])
    ).astype(float)


def hull_volume(points: FloatArray) -> float:
    """Volume [m^3] of the convex hull of ``points``: 0.0 exactly when they span no volume (flat, collinear).

    A piece spans no volume only when its inward offset is zero (a wall of zero thickness under its facets): MuJoCo
    cannot collide it as a convex mesh, and the simulation model leaves it out (the facets around it still have
    their pieces). Any other Qhull failure is raised, never read as volume 0.

    Raises
    ------
    SimulationError
        Qhull fails on points that are not flat.
    """
    from scipy.spatial import ConvexHull, QhullError

    points = np.asarray(points, dtype=float)
    centered = points - points.mean(axis=0)
    rank = np.linalg.matrix_rank(centered, tol=1e-9 * max(float(np.abs(centered).max()), 1e-300))
    if len(points) < 4 or rank < 3:
        return 0.0
    try:
        return float(ConvexHull(points).volume)
    except QhullError as exn:
        raise SimulationError(
            f"Qhull cannot build the hull of a collision piece of {len(points)} points: {exn}"
        ) from exn
