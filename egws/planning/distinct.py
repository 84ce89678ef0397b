r"""Distinct grasps: palm poses that differ by more than a distance or an angle from every one kept before them.

Two palm poses :math:`T_a = (R_a, p_a)` and :math:`T_b = (R_b, p_b)` are near-duplicates when both

.. math::

    \|p_a - p_b\| \le \delta \quad\text{and}\quad
    \theta_{ab} = \arccos\frac{\operatorname{tr}(R_a^T R_b) - 1}{2} \le \alpha,

with :math:`\delta` = :data:`MIN_DISTANCE` [m] and :math:`\alpha` = :data:`MIN_ANGLE` [rad] by default: a grasp counts
as distinct when it is more than 5 mm **or** more than 10 degrees from every grasp counted before it. The preshape
is not compared (two preshapes at one palm pose count once), so local exploitation around a grasp cannot inflate a
count with copies of it.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import InvalidInput

__all__ = ["MIN_ANGLE", "MIN_DISTANCE", "distinct_rows"]

#: Palm positions closer than this [m] (and orientations closer than :data:`MIN_ANGLE`) are the same grasp.
MIN_DISTANCE = 0.005

#: Palm orientations closer than this [rad] (and positions closer than :data:`MIN_DISTANCE`) are the same grasp.
MIN_ANGLE = math.radians(10.0)


def distinct_rows(
    poses: np.ndarray, order: np.ndarray | None = None, distance: float = MIN_DISTANCE, angle: float = MIN_ANGLE
) -> np.ndarray:
    r"""The indices of a greedy distinct subset of palm poses, in the order they were kept.

    Poses are visited in ``order`` (default: as given; pass the rows sorted by quality to keep the best of each
    cluster); one is kept when it is no near-duplicate (module docstring) of any pose kept before it.

    Parameters
    ----------
    poses
        Palm poses, shape (N, 4, 4) or (N, 16) (a table's ``pose`` column).
    order
        Indices (M,) into ``poses`` to visit, or None for all in turn.
    distance
        :math:`\delta` [m], >= 0.
    angle
        :math:`\alpha` [rad], in [0, pi].

    Returns
    -------
    numpy.ndarray
        Indices into ``poses`` (int), a subset of ``order``.

    Raises
    ------
    InvalidInput
        Poses of another shape, or a negative distance or angle.
    """
    T = np.asarray(poses, dtype=float)
    if T.ndim == 2 and T.shape[1:] == (16,):
        T = T.reshape(-1, 4, 4)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InvalidInput(f"poses must have shape (N, 4, 4) or (N, 16), got {np.shape(poses)}")
    if not (distance >= 0.0 and 0.0 <= angle <= math.pi):
        raise InvalidInput(f"distance must be >= 0 [m] and angle in [0, pi] [rad], got {distance!r}, {angle!r}")
    visit = np.arange(len(T)) if order is None else np.asarray(order, dtype=int).reshape(-1)
    cos_limit = math.cos(angle)
    kept: list[int] = []
    positions = np.empty((len(visit), 3))
    rotations = np.empty((len(visit), 3, 3))
    for i in visit.tolist():
        R, p = T[i, :3, :3], T[i, :3, 3]
        n = len(kept)
        if n:
            near = np.linalg.norm(positions[:n] - p, axis=1) <= distance
            # cos(theta) = (tr(R_a^T R_b) - 1) / 2, tr(R_a^T R_b) the sum of the elementwise product
            cos_theta = (np.einsum("kij,ij->k", rotations[:n], R) - 1.0) / 2.0
            if np.any(near & (cos_theta >= cos_limit)):
                continue
        positions[n], rotations[n] = p, R
        kept.append(i)
    return np.array(kept, dtype=int)
