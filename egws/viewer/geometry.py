r"""Triangle meshes of a hand's links at a configuration: the URDF's visual geometry, or its collision primitives.

A link's geometry object :math:`g` is placed in the object frame at :math:`T_{OB}\,{}^{B}T_g(q)`, with
:math:`T_{OB}` the hand root's pose in the object frame (:attr:`egws.closing.Grasp.base_pose`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh

from ..arrays import FloatArray
from ..hand import Hand, example_robot_data_dir

__all__ = ["LinkMesh", "hand_meshes", "shape_mesh", "visual_geometry"]

#: Segments of the circles of cylinders, capsules and cones [-].
SEGMENTS = 24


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
        The hand; its :attr:`~egws.hand.Hand.urdf_path` is read for ``<visual>`` elements (meshes resolved
        in the example-robot-data package directory).

    Returns
    -------
    tuple
        ``(geometry, kind)`` with ``kind`` ``"visual"`` or ``"collision"``.
    """
    path = hand.urdf_path
    if path is not None and Path(path).is_file():
        try:
            geometry = pin.buildGeomFromUrdf(
                hand.model, str(path), pin.GeometryType.VISUAL, package_dirs=_package_dirs()
            )
        except (RuntimeError, ValueError, OSError):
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


def shape_mesh(obj: pin.GeometryObject) -> tuple[FloatArray, np.ndarray] | None:
    """A geometry object's shape as (vertices (V, 3) [m], faces (F, 3)) in its own frame, or None.

    Mesh files are read with trimesh and scaled by ``meshScale``; coal primitives (box, sphere, ellipsoid,
    cylinder, capsule, cone, along z) are meshed with trimesh's primitives; a BVH without a readable file gives
    its own triangles.
    """
    shape = obj.geometry
    path = getattr(obj, "meshPath", "")
    if path and Path(path).is_file():
        mesh = _read_mesh(Path(path))
        if mesh is not None:
            return np.asarray(mesh.vertices, dtype=float) * np.asarray(obj.meshScale, dtype=float), mesh.faces
    primitive = _primitive(shape)
    if primitive is not None:
        return np.asarray(primitive.vertices, dtype=float), np.asarray(primitive.faces)
    if isinstance(shape, coal.BVHModelBase) and shape.num_tris > 0:
        triangles = (shape.tri_indices(i) for i in range(shape.num_tris))
        return np.asarray(shape.vertices(), dtype=float), np.array([[t[0], t[1], t[2]] for t in triangles])
    return None


def _package_dirs() -> list[str]:
    """Where ``package://`` URIs resolve: example-robot-data's package directory when it is installed."""
    try:
        return [str(example_robot_data_dir())]
    except FileNotFoundError:
        return []


def _read_mesh(path: Path) -> trimesh.Trimesh | None:
    """The mesh file as one trimesh (a scene's geometries concatenated in place), or None when unreadable."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="mesh")
    except (ValueError, OSError, ImportError, KeyError, IndexError):
        return None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        return None
    return loaded


def _primitive(shape: object) -> trimesh.Trimesh | None:
    """A trimesh of a coal primitive, or None for other shapes."""
    if isinstance(shape, coal.Box):
        return trimesh.creation.box(extents=2.0 * np.asarray(shape.halfSide, dtype=float))
    if isinstance(shape, coal.Sphere):
        return trimesh.creation.icosphere(subdivisions=2, radius=float(shape.radius))
    if isinstance(shape, coal.Ellipsoid):
        sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        sphere.vertices = sphere.vertices * np.asarray(shape.radii, dtype=float)
        return sphere
    if isinstance(shape, coal.Capsule):
        return trimesh.creation.capsule(height=2.0 * shape.halfLength, radius=shape.radius, count=[SEGMENTS, SEGMENTS])
    if isinstance(shape, coal.Cylinder):
        return trimesh.creation.cylinder(radius=shape.radius, height=2.0 * shape.halfLength, sections=SEGMENTS)
    if isinstance(shape, coal.Cone):
        cone = trimesh.creation.cone(radius=shape.radius, height=2.0 * shape.halfLength, sections=SEGMENTS)
        cone.apply_translation([0.0, 0.0, -shape.halfLength])  # trimesh's cone has its base at z = 0
        return cone
    return None
