"""Polygons of coal's primitive shapes, camera directions and polygon helpers for the 3-D pictures."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..arrays import FloatArray
from .style import SEGMENTS


def shape_polygons(shape: Any) -> list[FloatArray]:
    """Surface polygons of a coal shape in its own frame (cylinders, capsules and cones along z).

    Boxes, spheres, ellipsoids, capsules, cylinders and cones are drawn; other shapes give no polygon.
    """
    import coal

    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * h
        quads = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
        return [corners[list(q)] for q in quads]
    if isinstance(shape, coal.Sphere):
        return sphere(shape.radius, np.zeros(3))
    if isinstance(shape, coal.Ellipsoid):
        return [p * np.asarray(shape.radii, dtype=float) for p in sphere(1.0, np.zeros(3))]
    if isinstance(shape, coal.Capsule):
        r, h = shape.radius, shape.halfLength
        ends = sphere(r, np.array([0.0, 0.0, h])) + sphere(r, np.array([0.0, 0.0, -h]))
        return revolution([r, r], [-h, h], caps=False) + ends
    if isinstance(shape, coal.Cylinder):
        return revolution([shape.radius, shape.radius], [-shape.halfLength, shape.halfLength], caps=True)
    if isinstance(shape, coal.Cone):
        return revolution([shape.radius, 0.0], [-shape.halfLength, shape.halfLength], caps=True)
    return []


def revolution(radii: Sequence[float], heights: Sequence[float], *, caps: bool) -> list[FloatArray]:
    """Side quads of a surface of revolution about z between two circles, and their disc caps if ``caps``."""
    theta = 2.0 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    ring = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(SEGMENTS)])
    lower = ring * radii[0] + [0.0, 0.0, heights[0]]
    upper = ring * radii[1] + [0.0, 0.0, heights[1]]
    nxt = np.roll(np.arange(SEGMENTS), -1)
    out = [np.array([lower[k], lower[nxt[k]], upper[nxt[k]], upper[k]]) for k in range(SEGMENTS)]
    if caps:
        out += [circle for circle, r in ((lower, radii[0]), (upper, radii[1])) if r > 0.0]
    return out


def sphere(radius: float, center: FloatArray) -> list[FloatArray]:
    """Quads of a latitude-longitude sphere of ``radius`` [m] about ``center``, shape (3,)."""
    theta = 2.0 * np.pi * np.arange(SEGMENTS + 1) / SEGMENTS
    phi = np.linspace(-np.pi / 2, np.pi / 2, SEGMENTS // 2 + 1)
    grid = radius * np.stack(
        [np.cos(phi)[:, None] * np.cos(theta), np.cos(phi)[:, None] * np.sin(theta), np.sin(phi)[:, None] + 0 * theta],
        axis=-1,
    )
    grid += center
    return [
        np.array([grid[i, j], grid[i, j + 1], grid[i + 1, j + 1], grid[i + 1, j]])
        for i in range(len(phi) - 1)
        for j in range(SEGMENTS)
    ]


def pad(polygons: Sequence[FloatArray]) -> np.ma.MaskedArray:
    """Polygons as one masked (N, K, 3) array: shorter ones padded with their last vertex, masked out.

    matplotlib 3.11 pads a ragged list with uninitialised memory and autoscales on it (overflow, NaN limits); the
    mask keeps the padding out of the depth sort.
    """
    size = max(len(p) for p in polygons)
    data = np.stack([np.vstack([p, np.repeat(p[-1:], size - len(p), axis=0)]) for p in polygons])
    mask = np.arange(size)[None, :, None] >= np.array([len(p) for p in polygons])[:, None, None]
    return np.ma.MaskedArray(data, mask=np.broadcast_to(mask, data.shape))


def polygon_normal(polygon: FloatArray) -> FloatArray:
    """Unit normal of a planar polygon (Newell's method), shape (3,)."""
    n = np.cross(polygon, np.roll(polygon, -1, axis=0)).sum(axis=0)
    length = float(np.linalg.norm(n))
    return n / length if length > 0.0 else n


def faces(inward: FloatArray, camera: FloatArray) -> bool:
    """Whether a surface with this inward normal faces the camera (seen from outside)."""
    return float(np.dot(inward, camera)) < 0.0


def direction(elev: float, azim: float) -> FloatArray:
    """Unit vector from the scene toward a camera at ``(elev, azim)`` [deg]."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
