"""Real-like object meshes for the physics validation's planner mode (deterministic, built in memory).

Three kinds of mesh a planner meets that the paper's four objects are not:

- ``blocks``: a convex-decomposed object, the union (manifold3d) of three overlapping boxes, its creases concave,
  its facets subdivided to edges of at most 10 mm.
- ``scan``: a scanned-looking ellipsoid, an icosphere of 1280 facets stretched to semi-axes 45 x 36 x 30 mm, each
  vertex moved along its radius by seeded noise (0.4 mm standard deviation), so that no two neighbouring facets
  are coplanar.
- ``can``: a thin-walled can, radius 33 mm, height 110 mm, wall and bottom 1.5 mm, open on top, 48 sections.

Every mesh is watertight, wound outward and centred on its centre of mass (:func:`egws.objects` conventions).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from egws.objects import _finish, _revolve, _steps

#: Boxes of the convex-decomposed object: (centre [m], edge lengths [m]).
BLOCKS = (
    ((0.0, 0.0, 0.0), (0.07, 0.05, 0.04)),
    ((0.015, 0.0, 0.035), (0.04, 0.045, 0.04)),
    ((-0.02, 0.005, -0.03), (0.035, 0.04, 0.03)),
)

#: Longest facet edge of the convex-decomposed object [m] (its faces are subdivided like the shipped box's).
BLOCK_EDGE = 0.01

#: Semi-axes [m], icosphere subdivisions, radial noise [m] and seed of the scanned-looking ellipsoid.
SCAN_SEMI_AXES = (0.045, 0.036, 0.030)
SCAN_SUBDIVISIONS = 3
SCAN_NOISE = 4e-4
SCAN_SEED = 11

#: Outer radius [m], height [m], wall and bottom thickness [m] and sections of the thin-walled can.
CAN_RADIUS = 0.033
CAN_HEIGHT = 0.11
CAN_WALL = 0.0015
CAN_SECTIONS = 48


def blocks() -> trimesh.Trimesh:
    """The union of the three :data:`BLOCKS` boxes (manifold3d's boolean union), centred on its centre of mass."""
    import manifold3d

    solid = None
    for centre, size in BLOCKS:
        piece = manifold3d.Manifold.cube(size, center=True).translate(centre)
        solid = piece if solid is None else solid + piece
    assert solid is not None
    mesh = solid.to_mesh()
    vertices, faces = trimesh.remesh.subdivide_to_size(
        np.asarray(mesh.vert_properties, dtype=float)[:, :3], np.asarray(mesh.tri_verts, dtype=np.int64), BLOCK_EDGE
    )
    return _finish(vertices, np.asarray(faces, dtype=np.int64))


def scan() -> trimesh.Trimesh:
    r"""The noisy ellipsoid: :math:`v = (1 + \eta / \bar a) \mathrm{diag}(a) u`, :math:`\eta \sim N(0, \sigma^2)`."""
    sphere = trimesh.creation.icosphere(subdivisions=SCAN_SUBDIVISIONS, radius=1.0)
    rng = np.random.default_rng(SCAN_SEED)
    axes = np.asarray(SCAN_SEMI_AXES)
    scale = 1.0 + rng.normal(0.0, SCAN_NOISE, len(sphere.vertices)) / axes.mean()
    return _finish(np.asarray(sphere.vertices) * axes * scale[:, None], np.asarray(sphere.faces, dtype=np.int64))


def can() -> trimesh.Trimesh:
    """The thin-walled can: outer bottom, outer wall, rim, inner wall, inner bottom (a profile of revolution)."""
    r_out, h, b = CAN_RADIUS, CAN_HEIGHT, CAN_WALL
    r_in = r_out - CAN_WALL
    profile = [(0.0, 0.0)]
    profile += _steps(profile[-1], (r_out, 0.0), 4)
    profile += _steps(profile[-1], (r_out, h), 11)
    profile += _steps(profile[-1], (r_in, h), 1)
    profile += _steps(profile[-1], (r_in, b), 11)
    profile += _steps(profile[-1], (0.0, b), 4)
    return _finish(*_revolve(profile, CAN_SECTIONS))


#: Name -> builder of every real-like mesh.
REAL_LIKE: dict[str, Callable[[], trimesh.Trimesh]] = {"blocks": blocks, "scan": scan, "can": can}
