"""The hand as drawn: its collision geometry's surface polygons at a configuration, in the object frame."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import trimesh

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ..hand.meshes import shape_mesh
from .geometry import shape_polygons

if TYPE_CHECKING:
    from ..hand import Hand


def hand_polygons(hand: Hand, q: FloatArray | Sequence[float], base_pose: FloatArray) -> list[FloatArray]:
    r"""Surface polygons of the hand's collision geometry at ``q``, in the object frame.

    Geometry :math:`g` is placed at :math:`T_{OB}\, {}^{B}T_g(q)`, with :math:`T_{OB}` the hand root's pose in the
    object frame (:attr:`egws.closing.Grasp.base_pose`) and :math:`{}^{B}T_g(q)` comes from a
    :class:`~egws.hand.state.HandState` of its own (:meth:`egws.hand.Hand.state`), so the caller's states are left
    untouched.

    Parameters
    ----------
    hand
        The hand.
    q
        Configuration, shape (nq,) [rad].
    base_pose
        :math:`T_{OB}`, shape (4, 4).

    Returns
    -------
    list of ndarray
        One (k, 3) array of vertices [m] per polygon: primitives as :func:`~egws.plotting.geometry.shape_polygons`
        draws them, a mesh (a URDF or MJCF mesh file, a convex) as the triangles of its convex hull
        (:func:`geometry_polygons`).
    """
    T_OB = np.asarray(base_pose, dtype=float)
    if T_OB.shape != (4, 4):
        raise InvalidInput(f"base_pose must have shape (4, 4), got {T_OB.shape}")
    placements = hand.state(q).geometry_placements  # a state of its own: the hand's is left untouched
    out: list[FloatArray] = []
    for placement, geometry in zip(placements, hand.geometry.geometryObjects, strict=True):
        T = T_OB @ placement.homogeneous
        out.extend(poly @ T[:3, :3].T + T[:3, 3] for poly in geometry_polygons(geometry))
    return out


def geometry_polygons(obj: pin.GeometryObject) -> list[FloatArray]:
    """Surface polygons of a geometry object in its own frame: its primitive's, else its mesh's convex hull.

    The hull (a few hundred triangles at most for a finger link) stands for a mesh of thousands of triangles,
    which a picture cannot draw one by one; a shape with no mesh (a plane, a height field) gives none.
    """
    polygons = shape_polygons(obj.geometry)
    if polygons:
        return polygons
    mesh = shape_mesh(obj)
    if mesh is None or len(mesh[0]) < 4:
        return []
    try:
        hull = trimesh.Trimesh(vertices=mesh[0], faces=mesh[1], process=False).convex_hull
    except (ValueError, IndexError, RuntimeError):  # flat or degenerate vertices: Qhull has no hull to give
        return []
    vertices = np.asarray(hull.vertices, dtype=float)
    return [vertices[face] for face in np.asarray(hull.faces)]
