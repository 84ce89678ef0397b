r"""Triangle meshes of a hand's geometry objects: mesh files as read, coal primitives meshed, BVH triangles.

One meshing of a :class:`pinocchio.GeometryObject` for everything that draws or rebuilds a hand (the viewer, the
pictures, the MuJoCo model of :mod:`egws.simulate`): vertices [m] in the object's own frame, scaled by its
``meshScale``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh

from ..arrays import FloatArray

__all__ = ["SEGMENTS", "shape_mesh"]

#: Segments of the circles of cylinders, capsules and cones [-].
SEGMENTS = 24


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
