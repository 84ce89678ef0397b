r"""Triangle meshes of a hand's links at a configuration: the URDF's visual geometry, or its collision primitives.

A link's geometry object :math:`g` is placed in the object frame at :math:`T_{OB}\,{}^{B}T_g(q)`, with
:math:`T_{OB}` the hand root's pose in the object frame (:attr:`egws.closing.Grasp.base_pose`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..exceptions import InvalidHand
from ..hand import Hand
from ..hand.meshes import SEGMENTS, shape_mesh
from ..hand.urdf import load_geometry

__all__ = ["SEGMENTS", "LinkMesh", "hand_meshes", "shape_mesh", "visual_geometry"]


@dataclass(frozen=True)
class LinkMesh:
    """One piece of a link's geometry as a triangle mesh in the object frame.

    Attributes
    ----------
    name
        The geometry object's name (``<link>_<k>``).
    link
        The URDF link it belongs to.
    vertices
        Vertices [m], shape (V, 3).
    faces
        Triangles (vertex indices), shape (F, 3).
    """

    name: str
    link: str
    vertices: FloatArray
    faces: np.ndarray


def visual_geometry(hand: Hand) -> tuple[pin.GeometryModel, str]:
    """The hand's visual geometry from its URDF, or its collision geometry when the URDF has none usable.

    Parameters
    ----------
    hand
        The hand; a URDF hand's file is read again as it was loaded (:attr:`~egws.hand.Hand.source`: the same
        package folders, the same ``hand_root`` cut) for its ``<visual>`` elements. An MJCF hand, a hand built in
        memory, and a URDF whose visual meshes are missing or do not fit the model are drawn with their collision
        geometry.

    Returns
    -------
    tuple
        ``(geometry, kind)`` with ``kind`` ``"visual"`` or ``"collision"``.
    """
    source = hand.source
    if source is not None and source.format == "urdf" and source.path.is_file():
        try:
            geometry = load_geometry(
                hand.model, source.path, pin.GeometryType.VISUAL, source.package_dirs, source.hand_root
            )
        except InvalidHand:
            geometry = None
        if geometry is not None and len(geometry.geometryObjects) > 0:
            return geometry, "visual"
    return hand.geometry, "collision"


def hand_meshes(
    hand: Hand, geometry: pin.GeometryModel, q: FloatArray | Sequence[float], base_pose: FloatArray
) -> list[LinkMesh]:
    """Every geometry object of ``geometry`` as a triangle mesh at configuration ``q``, in the object frame.

    Parameters
    ----------
    hand
        The hand (its kinematic model places the geometry).
    geometry
        Its visual or collision geometry (:func:`visual_geometry`).
    q
        Configuration, shape (nq,) [rad or m].
    base_pose
        :math:`T_{OB}`, shape (4, 4).

    Returns
    -------
    list of LinkMesh
        One mesh per geometry object; shapes that cannot be meshed (planes, height fields) are left out.
    """
    data = hand.model.createData()
    gdata = pin.GeometryData(geometry)
    pin.updateGeometryPlacements(hand.model, data, geometry, gdata, np.asarray(q, dtype=float))
    T_OB = np.asarray(base_pose, dtype=float)
    out: list[LinkMesh] = []
    for k, obj in enumerate(geometry.geometryObjects):
        mesh = shape_mesh(obj)
        if mesh is None:
            continue
        vertices, faces = mesh
        T = T_OB @ gdata.oMg[k].homogeneous
        link = hand.model.frames[obj.parentFrame].name
        out.append(LinkMesh(obj.name, link, vertices @ T[:3, :3].T + T[:3, 3], faces))
    return out
