r"""Palm poses: homogeneous-transform checks, the approach-direction frame and the standoff pose.

A palm pose :math:`T_{OP} \in SE(3)` places the hand's palm frame in the object frame (the world frame of a
closing); its translation is in [m].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..arrays import FloatArray, frozen
from ..contacts import tangent_basis
from ..exceptions import InvalidInput
from ..mesh import MeshLike, load_object
from ..validation import as_vector, finite_scalar, unit_vector

__all__ = ["DEFAULT_STANDOFF", "POSE_ORTHONORMAL", "check_pose", "format_pose", "hand_pose", "standoff_pose"]

#: Default gap [m] between the palm surface and the object's supporting plane in :func:`standoff_pose`; it
#: clears the Barrett knuckles, whose housings rise about 0.012 m in front of the palm surface.
DEFAULT_STANDOFF = 0.015


#: Largest :math:`\max |R^T R - I|` of a pose's rotation block that :func:`check_pose` accepts (and projects onto
#: the nearest rotation). A rotation rounded to 6 significant digits is off by at most about
#: :math:`2\sqrt{3} \cdot 5 \cdot 10^{-7} \approx 1.7 \cdot 10^{-6}`; 4 digits are off by up to 1.7e-4 and refused.
POSE_ORTHONORMAL = 1e-5

#: Below this :math:`\max |R^T R - I|` a rotation is orthonormal to rounding and kept exactly as given.
_ROUNDING = 1e-12

#: The last row of a homogeneous transform.
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def check_pose(pose: FloatArray | Sequence[Sequence[float]], name: str = "pose") -> FloatArray:
    r"""Validate a homogeneous transform and return it as a read-only (4, 4) float array.

    The matrix must be :math:`T = \begin{bmatrix} R & p \\ 0 & 1 \end{bmatrix}` with :math:`\det R > 0` and
    :math:`\epsilon = \max |R^T R - I| \le` :data:`POSE_ORTHONORMAL`; :math:`p` is in [m]. A rotation orthonormal to
    rounding (:math:`\epsilon \le 10^{-12}`: every pose egws makes or prints, :func:`format_pose`) is kept
    exactly; a rounded one (printed to 6 digits) is replaced by the nearest rotation, :math:`U V^T` of the
    singular value decomposition :math:`R = U \Sigma V^T`, which moves each entry by about :math:`\epsilon`.

    Parameters
    ----------
    pose
        The matrix, shape (4, 4).
    name
        Name used in error messages.

    Returns
    -------
    numpy.ndarray
        Read-only copy, shape (4, 4).

    Raises
    ------
    InvalidInput
        Wrong shape, a NaN or infinite entry, a last row other than [0, 0, 0, 1], a rotation block that is not
        orthonormal, or one with determinant -1 (a reflection).
    """
    try:
        T = np.array(pose, dtype=float)
    except (TypeError, ValueError) as exn:
        raise InvalidInput(f"{name} must be a (4, 4) homogeneous matrix, got {pose!r}") from exn
    if T.shape != (4, 4):
        raise InvalidInput(f"{name} must be a (4, 4) homogeneous matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        bad = [tuple(int(i) for i in ij) for ij in np.argwhere(~np.isfinite(T))]
        raise InvalidInput(f"{name} must be finite, got NaN or inf at (row, column) {bad}")
    if float(np.max(np.abs(T[3] - _LAST_ROW))) > 1e-12:
        raise InvalidInput(f"{name}: the last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    error = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if error > POSE_ORTHONORMAL:
        raise InvalidInput(
            f"{name}: the rotation block is not orthonormal (max |R^T R - I| = {error:.3g} > {POSE_ORTHONORMAL:g}); "
            "give it to at least 6 significant digits (egws prints poses in full)"
        )
    det = float(np.linalg.det(R))
    if det < 0.0:
        raise InvalidInput(f"{name}: the rotation block has determinant {det:.6g}; a rotation needs +1 (reflection)")
    if error > _ROUNDING:
        U, _, Vt = np.linalg.svd(R)
        T[:3, :3] = U @ Vt
    return frozen(T)


def format_pose(pose: FloatArray) -> str:
    """A pose (4, 4) as the 16 comma-separated numbers, row by row, that ``--pose`` reads back exactly.

    Each number is Python's shortest repr that round-trips its float (``repr(float)``): parsing the text gives
    the same matrix bit for bit, so the same closing and the same Q.
    """
    return ",".join(repr(float(x)) for x in np.ravel(pose))


def hand_pose(
    position: FloatArray | Sequence[float], approach: FloatArray | Sequence[float], roll: float = 0.0
) -> FloatArray:
    r"""Pose of the hand's palm frame in the object frame, from a position, an approach direction and a roll.

    The palm frame's z axis is the unit approach direction :math:`a`: the direction in which the hand moves
    toward the object, out of the palm (a hand above the object that moves down has :math:`a = (0, 0, -1)`).
    At zero roll the x axis is :math:`t_1`, the projection onto the plane normal to :math:`a` of the coordinate
    axis least aligned with :math:`a` (x on ties; :func:`egws.contacts.tangent_basis`), and
    :math:`t_2 = a \times t_1`. The roll :math:`\rho` turns the frame about :math:`a`:

    .. math::

        x = \cos\rho\, t_1 + \sin\rho\, t_2, \qquad y = a \times x, \qquad z = a,
        \qquad T = \begin{bmatrix} x & y & z & p \\ 0 & 0 & 0 & 1 \end{bmatrix}.

    Examples: :math:`a = (0, 0, -1)` gives :math:`x = (1, 0, 0)`, :math:`y = (0, -1, 0)` at zero roll;
    :math:`a = (-1, 0, 0)` gives :math:`x = (0, 1, 0)`, :math:`y = (0, 0, -1)`.

    Parameters
    ----------
    position
        Origin :math:`p` of the palm frame [m], shape (3,).
    approach
        Approach direction, shape (3,), any non-zero length (normalised).
    roll
        Rotation :math:`\rho` about the approach direction [rad].

    Returns
    -------
    numpy.ndarray
        Homogeneous transform object <- palm, shape (4, 4), read-only.

    Raises
    ------
    InvalidInput
        Wrong shape or non-finite values, a zero approach vector or a non-finite roll.
    """
    p = as_vector(position, "position", error=InvalidInput)
    a = unit_vector(approach, "approach", error=InvalidInput)
    rho = finite_scalar(roll, "roll", unit="rad")
    t1, t2 = tangent_basis(a)
    x = math.cos(rho) * t1 + math.sin(rho) * t2
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(a, x), a, p
    return frozen(T)


def standoff_pose(
    obj: MeshLike,
    approach: FloatArray | Sequence[float],
    roll: float = 0.0,
    standoff: float = DEFAULT_STANDOFF,
) -> FloatArray:
    r"""Palm pose on the line through the centre of mass, with the palm surface ``standoff`` off the object.

    With :math:`c` the centre of mass, :math:`a` the unit approach and :math:`v_i` the vertices, the support
    :math:`h = \max_i (v_i - c) \cdot (-a)` is the distance from :math:`c` to the object's supporting plane
    facing the hand, and the palm origin is

    .. math:: p = c - (h + s)\, a,

    so the palm plane (normal :math:`a` through :math:`p`) lies :math:`s` = ``standoff`` in front of that
    plane. Only the palm plane is considered: hand parts in front of it (the Barrett knuckles rise about
    0.012 m, the Allegro fingers lie along its palm frame's z axis) need a larger ``standoff``, or
    :meth:`~egws.closing.ClosingScene.approach_pose`, which slides the actual collision geometry up to the object.

    Parameters
    ----------
    obj
        The object (a path, a trimesh or an :class:`~egws.mesh.ObjectModel`).
    approach
        Approach direction in the object frame, shape (3,): ``(0, 0, -1)`` puts the hand above the object.
    roll
        Roll about the approach direction [rad], as in :func:`hand_pose`.
    standoff
        Gap :math:`s` [m] between the palm plane and the object's supporting plane; may be negative.

    Returns
    -------
    numpy.ndarray
        Palm pose in the object frame, shape (4, 4).

    Raises
    ------
    InvalidInput
        Bad approach, roll or standoff (see :func:`hand_pose`); InvalidMesh for a bad mesh.
    """
    model = load_object(obj)
    a = unit_vector(approach, "approach", error=InvalidInput)
    s = finite_scalar(standoff, "standoff", unit="m")
    c = np.asarray(model.center_of_mass)
    h = float(np.max((np.asarray(model.vertices) - c) @ -a))
    return hand_pose(c - (h + s) * a, a, roll)


def shifted(pose: FloatArray, offset: FloatArray | Sequence[float] | None) -> FloatArray:
    r"""The pose translated by ``offset`` [m] in the object frame, :math:`p \leftarrow p + \delta` (read-only)."""
    if offset is None:
        return pose
    T = np.array(pose, dtype=float)
    T[:3, 3] += as_vector(offset, "offset", error=InvalidInput)
    return frozen(T)
