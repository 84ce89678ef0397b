r"""Whether a triangle mesh is a closed surface, and the centre of mass of the solid it bounds (or of its shell).

The closed-surface test works on the facets' vertex indices after coincident vertices are merged, and it keeps
every facet of zero area: a sliver whose three corners are distinct but collinear stitches a T-junction, and
dropping it would open the surface. What is left out of the test (and of the volume integrals), without changing
the facets the task wrench space sees, is only what carries no surface at all:

- a *null* facet, two of whose corners are the same merged vertex (its other two edges cancel);
- a *duplicated* facet, the same three vertices in the same cyclic order as an earlier one (kept once);
- a pair of facets on the same three vertices wound opposite ways (a double wall: the two cancel).

The rest is closed when every directed edge :math:`(i, j)` occurs exactly once and so does its reverse
:math:`(j, i)`: each edge is shared by exactly two facets that cross it in opposite directions (a consistently
wound 2-manifold without boundary). Volume and centre of mass follow from the divergence theorem,

.. math::

    V = \sum_f \tfrac16\, a_f \cdot (b_f \times c_f), \qquad
    c = \frac{1}{V} \sum_f \tfrac16\, a_f \cdot (b_f \times c_f)\, \frac{a_f + b_f + c_f}{4} \quad [\text{m}],

over the kept facets :math:`(a_f, b_f, c_f)`; a zero-area facet adds nothing to either sum. An open mesh's holes
(the loops of directed edges without a reverse) are closed by a fan to each loop's mean point; when the fans' area
is below :data:`HOLE_FRACTION` of the whole, the holes are taken as gaps in a scanned solid and the centre of mass
is that of the filled volume, otherwise the mesh is taken as a thin shell (a cup drawn as one sheet) and its
centre of mass is the area-weighted surface centroid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .arrays import FloatArray

#: Coincident vertices are merged when they agree to this fraction of the mesh's largest extent (dimensionless).
MERGE_FRACTION = 1e-9

#: Holes whose fans cover less than this fraction of the filled surface are filled for the centre of mass.
HOLE_FRACTION = 0.05


@dataclass(frozen=True)
class Closure:
    """What the closed-surface test found.

    Attributes
    ----------
    closed
        Whether the kept facets form a closed, consistently wound surface.
    kept
        Indices of the facets the test and the volume integrals used, shape (k,).
    null, duplicated, cancelled
        Numbers of facets left out: with a repeated corner, repeating an earlier facet, in opposite pairs.
    open_edges
        Directed edges without a reverse (the holes' rims; 0 when closed).
    volume
        Signed enclosed volume [m^3] of the kept facets (negative when wound inward; meaningful when closed).
    center
        Volumetric centre of mass [m], shape (3,), of the kept facets (``nan`` when the volume is zero).
    """

    closed: bool
    kept: np.ndarray
    null: int
    duplicated: int
    cancelled: int
    open_edges: int
    volume: float
    center: FloatArray


def unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equal rows of an integer array (n, k) grouped: (first index of each group, group of each row, group sizes).

    Groups are numbered in the lexicographic order of their rows, like :func:`numpy.unique` with ``axis=0`` (a
    lexicographic sort of the columns is several times faster than its sort of row bytes).
    """
    if len(rows) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    starts = np.concatenate([[True], np.any(ordered[1:] != ordered[:-1], axis=1)])
    group = np.cumsum(starts) - 1
    inverse = np.empty(len(rows), dtype=np.int64)
    inverse[order] = group
    first = order[starts]
    counts = np.diff(np.append(np.flatnonzero(starts), len(rows)))
    return first, inverse, counts


def merge_vertices(vertices: FloatArray, faces: np.ndarray) -> tuple[FloatArray, np.ndarray]:
    """Vertices that agree to :data:`MERGE_FRACTION` of the size merged: (unique vertices (U, 3), faces (F, 3))."""
    size = max(float(np.ptp(vertices, axis=0).max()), 1e-300)
    keys = np.round((vertices - vertices.min(axis=0)) / (MERGE_FRACTION * size)).astype(np.int64)
    first, inverse, _ = unique_rows(keys)
    return vertices[first], inverse[faces]


def _contains(values: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Whether each of ``queries`` is among the sorted, unique ``values``, shape of ``queries``."""
    if len(values) == 0:
        return np.zeros(queries.shape, dtype=bool)
    position = np.minimum(np.searchsorted(values, queries), len(values) - 1)
    return values[position] == queries


def _edge_codes(faces: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Directed edges of the facets as codes ``i * count + j`` and their reverses, shape (3F,) each."""
    tails = faces.reshape(-1)
    heads = faces[:, [1, 2, 0]].reshape(-1)
    return tails * count + heads, heads * count + tails


def _kept_facets(faces: np.ndarray) -> tuple[np.ndarray, int, int, int]:
    """Facets that carry surface: (indices, null, duplicated, cancelled) as in the module docstring."""
    null = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    index = np.flatnonzero(~null)
    rows = faces[index]
    start = np.argmin(rows, axis=1)
    cyclic = np.take_along_axis(rows, (start[:, None] + np.arange(3)) % 3, axis=1)  # lowest corner first
    first, _, _ = unique_rows(cyclic)
    first = np.sort(first)
    duplicated = len(cyclic) - len(first)
    index, cyclic = index[first], cyclic[first]
    flipped = cyclic[:, [0, 2, 1]]
    _, inverse, pair_counts = unique_rows(np.vstack([cyclic, flipped]))
    paired = pair_counts[inverse[: len(cyclic)]] > 1  # its reverse is a facet too
    return index[~paired], int(np.count_nonzero(null)), duplicated, int(np.count_nonzero(paired))


def _volume_integrals(vertices: FloatArray, faces: np.ndarray) -> tuple[float, FloatArray]:
    """Signed volume [m^3] and volumetric centroid [m] of the closed surface ``faces`` (module docstring)."""
    if len(faces) == 0:
        return 0.0, np.full(3, np.nan)
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    six_v = np.einsum("ij,ij->i", a, np.cross(b, c))
    volume = float(six_v.sum()) / 6.0
    if volume == 0.0:
        return 0.0, np.full(3, np.nan)
    center = (six_v[:, None] * (a + b + c)).sum(axis=0) / (24.0 * volume)
    return volume, center


def closure(vertices: FloatArray, faces: np.ndarray) -> Closure:
    """Run the closed-surface test of the module docstring on a mesh (vertices [m] (V, 3), faces (F, 3))."""
    merged_vertices, merged = merge_vertices(vertices, faces)
    kept, null, duplicated, cancelled = _kept_facets(merged)
    codes, reverse = _edge_codes(merged[kept], len(merged_vertices))
    unique_codes, counts = np.unique(codes, return_counts=True)
    open_edges = int(np.count_nonzero(~_contains(unique_codes, reverse)))
    closed = bool(len(kept) > 0 and np.all(counts == 1) and open_edges == 0)
    volume, center = _volume_integrals(merged_vertices, merged[kept])
    return Closure(closed, kept, null, duplicated, cancelled, open_edges, volume, center)


@dataclass(frozen=True)
class Holes:
    """The holes of an open mesh: how many, the fraction of the filled surface their fans cover, the filled centre."""

    count: int
    fraction: float
    center: FloatArray


def fill_holes(vertices: FloatArray, faces: np.ndarray, kept: np.ndarray) -> Holes:
    r"""Close each hole (a connected set of directed edges without a reverse) by a fan to its mean point.

    Returns the number of holes, the fans' share :math:`A_{fan} / (A_{fan} + A)` of the filled area and the
    volumetric centre of mass [m] of the filled surface (``nan`` when it encloses no volume or a rim is not a
    simple loop, so that the filled surface is not closed).
    """
    points, merged = merge_vertices(vertices, faces)
    rows = merged[kept]
    codes, reverse = _edge_codes(rows, len(points))
    rim = ~_contains(np.unique(codes), reverse)
    count = len(points)
    tails, heads = reverse[rim] // count, reverse[rim] % count  # the missing edges, wound as the fans need them
    graph = coo_matrix((np.ones(len(tails)), (tails, heads)), shape=(count, count))
    _, labels = connected_components(graph, directed=False)
    loops, loop_of_edge = np.unique(labels[tails], return_inverse=True)
    sums = np.zeros((len(loops), 3))
    vertex_loops = np.unique(np.column_stack([labels[tails], tails]), axis=0)
    np.add.at(sums, np.searchsorted(loops, vertex_loops[:, 0]), points[vertex_loops[:, 1]])
    means = sums / np.bincount(np.searchsorted(loops, vertex_loops[:, 0]))[:, None]
    fans = np.column_stack([tails, heads, count + loop_of_edge])
    filled_points = np.vstack([points, means])
    filled = np.vstack([rows, fans])
    area = _area(filled_points, rows)
    fan_area = _area(filled_points, fans)
    check = closure(filled_points, filled)
    center = check.center if check.closed and check.volume != 0.0 else np.full(3, np.nan)
    return Holes(len(loops), fan_area / max(fan_area + area, 1e-300), center)


def _area(vertices: FloatArray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return 0.5 * float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
