r"""The closest features of a triangle mesh to a convex shape's core: support points, edges, faces.

A convex core :math:`L` (a link's collision shape shrunk by its edge rounding, :mod:`egws.closing.separation`) with
its closest-point map :math:`\Pi_L` meets a triangle at the smallest distance either inside it (the foot of its
support point along the triangle's inward normal) or on one of its edges (the convex function
:math:`|e(s) - \Pi_L(e(s))|` along the edge, minimised by regula falsi). :func:`nearest_feature` takes the least
over a set of triangles: the exact distance of the core to them.
"""

from __future__ import annotations

from collections.abc import Callable

import coal
import numpy as np

from ..arrays import FloatArray

__all__ = ["EDGE_BISECTIONS", "edge_bound", "nearest_feature", "on_edge", "support_point", "unique_edges"]

#: Largest number of regula-falsi steps for the closest point along an edge of the object (:func:`on_edge`); it
#: stops once the bracket is below 1e-15 of the edge or the slope is exactly 0.
EDGE_BISECTIONS = 60


def support_point(shape: coal.CollisionGeometry, d: FloatArray, inset: float = 0.0) -> FloatArray | None:
    r"""The point (3,) [m] of a shape's core (shrunk by ``inset``) farthest along ``d`` (3,), in its frame, or None.

    Box: :math:`\mathrm{sign}(d) \odot (h - \rho)`. Cylinder: :math:`(r - \rho)\, d_{xy} / |d_{xy}|` and
    :math:`\mathrm{sign}(d_z) (l - \rho)`. Capsule: :math:`(0, 0, \mathrm{sign}(d_z)\, l) + r\, d / |d|`;
    sphere: :math:`r\, d / |d|`. A tie (a component of :math:`d` exactly 0) takes the middle of the tied feature.
    Directions (k, 3) give points (k, 3). None for other shapes.
    """
    d = np.asarray(d, dtype=float)
    if isinstance(shape, coal.Box):
        out: FloatArray = np.sign(d) * (np.asarray(shape.halfSide, dtype=float) - inset)
        return out
    if isinstance(shape, coal.Cylinder):
        radial = np.hypot(d[..., 0], d[..., 1])
        scale = np.where(radial > 0.0, (float(shape.radius) - inset) / np.where(radial > 0.0, radial, 1.0), 0.0)
        axial = np.sign(d[..., 2]) * (float(shape.halfLength) - inset)
        return np.stack([d[..., 0] * scale, d[..., 1] * scale, axial], axis=-1)
    if isinstance(shape, coal.Capsule | coal.Sphere):
        half = float(shape.halfLength) if isinstance(shape, coal.Capsule) else 0.0
        end = np.zeros_like(d)
        end[..., 2] = np.sign(d[..., 2]) * half
        return end + float(shape.radius) * d / np.linalg.norm(d, axis=-1, keepdims=True)
    return None


def on_edge(core: Callable[[FloatArray], FloatArray | None], edge: FloatArray) -> FloatArray:
    r"""The point (3,) of the segment ``edge`` (2, 3) [m] closest to the core (``core`` maps a point to its closest).

    :math:`f(s) = |e(s) - \Pi_L(e(s))|` is convex along :math:`e(s) = a + s (b - a)`, with
    :math:`f'(s) = (e(s) - \Pi_L(e(s))) \cdot (b - a) / f(s)`: the root of :math:`f'` in :math:`[0, 1]` by
    regula falsi (Illinois), to the rounding of the coordinates, whatever point the rounds had reached along the
    edge.
    """
    a, b = edge
    axis = b - a
    if float(np.dot(axis, axis)) == 0.0:
        return np.asarray(a, dtype=float)

    def slope(s: float) -> float:
        p = a + s * axis
        on = core(p)
        return 0.0 if on is None else float(np.dot(p - on, axis))

    lo, hi = 0.0, 1.0
    f_lo, f_hi = slope(lo), slope(hi)
    if f_lo >= 0.0:
        return np.asarray(a, dtype=float)
    if f_hi <= 0.0:
        return np.asarray(b, dtype=float)
    side = 0
    for _ in range(EDGE_BISECTIONS):  # regula falsi, Illinois: f' is monotone (f convex), a root in (lo, hi)
        s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        f = slope(s)
        if f == 0.0 or hi - lo <= 1e-15:
            return a + s * axis
        if f < 0.0:
            lo, f_lo = s, f
            f_hi = 0.5 * f_hi if side == -1 else f_hi
            side = -1
        else:
            hi, f_hi = s, f
            f_lo = 0.5 * f_lo if side == 1 else f_lo
            side = 1
        if hi - lo <= 1e-15:
            break
    return a + (lo if -f_lo < f_hi else hi) * axis


def nearest_feature(
    shape: coal.CollisionGeometry,
    M: FloatArray,
    inset: float,
    core: Callable[[FloatArray], FloatArray | None],
    near: tuple[FloatArray, FloatArray, float],
) -> tuple[FloatArray, FloatArray] | None:
    r"""The object's point (3,) closest to the core over the searched facets, and the direction (3,), or None.

    ``M`` (4, 4) places the shape in the object frame, ``core`` is :math:`\Pi_L` there; ``near`` holds the searched
    facets' corners (k, 3, 3) [m] and outward unit normals (k, 3), and the gap :math:`d_r` [m] a feature must beat
    (the caller's pair). A convex core's distance to a triangle is reached in its interior or on an edge: in the
    interior it is the height :math:`h_f = (x_f - a_f) \cdot n_f` of the core's support point :math:`x_f` along
    :math:`-n_f` (:func:`support_point`) when its foot lies inside the triangle (direction :math:`h_f n_f`); on an
    edge it is that of the edge's point closest to the core (:func:`on_edge`; direction toward the core, the rounded
    link's normal there). The smallest of these is the exact distance of the core to those facets. It settles what
    the rounds leave where a link lies across a curved object (a fingertip along a faceted wall, whose lowest point
    over the rounds' facet stands over another one, where the rounds converge slowly along the fingertip). An edge
    is searched only when a lower bound of its distance (:func:`edge_bound`) is below the best so far.
    """
    triangles, normals, best = near
    R, t = M[:3, :3], M[:3, 3]
    found = None
    local = support_point(shape, -normals @ R, inset)  # row i: R^T (-n_i)
    if local is None:
        return None
    x = local @ R.T + t
    heights = np.einsum("ij,ij->i", x - triangles[:, 0], normals)
    feet = x - heights[:, None] * normals
    for i in np.flatnonzero((heights > 0.0) & (heights < best)):
        if heights[i] < best and _inside_triangle(triangles[i], feet[i]):
            best, found = float(heights[i]), (feet[i], heights[i] * normals[i])
    for a, b in unique_edges(triangles):
        if edge_bound(core, a, b) >= best:
            continue
        p = on_edge(core, np.array([a, b]))
        on = core(p)
        if on is None:
            continue
        gap = float(np.linalg.norm(on - p))
        if 0.0 < gap < best:
            best, found = gap, (p, on - p)
    return found


def edge_bound(core: Callable[[FloatArray], FloatArray | None], a: FloatArray, b: FloatArray) -> float:
    r"""A lower bound [m] of the core's distance to the segment ``a``-``b`` (3,) [m], from its two ends.

    :math:`f(s) = |e(s) - \Pi_L(e(s))|` is convex along :math:`e(s) = a + s (b - a)` (:func:`on_edge`), so it lies
    above its tangents at both ends, :math:`f_0 + g_0 s` and :math:`f_1 + g_1 (s - 1)`: their intersection's value
    when :math:`g_0 < 0 < g_1`, else the end where :math:`f` is least. 0 when an end lies inside the core.
    """
    axis = b - a
    values = []
    for p in (a, b):
        on = core(p)
        if on is None:
            return 0.0
        offset = p - on
        size = float(np.linalg.norm(offset))
        if size == 0.0:
            return 0.0
        values.append((size, float(offset @ axis) / size))
    (f0, g0), (f1, g1) = values
    if g0 >= 0.0:
        return f0
    if g1 <= 0.0:
        return f1
    s = min(max((f1 - g1 - f0) / (g0 - g1), 0.0), 1.0)
    return f0 + g0 * s


def _inside_triangle(tri: FloatArray, p: FloatArray) -> bool:
    """Whether ``p`` (3,) [m], in the triangle's plane, lies in the triangle ``tri`` (3, 3) (its edges included)."""
    a, b, c = tri
    n = np.cross(b - a, c - a)
    return bool(
        np.cross(b - a, p - a) @ n >= 0.0 and np.cross(c - b, p - b) @ n >= 0.0 and np.cross(a - c, p - c) @ n >= 0.0
    )


def unique_edges(triangles: FloatArray) -> FloatArray:
    """The distinct edges (e, 2, 3) [m] of triangles (F, 3, 3), each with its ends in lexicographic order."""
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    swap = _lexicographic_greater(edges[:, 0], edges[:, 1])
    edges[swap] = edges[swap][:, ::-1]
    return np.unique(edges.reshape(-1, 6), axis=0).reshape(-1, 2, 3)


def _lexicographic_greater(u: FloatArray, v: FloatArray) -> np.ndarray:
    """Mask (k,) of the rows of ``u`` (k, 3) lexicographically greater than those of ``v`` (k, 3)."""
    out = np.zeros(len(u), dtype=bool)
    decided = np.zeros(len(u), dtype=bool)
    for axis in range(3):
        out |= ~decided & (u[:, axis] > v[:, axis])
        decided |= u[:, axis] != v[:, axis]
    return out
