r"""Contact patches: the corners or ends of the region where a link touches the object.

A link lying along a line or flat over a face touches over a region, not at a point. Its touching region is the
part of its collision geometry within the contact tolerance :math:`\tau` of the object, measured from the plane
through the object's closest point :math:`p_0` with unit normal :math:`n` (from the object toward the link), and
from the link's own closest gap :math:`d_{\min}`: geometry :math:`g` of the link, at gap :math:`d_g`, keeps

.. math::

    R_g = \{x \in \partial g : (x - p_0) \cdot n \le s_g + \tau / 2 - (d_g - d_{\min})\},
    \qquad s_g = \min_{x \in g} (x - p_0) \cdot n ,

the slab of width :math:`\tau / 2 - (d_g - d_{\min})` [m] above its lowest point (so the region does not depend on
where in :math:`(0, \tau]` the bisection of the closing left the gap), and the object keeps its surface within
:math:`\tau / 2` below the plane: every point of the patch is within :math:`d_{\min} + \tau` of both. Each shape is
a convex polytope (boxes exactly, cylinders and capsules as 48-sided prisms, meshes by their vertices), so
:math:`R_g` is spanned by the vertices inside the slab and the crossings of its edges with the slab's upper plane,
exactly. The patch of the link is the 2-D convex hull of :math:`\bigcup_g R_g` in the tangent plane :math:`(t_1,
t_2) \perp n`, clipped by the hull of the object's surface within :math:`\tau / 2` below that plane
(:func:`convex_intersection`: a link reaching beyond an edge touches only over the object), reduced to at most four
points (:func:`extreme_points`: a segment gives its two ends, a polygon its corners); each point is then moved onto
the object's surface (its closest point) and takes the inward normal of the facet there (blended with the link's
closest point's by the fraction :math:`\phi` its offsets have of their full size, :func:`extreme_points`, so that a
patch shrinking onto that point takes its normal too). Spheres touch at a point.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

from ..arrays import FloatArray

__all__ = [
    "PRISM_SIDES",
    "FULL_PATCH",
    "SEGMENT_ASPECT",
    "SINGLE_POINT",
    "ShapeOutline",
    "diameter",
    "extreme_points",
    "shape_outline",
    "slab_region",
]

#: Sides of the prism that stands for a cylinder or a capsule: its flat sides are
#: :math:`2 r \sin(\pi / 48)`, 1.2 mm for the Barrett fingertip's 9.5 mm radius, wide.
PRISM_SIDES = 48

#: A touching region shorter than this [m] in the tangent plane is one point (the link's closest point); from there
#: to :data:`FULL_PATCH` its corners grow linearly from its centre to their place, so that Q does not jump when a
#: tilted link comes to lie flat. A curved link on a curved object touches within the tolerance over a few mm (two
#: crossed 9.5 mm and 35 mm radii: about 2 x 3 mm at 0.05 mm), which this keeps one point or nearly.
SINGLE_POINT = 2e-3

#: Length [m] from which a touching region is represented by its full corners or ends.
FULL_PATCH = 6e-3

#: A touching region narrower than this fraction of its length is a segment (its two ends); from there to twice
#: the fraction its corners part linearly from the centre line, so that a line does not jump into a face. A
#: cylinder lying on a face touches within :math:`\tau / 2` over a strip :math:`2 \sqrt{r \tau}` wide (1.9 mm
#: for the Barrett fingertip's 9.5 mm radius at 0.1 mm, a twelfth of its 23 mm length): a line, not a face.
SEGMENT_ASPECT = 0.2


@dataclass(frozen=True)
class ShapeOutline:
    """A collision shape as a convex polytope in its geometry frame.

    Attributes
    ----------
    vertices
        Corners [m], shape (m, 3).
    edges
        Index pairs of the edges, shape (e, 2) (empty for a mesh: its vertices only).
    """

    vertices: FloatArray
    edges: np.ndarray


def shape_outline(shape: coal.CollisionGeometry) -> ShapeOutline | None:
    """The polytope of a coal shape (box, cylinder, capsule, convex or BVH mesh), or None (a sphere, or unknown)."""
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(signs[i] != signs[j]) == 1]
        return ShapeOutline(signs * h, np.array(pairs))
    if isinstance(shape, coal.Cylinder | coal.Capsule):  # a capsule's rounded caps are left out
        r, half, n = float(shape.radius), float(shape.halfLength), PRISM_SIDES
        angle = 2.0 * np.pi * np.arange(n) / n
        ring = np.column_stack([r * np.cos(angle), r * np.sin(angle)])
        vertices = np.vstack([np.column_stack([ring, np.full(n, -half)]), np.column_stack([ring, np.full(n, half)])])
        i = np.arange(n)
        edges = np.vstack([np.column_stack([i, (i + 1) % n]), np.column_stack([n + i, n + (i + 1) % n])])
        return ShapeOutline(vertices, np.vstack([edges, np.column_stack([i, n + i])]))
    if isinstance(shape, coal.ConvexBase):
        return ShapeOutline(np.array([shape.point(i) for i in range(shape.num_points)], dtype=float), _NO_EDGES)
    if isinstance(shape, coal.BVHModelBase):
        return ShapeOutline(np.asarray(shape.vertices(), dtype=float).reshape(-1, 3), _NO_EDGES)
    return None


_NO_EDGES = np.zeros((0, 2), dtype=int)


def slab_region(vertices: FloatArray, edges: np.ndarray, normal: FloatArray, width: float) -> FloatArray:
    r"""Corners of a polytope's part within ``width`` [m] of its lowest point along ``normal``, shape (p, 3).

    With heights :math:`s_i = v_i \cdot n`, the level is :math:`c = \min_i s_i + w`: the vertices with
    :math:`s_i \le c` and, on every edge :math:`(i, j)` with :math:`s_i < c < s_j`, the crossing
    :math:`v_i + \frac{c - s_i}{s_j - s_i} (v_j - v_i)`.

    Parameters
    ----------
    vertices
        Polytope corners [m], shape (m, 3), in the frame of ``normal``.
    edges
        Edges as index pairs, shape (e, 2).
    normal
        Unit direction of increasing height, shape (3,).
    width
        Slab width :math:`w \ge 0` [m].
    """
    s = vertices @ normal
    level = float(s.min()) + width
    inside = vertices[s <= level]
    if len(edges) == 0:
        return inside
    a, b = s[edges[:, 0]], s[edges[:, 1]]
    i, j = edges[(a - level) * (b - level) < 0.0].T
    t = ((level - s[i]) / (s[j] - s[i]))[:, None]
    return np.concatenate([inside, vertices[i] + t * (vertices[j] - vertices[i])])


def extreme_points(
    region: FloatArray, t1: FloatArray, t2: FloatArray, centre: FloatArray | None = None
) -> tuple[FloatArray, float]:
    r"""At most four points standing for a touching region (P, 3) [m] seen in the tangent plane :math:`(t_1, t_2)`.

    In the plane, the hull of the region has axes :math:`u, v` from its own edges: :math:`u` makes the angle
    :math:`\theta_0 = \tfrac14 \arg \sum_e |e| e^{4 i \varphi_e}` with :math:`t_1`, over the hull's edges
    :math:`e` of direction :math:`\varphi_e` (every edge of a rectangle gives the same :math:`4 \varphi_e`, so a
    square's axes are its sides' directions: a rule that turns with the region, and moves continuously with it,
    where the principal axes of a square's covariance are undetermined). The extents along :math:`u` and
    :math:`v` are the length :math:`L` (the larger) and the width :math:`W`; :math:`c` is the centre of that box.
    Its corners are the hull vertices extreme along :math:`\pm u / L_u \pm v / L_v` (four for a rectangle,
    three for a triangle), with their offsets along the narrower axis scaled by :math:`\psi = \mathrm{clip}(W /
    (a L) - 1, 0, 1)`, :math:`a` = :data:`SEGMENT_ASPECT`: a strip narrower than :math:`a L` gives its two ends
    on the centre line. All offsets from ``centre`` :math:`p_0` (the link's closest point; :math:`c` by default)
    are then scaled by :math:`\phi = \mathrm{clip}((L - L_0) / (L_1 - L_0), 0, 1)`, :math:`L_0` =
    :data:`SINGLE_POINT`, :math:`L_1` = :data:`FULL_PATCH`, so that the corners shrink continuously onto the one
    point a smaller region is. Returns the points, shape (k, 3) (``centre`` alone, or the region's first hull
    vertex, for :math:`\phi = 0`), in the plane of the region's mean height, and :math:`\phi`.
    """
    basis = np.column_stack([t1, t2])
    flat = region @ basis
    hull = _hull(flat)
    h = flat[hull]
    u = _edge_axis(h)
    v = np.array([-u[1], u[0]])
    pu, pv = h @ u, h @ v
    lo_u, hi_u, lo_v, hi_v = float(pu.min()), float(pu.max()), float(pv.min()), float(pv.max())
    length_u, length_v = hi_u - lo_u, hi_v - lo_v
    length, width = max(length_u, length_v), min(length_u, length_v)
    phi = _unit_clip((length - SINGLE_POINT) / (FULL_PATCH - SINGLE_POINT))
    height = region[hull].mean(axis=0) - basis @ h.mean(axis=0)
    if phi == 0.0:
        return (region[hull[:1]] if centre is None else np.asarray(centre, dtype=float)[None, :]), 0.0
    cu, cv = 0.5 * (lo_u + hi_u), 0.5 * (lo_v + hi_v)
    psi = _unit_clip(width / (SEGMENT_ASPECT * length) - 1.0)
    if psi == 0.0:
        corners = np.array([[lo_u, cv], [hi_u, cv]]) if length_u >= length_v else np.array([[cu, lo_v], [cu, hi_v]])
    else:
        scores = np.column_stack([(pu - cu) / length_u, (pv - cv) / length_v])
        picks = [int(np.argmax(scores @ np.array(d))) for d in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
        chosen = list(dict.fromkeys(picks))
        shrink = np.array([1.0, psi]) if length_u >= length_v else np.array([psi, 1.0])
        corners = np.array([cu, cv]) + shrink * (np.column_stack([pu[chosen], pv[chosen]]) - np.array([cu, cv]))
    middle = (
        np.array([cu, cv]) if centre is None else (np.asarray(centre, dtype=float) @ basis) @ np.column_stack([u, v])
    )
    corners = middle + phi * (corners - middle)
    plane = corners @ np.vstack([u, v])  # back to (t1, t2) coordinates
    return height + plane @ basis.T, phi


def _edge_axis(h: FloatArray) -> FloatArray:
    r"""The unit axis (2,) of a convex polygon (h, 2) from its edges' fourth harmonic (:func:`extreme_points`).

    For one or two vertices, the direction of their segment (:math:`t_1` for a point). A polygon whose edges
    cancel (a regular polygon of more than four sides) falls back to the principal axis of its vertices'
    covariance.
    """
    if len(h) < 2:
        return np.array([1.0, 0.0])
    edges = np.roll(h, -1, axis=0) - h if len(h) > 2 else (h[1] - h[0])[None, :]
    z = edges[:, 0] + 1j * edges[:, 1]
    size = np.abs(z)
    keep = size > 0.0
    if not keep.any():
        return np.array([1.0, 0.0])
    harmonic = complex(np.sum(z[keep] ** 4 / size[keep] ** 3))
    if abs(harmonic) <= 1e-3 * float(np.sum(size)) and len(h) > 2:
        _, vectors = np.linalg.eigh(_covariance(h - h.mean(axis=0)))
        return np.asarray(vectors[:, 1], dtype=float)
    angle = 0.25 * np.angle(harmonic)
    return np.array([np.cos(angle), np.sin(angle)])


def _covariance(centred: FloatArray) -> FloatArray:
    r"""The sample covariance (2, 2) of points (N, 2), :math:`N > 1`: ``np.cov(centred.T)`` bit for bit.

    The same operations on arrays of the same layout (a second centring, :math:`X X^T`, times
    :math:`1 / (N - 1)`) without ``np.cov``'s argument handling, which costs more than the product itself.
    ``centred`` is overwritten.
    """
    X = centred.T
    X -= X.mean(axis=1)[:, None]
    C = np.dot(X, X.T.conj())  # a copy as the second factor, as np.cov has it (the same buffer would take syrk)
    C *= 1.0 / (len(centred) - 1)
    return C


def _unit_clip(x: float) -> float:
    """``x`` clipped to [0, 1] (NaN stays NaN), as ``float(np.clip(x, 0.0, 1.0))`` without its cost per call."""
    return min(max(x, 0.0), 1.0)


def diameter(points: FloatArray) -> float:
    r"""The largest distance [m] between two of points (P, 2), :math:`\max_{i, j} |x_i - x_j|` (0 for one or none)."""
    if len(points) < 2:
        return 0.0
    gaps = points[:, None, :] - points[None, :, :]
    return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", gaps, gaps))))


def convex_intersection(subject: FloatArray, clip: FloatArray) -> FloatArray:
    """The intersection of two convex polygons (counter-clockwise vertices (m, 2), (k, 2)) [m], shape (p, 2).

    Sutherland-Hodgman: ``subject`` clipped by each edge of ``clip`` in turn; empty (0, 2) when they do not
    meet. A ``clip`` of one or two points (a degenerate hull) leaves ``subject`` as it is. The polygons have a
    few to a few dozen vertices, so the clipping runs over Python floats (the same IEEE arithmetic as numpy's,
    without its cost per call).
    """
    out = np.asarray(subject, dtype=float)
    if len(clip) < 3:
        return out
    polygon: list[list[float]] = out.tolist()
    corners: list[list[float]] = np.asarray(clip, dtype=float).tolist()
    clipped = False
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        if not polygon:
            break
        ex, ey = bx - ax, by - ay
        side = [ex * (y - ay) - ey * (x - ax) for x, y in polygon]  # >= 0: on the inner (left) side
        if all(s >= 0.0 for s in side):
            continue
        clipped, kept = True, []
        for p, s, q, s_next in zip(polygon, side, polygon[1:] + polygon[:1], side[1:] + side[:1], strict=True):
            if s >= 0.0:
                kept.append(p)
            if s * s_next < 0.0:  # p's edge crosses the line
                t = s / (s - s_next)
                kept.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
        polygon = kept
    return np.array(polygon, dtype=float).reshape(-1, 2) if clipped else out


def hull(points: FloatArray) -> FloatArray:
    """The 2-D convex hull of points (P, 2), its vertices counter-clockwise, shape (h, 2)."""
    return np.asarray(points)[_hull(np.asarray(points))]


#: Points of a hull closer than this [m] are one point (:func:`_distinct`).
DUPLICATE = 1e-12


def _distinct(points: FloatArray) -> np.ndarray:
    """Mask (P,) of the points (P, 2) farther than :data:`DUPLICATE` [m] from every earlier one.

    Two copies of a corner a rounding apart (a box's face reached from two of its edges) would otherwise sort apart
    in the monotone chain, on either side of another corner, and the turn back to the copy would pop that corner.
    """
    gaps = points[:, None, :] - points[None, :, :]
    close = np.einsum("ijk,ijk->ij", gaps, gaps) <= DUPLICATE * DUPLICATE
    return ~np.tril(close, -1).any(axis=1)


def _hull(points: FloatArray) -> np.ndarray:
    """Indices of the 2-D convex hull's vertices of points (P, 2), counter-clockwise, each corner a strict left turn.

    Andrew's monotone chain; for more than a dozen points that span an area it runs over Qhull's vertices.
    Qhull is not joggled (a joggled hull's vertices are those of moved points), and its order is not used: on the
    points as given, near-duplicate or near-collinear vertices (a mesh face's points a rounding apart across a
    tilted plane) can turn clockwise by 1e-18 m, and :func:`convex_intersection` would take that sliver of an edge
    as a whole line and clip everything off; the chain drops them.
    """
    candidates = np.arange(len(points))
    if len(points) > 12:
        from scipy.spatial import ConvexHull, QhullError  # imported on first use: scipy.spatial takes most of a second

        try:
            candidates = np.asarray(ConvexHull(points).vertices, dtype=int)
        except QhullError:  # the points span no area: the chain below gives the ends of their line
            pass
    keep = _distinct(points[candidates])
    candidates = candidates[keep]
    chosen = points[candidates]
    order = np.lexsort((chosen[:, 1], chosen[:, 0]))
    if len(order) < 3:
        return candidates[order]
    xy: list[list[float]] = chosen.tolist()  # Python floats: the same arithmetic, without numpy's cost per element

    def chain(indices: list[int]) -> list[int]:
        out: list[int] = []
        for k in indices:
            bx, by = xy[k]
            while len(out) >= 2:
                (ox, oy), (ax, ay) = xy[out[-2]], xy[out[-1]]
                if (ax - ox) * (by - oy) - (ay - oy) * (bx - ox) > 1e-15:
                    break
                out.pop()
            out.append(k)
        return out

    indices = order.tolist()
    lower, upper = chain(indices), chain(indices[::-1])
    return np.asarray(candidates[lower[:-1] + upper[:-1]], dtype=int)
