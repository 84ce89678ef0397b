r"""The paper's four objects (box, cylinder, cup, arbitrary): deterministic generators and shipped OBJ files.

Every mesh is watertight, wound with outward normals (positive volume), free of zero-area facets and duplicate
vertices, z up, and translated so that its volumetric centre of mass (uniform density) is at the origin. Facet
counts are those of the paper's Table 1; the facet index is a public identifier, so the generators and the
OBJ writer keep a fixed facet order and ``trimesh.load(path, force="mesh", process=False)`` reads it back
unchanged. Vertices are rounded to 1e-12 m, the precision of the OBJ files.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .exceptions import InvalidInput

if TYPE_CHECKING:  # trimesh and scipy load in about a second: imported by the generators, not by the names
    import trimesh

#: Box edge lengths along x, y, z [m].
BOX_SIZE = (0.06, 0.06, 0.10)
#: Squares (pairs of triangles) along each edge of every box face.
BOX_DIVISIONS = 10

#: Cylinder radius [m] and height along z [m].
CYLINDER_RADIUS = 0.035
CYLINDER_HEIGHT = 0.12

#: Cup outer radius [m], height [m], wall thickness [m] and bottom thickness [m].
CUP_RADIUS = 0.04
CUP_HEIGHT = 0.10
CUP_WALL = 0.005
CUP_BOTTOM = 0.005

#: Angular sections of the cylinder and the cup (29 divides both 1044 / 2 and 1740 / 2).
SECTIONS = 29

#: Points on the deformed ellipsoid, semi-axes [m] and seed of the arbitrary object.
ARBITRARY_POINTS = 155
ARBITRARY_SEMI_AXES = (0.067, 0.053, 0.043)
ARBITRARY_SEED = 7

#: Decimals of the vertex coordinates [m] in the generated meshes and the OBJ files.
DECIMALS = 12


def _finish(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """Move the centre of mass to the origin and round to :data:`DECIMALS`; nothing is merged or reordered."""
    import trimesh

    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    shifted = np.round(vertices - mesh.center_mass, DECIMALS) + 0.0  # + 0.0 turns -0.0 into 0.0
    return trimesh.Trimesh(vertices=shifted, faces=np.asarray(faces, dtype=np.int64), process=False)


def _revolve(profile: Sequence[tuple[float, float]], sections: int) -> tuple[np.ndarray, np.ndarray]:
    r"""Surface of revolution about z of a closed profile that starts and ends on the axis.

    Parameters
    ----------
    profile
        Points :math:`(r_k, z_k)` [m], :math:`k = 0..m`, with :math:`r_0 = r_m = 0` and :math:`r_k > 0`
        otherwise, running counter-clockwise around the cross-section in the :math:`(r, z)` half-plane, so
        that the normal :math:`(\Delta z, -\Delta r)` of each profile segment points out of the solid.
    sections
        Number :math:`s` of equal angular sections.

    Returns
    -------
    vertices, faces
        Shapes :math:`(s (m - 1) + 2, 3)` and :math:`(2 s (m - 1), 3)`: each of the :math:`m - 2` segments
        off the axis gives :math:`2 s` triangles, each of the two segments that touch it a fan of :math:`s`.
    """
    rz = np.asarray(profile, dtype=float)
    rings = len(rz) - 2
    theta = 2.0 * np.pi * np.arange(sections) / sections
    cos, sin = np.cos(theta), np.sin(theta)
    ring_xyz = [np.column_stack([r * cos, r * sin, np.full(sections, z)]) for r, z in rz[1:-1]]
    vertices = np.vstack([[[0.0, 0.0, rz[0, 1]]], *ring_xyz, [[0.0, 0.0, rz[-1, 1]]]])
    top = len(vertices) - 1
    i = np.arange(sections)
    nxt = (i + 1) % sections

    def ring(k: int, idx: np.ndarray) -> np.ndarray:
        return 1 + k * sections + idx

    blocks = [np.column_stack([np.zeros(sections, dtype=np.int64), ring(0, nxt), ring(0, i)])]
    for k in range(rings - 1):
        a, b, c, d = ring(k, i), ring(k, nxt), ring(k + 1, nxt), ring(k + 1, i)
        quads = np.stack([np.column_stack([a, b, c]), np.column_stack([a, c, d])], axis=1)
        blocks.append(quads.reshape(-1, 3))
    blocks.append(np.column_stack([ring(rings - 1, i), ring(rings - 1, nxt), np.full(sections, top)]))
    return vertices, np.vstack(blocks).astype(np.int64)


def _steps(start: tuple[float, float], stop: tuple[float, float], count: int) -> list[tuple[float, float]]:
    """Return ``count`` equal steps from ``start`` to ``stop`` in the (r, z) plane [m], ``stop`` included."""
    t = np.arange(1, count + 1) / count
    return [(start[0] + s * (stop[0] - start[0]), start[1] + s * (stop[1] - start[1])) for s in t]


def box() -> trimesh.Trimesh:
    """Build the rectangular box of 0.06 x 0.06 x 0.10 m (x, y, z), 1200 triangles.

    Each of the six faces is a regular 10 x 10 grid of cells (6 x 6 mm on the two z faces, 6 x 10 mm on the
    four side faces), each cell split into two triangles along the same diagonal: 6 * 100 * 2 = 1200 facets
    and 602 vertices. Sized for a Barrett pinch grasp across x or y. The centre of mass is the box centre.

    Returns
    -------
    trimesh.Trimesh
        Faces in the order: x = -, x = +, y = -, y = +, z = -, z = +, each row-major over its grid.
    """
    n = BOX_DIVISIONS
    grid = np.arange(n + 1)
    cells = []
    for axis in range(3):
        for side in (0, n):
            u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3  # e_u x e_v = +e_axis, outward on the far side
            if side == 0:
                u_axis, v_axis = v_axis, u_axis
            corners = np.zeros((n + 1, n + 1, 3), dtype=np.int64)
            corners[..., axis] = side
            corners[..., u_axis] = grid[:, None]
            corners[..., v_axis] = grid[None, :]
            a, b = corners[:-1, :-1], corners[1:, :-1]
            c, d = corners[1:, 1:], corners[:-1, 1:]
            tri = np.stack([np.stack([a, b, c], -2), np.stack([a, c, d], -2)], axis=2)
            cells.append(tri.reshape(-1, 3, 3))
    lattice = np.concatenate(cells)  # (1200, 3, 3) integer lattice points
    keys, faces = np.unique(lattice.reshape(-1, 3), axis=0, return_inverse=True)
    vertices = (keys / n - 0.5) * np.asarray(BOX_SIZE)
    return _finish(vertices, faces.reshape(-1, 3))


def cylinder() -> trimesh.Trimesh:
    """Build the closed cylinder about z, radius 0.035 m, height 0.12 m, 1044 triangles.

    A surface of revolution with 29 sections (7.6 mm arcs): the side is split into 11 rings of 10.9 mm, each
    cap into 4 concentric rings of 8.75 mm (a fan of 29 around the centre, then 3 rings of quads). Profile
    segments m = 4 + 11 + 4 = 19, facets 2 * 29 * (19 - 1) = 1044. The centre of mass is the centre of the
    axis, so the caps lie at z = -0.06 and +0.06 m.
    """
    r, h = CYLINDER_RADIUS, CYLINDER_HEIGHT
    caps, rings = 4, 11
    profile = [(0.0, -h / 2)]
    profile += _steps(profile[-1], (r, -h / 2), caps)
    profile += _steps(profile[-1], (r, h / 2), rings)
    profile += _steps(profile[-1], (0.0, h / 2), caps)
    return _finish(*_revolve(profile, SECTIONS))


def cup() -> trimesh.Trimesh:
    r"""Open cup about z with a cavity, 1740 triangles.

    Outer radius 0.04 m, height 0.10 m, wall 0.005 m, bottom 0.005 m; inner radius 0.035 m, cavity depth
    0.095 m. A closed solid of revolution with 29 sections whose surface is, in profile order: the outer
    bottom (5 rings of 8 mm), the outer wall (11 rings of 9.1 mm), the rim annulus (1 ring, 5 mm), the inner
    wall (10 rings of 9.5 mm) and the inner bottom (4 rings of 8.75 mm). Profile segments
    m = 5 + 11 + 1 + 10 + 4 = 31, facets 2 * 29 * (31 - 1) = 1740.

    The centre of mass lies on the axis at

    .. math:: z_c = \frac{R^2 H^2 / 2 - r^2 (H - b)(H + b) / 2}{R^2 H - r^2 (H - b)} \approx 0.04333 \text{ m}

    above the outer bottom (:math:`R, r` outer and inner radii, :math:`H` height, :math:`b` bottom thickness;
    the 29-gon scales both areas alike), so after centring the outer bottom is at :math:`z = -z_c`, the inner
    bottom at :math:`b - z_c` and the rim at :math:`H - z_c`.
    """
    r_out, h, b = CUP_RADIUS, CUP_HEIGHT, CUP_BOTTOM
    r_in = r_out - CUP_WALL
    profile = [(0.0, 0.0)]
    profile += _steps(profile[-1], (r_out, 0.0), 5)
    profile += _steps(profile[-1], (r_out, h), 11)
    profile += _steps(profile[-1], (r_in, h), 1)
    profile += _steps(profile[-1], (r_in, b), 10)
    profile += _steps(profile[-1], (0.0, b), 4)
    return _finish(*_revolve(profile, SECTIONS))


def arbitrary() -> trimesh.Trimesh:
    r"""Build the irregular convex blob, about 0.133 x 0.106 x 0.086 m, 306 triangles.

    The convex hull of 155 points :math:`p_k = s(u_k)\, \mathrm{diag}(0.067, 0.053, 0.043)\, u_k` [m] on a
    smoothly deformed ellipsoid, with unit directions :math:`u_k` from a Fibonacci sphere jittered in the
    tangent plane by a seeded ``numpy.random.default_rng(7)`` and the egg-like, asymmetric scale

    .. math:: s(u) = 1 + 0.10 u_x + 0.06 u_x u_y + 0.05 u_z^2 u_y - 0.04 u_y u_z.

    Every point is a hull vertex, so Euler's formula gives :math:`2 \cdot 155 - 4 = 306` triangles. Vertices
    keep the point order; each facet starts at its lowest vertex index (winding kept) and facets are sorted,
    so the result does not depend on the order in which Qhull lists them.
    """
    n = ARBITRARY_POINTS
    rng = np.random.default_rng(ARBITRARY_SEED)
    z = 1.0 - (2.0 * np.arange(n) + 1.0) / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * np.arange(n)
    u = np.column_stack([np.sqrt(1.0 - z**2) * np.cos(phi), np.sqrt(1.0 - z**2) * np.sin(phi), z])
    jitter = rng.random((n, 3)) - 0.5
    jitter -= np.sum(jitter * u, axis=1, keepdims=True) * u
    u += 0.3 * np.sqrt(4.0 * np.pi / n) * jitter
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    ux, uy, uz = u.T
    scale = 1.0 + 0.10 * ux + 0.06 * ux * uy + 0.05 * uz**2 * uy - 0.04 * uy * uz
    points = np.asarray(ARBITRARY_SEMI_AXES) * u * scale[:, None]

    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    faces = hull.simplices.astype(np.int64)
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0.0
    faces[inward] = faces[inward][:, ::-1]
    faces = np.take_along_axis(faces, (np.argmin(faces, axis=1)[:, None] + np.arange(3)) % 3, axis=1)
    faces = faces[np.lexsort(faces.T[::-1])]
    return _finish(points, faces)


#: Generators of the paper's objects, by name.
PAPER_OBJECTS: dict[str, Callable[[], trimesh.Trimesh]] = {
    "box": box,
    "cylinder": cylinder,
    "cup": cup,
    "arbitrary": arbitrary,
}

#: Facet counts of the paper's Table 1 ("Meshes (units)").
FACET_COUNTS: dict[str, int] = {"box": 1200, "cylinder": 1044, "cup": 1740, "arbitrary": 306}

#: Directory of the shipped OBJ files.
DATA_DIR = Path(__file__).parent / "data" / "objects"


def object_path(name: str) -> Path:
    """Path of the shipped OBJ file of a paper object.

    Parameters
    ----------
    name
        One of ``"box"``, ``"cylinder"``, ``"cup"``, ``"arbitrary"``.

    Raises
    ------
    InvalidInput
        ``name`` is not a paper object.
    """
    if name not in PAPER_OBJECTS:
        raise InvalidInput(f"unknown object {name!r}; valid names: {', '.join(PAPER_OBJECTS)}")
    return DATA_DIR / f"{name}.obj"


def obj_text(mesh: trimesh.Trimesh, comment: str = "") -> str:
    """OBJ text of ``mesh``: ``v`` lines with ``%.12f`` [m], then 1-based ``f`` lines, in the mesh's order.

    Only ``v`` and ``f`` records are written, so trimesh's OBJ reader with ``process=False`` keeps vertex and
    facet order as they are.
    """
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"v {x:.{DECIMALS}f} {y:.{DECIMALS}f} {z:.{DECIMALS}f}" for x, y, z in mesh.vertices + 0.0]
    lines += [f"f {a} {b} {c}" for a, b, c in np.asarray(mesh.faces) + 1]
    return "\n".join(lines) + "\n"


def write_objects(directory: str | Path = DATA_DIR) -> list[Path]:
    """Generate the four paper objects and write them as ``<directory>/<name>.obj``.

    Parameters
    ----------
    directory
        Output directory, created if missing; defaults to the package data directory.

    Returns
    -------
    list of Path
        The files written, in the order of :data:`PAPER_OBJECTS`.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in PAPER_OBJECTS.items():
        mesh = make()
        comment = (
            f"egws paper object {name!r}: {len(mesh.faces)} facets, {len(mesh.vertices)} vertices, units m\n"
            "generated by egws.objects; regenerate with: python -m egws.objects"
        )
        path = out / f"{name}.obj"
        path.write_text(obj_text(mesh, comment), encoding="ascii", newline="\n")
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> None:
    """Regenerate the shipped OBJ files: ``python -m egws.objects [--out DIR]``."""
    parser = argparse.ArgumentParser(
        prog="python -m egws.objects", description="Write the OBJ files of the paper's four objects."
    )
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output directory (default: %(default)s)")
    args = parser.parse_args(argv)
    for path in write_objects(args.out):
        print(path)


if __name__ == "__main__":
    main()
