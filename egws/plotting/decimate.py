r"""Large meshes drawn coarser: vertex clustering on a grid, each drawn triangle coloured by its weakest facet.

matplotlib sorts and draws every polygon of a 3-D collection on the CPU; at 42k facets a picture takes about
35 s. A mesh with more than :data:`PICTURE_FACETS` facets is drawn through a grid of cubic cells of edge

.. math:: h = \sqrt{2 A / N} \quad [\text{m}],

with :math:`A` the surface area [m^2] and :math:`N` = :data:`PICTURE_FACETS` (a surface meets about
:math:`A / h^2` cells, and a triangulation has about twice as many triangles as vertices). Every vertex moves to
the mean of its cell's vertices; a facet whose corners fall in three different cells becomes a drawn triangle,
facets on the same three cells share one, and a facet with two corners in one cell is not drawn (its area is
below :math:`h^2`). A drawn triangle takes the smallest force :math:`s_f` [N] of its facets, so a weak spot is
never hidden by the averaging; the weakest facet itself is outlined at full resolution. Q and every number in
the text box are those of the full mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arrays import FloatArray
from ..mesh import ObjectModel
from ..mesh_solid import unique_rows

#: Meshes with more facets than this are drawn decimated (about this many triangles).
PICTURE_FACETS = 20_000


@dataclass(frozen=True)
class Drawn:
    """The triangles a picture draws for an object.

    Attributes
    ----------
    triangles
        Corners [m], shape (n, 3, 3).
    normals
        Unit normals, shape (n, 3), for the shading.
    forces
        :math:`s_f` [N] of each drawn triangle (the smallest of its facets'; ``nan`` when none has one), shape (n,).
    group
        Drawn triangle of each facet of the mesh, ``-1`` for facets not drawn, shape (F,).
    """

    triangles: FloatArray
    normals: FloatArray
    forces: FloatArray
    group: np.ndarray


def drawn_triangles(obj: ObjectModel, forces: FloatArray) -> Drawn:
    """Every facet when the mesh is small, else the clustered triangles of the module docstring."""
    vertices, faces = np.asarray(obj.vertices), np.asarray(obj.faces)
    if obj.facet_count <= PICTURE_FACETS:
        return Drawn(vertices[faces], np.asarray(obj.normals), forces, np.arange(obj.facet_count))
    cell = np.sqrt(2.0 * float(np.sum(obj.areas)) / PICTURE_FACETS)
    keys = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
    first, cluster, _ = unique_rows(keys)
    sums = np.zeros((len(first), 3))
    np.add.at(sums, cluster, vertices)
    centres = sums / np.bincount(cluster, minlength=len(first))[:, None]
    corners = cluster[faces]
    distinct = (corners[:, 0] != corners[:, 1]) & (corners[:, 1] != corners[:, 2]) & (corners[:, 2] != corners[:, 0])
    kept = np.flatnonzero(distinct)
    start = np.argmin(corners[kept], axis=1)
    cyclic = np.take_along_axis(corners[kept], (start[:, None] + np.arange(3)) % 3, axis=1)
    representative, index, _ = unique_rows(cyclic)
    group = np.full(obj.facet_count, -1, dtype=np.int64)
    group[kept] = index
    values = np.full(len(representative), np.nan)
    np.fmin.at(values, index, np.asarray(forces, dtype=float)[kept])
    triangles = centres[cyclic[representative]]
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    normals = np.divide(cross, length, out=np.zeros_like(cross), where=length > 0.0)
    return Drawn(triangles, normals, values, group)
