r"""Multi-body meshes: the bodies of a mesh (connected components) and their union as one outer surface.

A convex decomposition written as one file (V-HACD, CoACD) is a set of closed hulls that overlap or touch; the
facets where two hulls meet lie inside the object, and a task wrench space built from them gets pushes that no
finger can resist, since nothing can touch there. The union of the bodies is computed with manifold3d (the
optional extra ``egws[meshes]``), the mesh-boolean engine trimesh also uses: its output surface is the boundary
of :math:`\bigcup_k B_k`. manifold3d tracks, for every output triangle, the input triangle it lies on; an input
facet that no output triangle lies on was entirely inside the union (an *internal* facet) and is reported as
dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .arrays import FloatArray
from .exceptions import InvalidMesh
from .mesh_solid import closure, merge_vertices

#: The message when a multi-body mesh is loaded without manifold3d.
INSTALL_HINT = "install the extra egws[meshes] (manifold3d) to unite them, or pass union=False to keep them as they are"


#: A mesh's own vertex groups are taken as its bodies when there are at most this many (else merged vertices).
MAX_BODIES = 1000


@dataclass(frozen=True)
class Union:
    """The result of :func:`unite`: the mesh to use and what was done.

    Attributes
    ----------
    vertices, faces
        The mesh: the union's outer surface [m] when ``united``, else the input mesh unchanged.
    bodies
        Connected bodies of the input mesh.
    remaining
        Bodies after the union (equal to ``bodies`` when nothing was united).
    united
        Whether the union replaced the input mesh.
    internal
        Input facets of positive area entirely inside the union (dropped); 0 when not united.
    note
        Why the bodies were not united (empty when they were, or when there is one body).
    """

    vertices: FloatArray
    faces: np.ndarray
    bodies: int
    remaining: int
    united: bool
    internal: int
    note: str


def bodies(vertex_count: int, merged: np.ndarray) -> np.ndarray:
    """Body label of each facet, shape (F,): facets that share a vertex (of ``merged``, coincident ones merged)."""
    rows = np.repeat(merged[:, 0], 2)
    cols = merged[:, 1:].reshape(-1)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(vertex_count, vertex_count))
    _, labels = connected_components(graph, directed=False)
    _, body = np.unique(labels[merged[:, 0]], return_inverse=True)
    return body.reshape(-1)


def _manifold_module() -> Any:
    try:
        import manifold3d
    except ImportError:
        return None
    return manifold3d


def unite(vertices: FloatArray, faces: np.ndarray, valid: np.ndarray, *, union: bool) -> Union:
    """Detect the bodies of a mesh and, when ``union`` and there are several, replace them by their union.

    Parameters
    ----------
    vertices, faces
        The mesh [m], shapes (V, 3) and (F, 3).
    valid
        Facets of positive area, shape (F,) (the internal count counts only those).
    union
        Unite several bodies (``False`` keeps the mesh as it is and only counts them).

    Returns
    -------
    Union
        Not united, with a note, when there is one body, ``union`` is false, manifold3d is missing (the note is
        :data:`INSTALL_HINT`) or a body is not a closed surface.

    Raises
    ------
    InvalidMesh
        manifold3d refuses the bodies or their union is empty.
    """
    points, merged = merge_vertices(vertices, faces)
    label = bodies(len(points), merged)
    raw = bodies(len(vertices), faces)  # a decomposition's hulls keep their own vertices even where they touch
    if label.max() < raw.max() < MAX_BODIES and not isinstance(_closed_bodies(points, merged, raw), str):
        label = raw
    count = int(label.max()) + 1
    if count <= 1:
        return Union(vertices, faces, count, count, False, 0, "")
    if not union:
        return Union(vertices, faces, count, count, False, 0, "kept as they are (union=False)")
    closed = _closed_bodies(points, merged, label)
    if isinstance(closed, str):
        return Union(vertices, faces, count, count, False, 0, f"not united: {closed}")
    manifold3d = _manifold_module()
    if manifold3d is None:
        return Union(vertices, faces, count, count, False, 0, INSTALL_HINT)
    origin = points.mean(axis=0)
    pieces = [_piece(manifold3d, body_points - origin, rows, ids) for body_points, rows, ids in closed]
    result = manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add)
    if result.status() != manifold3d.Error.NoError or result.is_empty():
        raise InvalidMesh(f"the union of the mesh's {count} bodies failed ({result.status()})")
    out = result.to_mesh64()
    survivors = np.unique(np.asarray(out.face_id, dtype=np.int64))
    inside = np.ones(len(faces), dtype=bool)
    inside[survivors[survivors < len(faces)]] = False
    new_vertices = np.asarray(out.vert_properties, dtype=float)[:, :3] + origin
    new_faces = np.asarray(out.tri_verts, dtype=np.int64)
    remaining = len(result.decompose())
    return Union(new_vertices, new_faces, count, remaining, True, int(np.count_nonzero(inside & valid)), "")


def _closed_bodies(
    points: FloatArray, merged: np.ndarray, label: np.ndarray
) -> list[tuple[FloatArray, np.ndarray, np.ndarray]] | str:
    """Each body as (its vertices, its facets wound outward, their input indices), or why not (one is open)."""
    out = []
    for k in range(int(label.max()) + 1):
        index = np.flatnonzero(label == k)
        used, local = np.unique(merged[index], return_inverse=True)
        rows = local.reshape(-1, 3)
        check = closure(points[used], rows)
        if not check.closed:
            return f"body {k} of {int(label.max()) + 1} is not a closed surface"
        rows = rows[check.kept][:, ::-1] if check.volume < 0.0 else rows[check.kept]
        out.append((points[used], rows, index[check.kept]))
    return out


def _piece(manifold3d: Any, vertices: FloatArray, faces: np.ndarray, ids: np.ndarray) -> Any:
    """One closed body as a manifold3d solid; ``face_id`` carries each triangle's index ``ids`` in the input mesh."""
    mesh = manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
        tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
        face_id=np.ascontiguousarray(ids, dtype=np.uint64),
    )
    piece = manifold3d.Manifold(mesh)
    if piece.status() != manifold3d.Error.NoError:
        raise InvalidMesh(f"manifold3d refuses a body of the mesh as a solid ({piece.status()})")
    return piece
