r"""Distance fields of coal's convex primitives, and the lower bounds they give on a triangle's distance.

A convex shape :math:`S` (a box, cylinder, capsule or sphere, in its own frame) has the distance field
:math:`f(x) = \min_{y \in S} |x - y|` [m]: convex, 1-Lipschitz, and where :math:`f(x) > 0` differentiable with the
unit gradient :math:`g(x) = (x - \pi_S(x)) / f(x)`, :math:`\pi_S` the nearest point of :math:`S`. Lying above its
tangent planes, :math:`f(y) \ge f(v) + g(v) \cdot (y - v)`, and an affine function's minimum over a triangle
:math:`T` being at a corner, for any point :math:`v` of :math:`T` (its centroid)

.. math::

    d(T, S) = \min_{y \in T} f(y) \ge f(v) + \min_{w} g(v) \cdot (w - v)

over the corners :math:`w` of :math:`T` (:func:`plane_bounds`): within second order of the distance for a small
triangle (exact for a facet parallel to a box face above it), where the triangle's bounding sphere gives only
:math:`f(v) - \rho`. Where :math:`f(v) = 0` the bound is 0 with :math:`g = 0` (:math:`f \ge 0`); a triangle that
meets :math:`S` has a bound of at most 0. A set of triangles inside a sphere :math:`(c, r)` is at least
:math:`f(c) - r` and, holding a point within :math:`r` of :math:`c`, at most :math:`f(c) + r` away. :data:`FIELDS`
registers a field per coal shape type.
"""

from __future__ import annotations

from typing import Protocol

import coal
import numpy as np

from ..arrays import FloatArray

__all__ = ["FIELDS", "Field", "field_of", "gradients", "plane_bounds"]


class Field(Protocol):
    """The distance field of a convex shape, for points [m] in the shape's frame, shape (n, 3)."""

    def distance(self, p: FloatArray) -> FloatArray:
        """:math:`f(p)` [m], shape (n,): 0 inside the shape."""

    def offset(self, p: FloatArray) -> FloatArray:
        r""":math:`p - \pi_S(p)` [m], shape (n, 3), of length :math:`f(p)`."""


class _Box:
    r"""A box of half sides :math:`h`: :math:`p - \pi_S(p) = \mathrm{sign}(p) \max(|p| - h, 0)`."""

    def __init__(self, shape: coal.Box) -> None:
        self.half = np.asarray(shape.halfSide, dtype=float)

    def distance(self, p: FloatArray) -> FloatArray:
        excess = np.maximum(np.abs(p) - self.half, 0.0)
        out: FloatArray = np.sqrt(np.einsum("ij,ij->i", excess, excess))
        return out

    def offset(self, p: FloatArray) -> FloatArray:
        out: FloatArray = np.sign(p) * np.maximum(np.abs(p) - self.half, 0.0)
        return out


class _Cylinder:
    r"""A cylinder of radius :math:`r` and half length :math:`h` along z: its radial and axial excesses."""

    def __init__(self, shape: coal.Cylinder) -> None:
        self.radius, self.half = float(shape.radius), float(shape.halfLength)

    def distance(self, p: FloatArray) -> FloatArray:
        radial = np.maximum(np.hypot(p[:, 0], p[:, 1]) - self.radius, 0.0)
        out: FloatArray = np.hypot(radial, np.maximum(np.abs(p[:, 2]) - self.half, 0.0))
        return out

    def offset(self, p: FloatArray) -> FloatArray:
        rho = np.hypot(p[:, 0], p[:, 1])
        share = np.maximum(rho - self.radius, 0.0) / np.where(rho > 0.0, rho, 1.0)  # radial excess per unit of rho
        axial = np.sign(p[:, 2]) * np.maximum(np.abs(p[:, 2]) - self.half, 0.0)
        return np.column_stack([p[:, 0] * share, p[:, 1] * share, axial])


class _Capsule:
    r"""A capsule of radius :math:`r` around the z segment :math:`[-h, h]`: :math:`|p - s(p)| - r`."""

    def __init__(self, shape: coal.Capsule | coal.Sphere) -> None:
        self.radius = float(shape.radius)
        self.half = float(shape.halfLength) if isinstance(shape, coal.Capsule) else 0.0

    def _axis(self, p: FloatArray) -> FloatArray:
        """From the nearest point of the segment, shape (n, 3)."""
        axis = np.array(p, dtype=float)
        axis[:, 2] -= np.clip(p[:, 2], -self.half, self.half)
        return axis

    def distance(self, p: FloatArray) -> FloatArray:
        axis = self._axis(p)
        out: FloatArray = np.maximum(np.sqrt(np.einsum("ij,ij->i", axis, axis)) - self.radius, 0.0)
        return out

    def offset(self, p: FloatArray) -> FloatArray:
        axis = self._axis(p)
        size = np.sqrt(np.einsum("ij,ij->i", axis, axis))
        out: FloatArray = axis * (np.maximum(size - self.radius, 0.0) / np.where(size > 0.0, size, 1.0))[:, None]
        return out


#: The distance field of each coal shape type, built from the shape (a sphere is a capsule of half length 0).
FIELDS: dict[type, type] = {coal.Box: _Box, coal.Cylinder: _Cylinder, coal.Capsule: _Capsule, coal.Sphere: _Capsule}


def field_of(shape: coal.CollisionGeometry) -> Field | None:
    """The distance field of ``shape`` in its own frame, or None for a type without one (a mesh, a cone, ...)."""
    build = FIELDS.get(type(shape))
    return None if build is None else build(shape)


def gradients(field: Field, p: FloatArray, f: FloatArray) -> FloatArray:
    """Unit gradients (n, 3) of ``field`` at points ``p`` (n, 3) of distances ``f`` (n,) [m]; zero rows where 0."""
    out: FloatArray = field.offset(p) / np.where(f > 0.0, f, 1.0)[:, None]
    out[f <= 0.0] = 0.0
    return out


def plane_bounds(f: FloatArray, g: FloatArray, offsets: FloatArray) -> FloatArray:
    r"""Lower bounds [m] (n,) of triangles' distances to a shape from its field at one point of each (module docstring).

    Parameters
    ----------
    f
        The field at a point :math:`v` of each triangle (its centroid) [m], shape (n,).
    g
        The unit gradients there, in the frame of ``offsets``, shape (n, 3) (zero rows where ``f`` is 0).
    offsets
        The corners less :math:`v` [m], shape (n, 3, 3).

    Returns
    -------
    numpy.ndarray
        :math:`f(v) + \min_w g(v) \cdot (w - v)` over the corners :math:`w`: at most the triangle's distance, and
        at most 0 for a triangle that meets the shape.
    """
    out: FloatArray = f + np.einsum("njk,nk->nj", offsets, g).min(axis=1)
    return out
