r"""Directions spread evenly over the unit sphere (approach directions, gravity directions)."""

from __future__ import annotations

import math

import numpy as np

from .validation import check_count

#: The golden angle [rad], the azimuth step of the Fibonacci sphere.
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def fibonacci_sphere(count: int, indices: np.ndarray | None = None) -> np.ndarray:
    r"""Unit vectors spread evenly over the sphere (a Fibonacci lattice of ``count`` points).

    Point :math:`i` has height :math:`z_i = 1 - (2i + 1)/n` and azimuth :math:`\phi_i = i\,\gamma` with the golden
    angle :math:`\gamma = \pi (3 - \sqrt 5)`: the heights split the sphere into bands of equal area (Archimedes)
    and the irrational azimuth step keeps neighbours about :math:`\sqrt{4\pi / n}` apart.

    Parameters
    ----------
    count
        Number of points :math:`n \ge 1` of the lattice.
    indices
        Which points :math:`i \in [0, n)` to return (default all, in order).

    Returns
    -------
    numpy.ndarray
        Unit vectors, shape (len(indices), 3).
    """
    n = check_count(count, "count")
    i = np.arange(n, dtype=float) if indices is None else np.asarray(indices, dtype=float)
    z = 1.0 - (2.0 * i + 1.0) / n
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = i * GOLDEN_ANGLE
    return np.column_stack((r * np.cos(phi), r * np.sin(phi), z))
