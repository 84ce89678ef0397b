r"""Object meshes: loading, validation, facet geometry, centre of mass and the default torque-scaling length.

The facets of the input mesh are the spots where an external force may push (the paper's section 2.2). Facet
indices are those of the input file: nothing is merged, reordered or renumbered; facets of zero area are kept in
place and flagged so that results can skip them and say so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, Union

import numpy as np

from .arrays import FloatArray, frozen
from .exceptions import EgwsWarning, InvalidMesh
from .tolerances import TOL

#: A facet is zero-area (degenerate) when twice its area is below this fraction of the squared largest mesh extent.
AREA_TOLERANCE = TOL.area

T = TypeVar("T")

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True)
class ObjectModel:
    r"""A validated triangle mesh with the per-facet quantities the task wrench space needs.

    Attributes
    ----------
    vertices
        Vertex positions [m], shape (V, 3), read-only.
    faces
        Vertex indices of each triangle, shape (F, 3), in the input order.
    normals
        Outward unit normal :math:`n_f` of each facet, shape (F, 3) (zero rows for degenerate facets).
    centroids
        Centroid :math:`c_f` of each facet [m], shape (F, 3).
    areas
        Area of each facet [m^2], shape (F,).
    valid
        ``True`` for facets of positive area, shape (F,).
    center_of_mass
        Volume-weighted centre of mass [m] (uniform density) for a watertight mesh, else the area-weighted
        surface centroid (with an :class:`~egws.exceptions.EgwsWarning`).
    watertight
        Whether every edge is shared by exactly two facets (after merging coincident vertices).
    volume
        Enclosed volume [m^3] for a watertight mesh, else ``nan``.
    source
        Path of the file the mesh came from, or ``None``.

    Results that depend only on the mesh (and a reference point), such as the task wrench space and its pruned
    facet set, are cached on the model by :meth:`memo`: load an object once and evaluate many grasps on it.
    """

    vertices: FloatArray
    faces: np.ndarray
    normals: FloatArray
    centroids: FloatArray
    areas: FloatArray
    valid: np.ndarray
    center_of_mass: FloatArray
    watertight: bool
    volume: float
    source: Path | None = None
    _memo: dict[Hashable, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def memo(self, key: Hashable, compute: Callable[[], T]) -> T:
        """``compute()``, computed once per ``key`` and cached on this model (the model itself never changes)."""
        if key not in self._memo:
            self._memo[key] = compute()
        value: T = self._memo[key]
        return value

    @property
    def facet_count(self) -> int:
        """Number of facets of the input mesh, degenerate ones included."""
        return int(self.faces.shape[0])

    @property
    def skipped_facets(self) -> tuple[int, ...]:
        """Indices of the zero-area facets that carry no task wrench."""
        return tuple(int(k) for k in np.flatnonzero(~self.valid))

    def default_torque_length(self, reference: FloatArray | None = None) -> float:
        r"""Dex-Net's torque-scaling length [m]: the median coordinate of the bounding box's maximum corner.

        The corner is measured from ``reference`` (default: the centre of mass), so the length does not change
        when the object is translated; for a mesh centred on its centre of mass it is Dex-Net's
        ``median(bounding_box max)``.
        """
        ref = self.center_of_mass if reference is None else reference
        length = float(np.median(self.vertices.max(axis=0) - ref))
        if not np.isfinite(length) or length <= 0.0:
            length = float(np.max(np.linalg.norm(self.vertices - ref, axis=1)))
        return length

    def to_trimesh(self) -> trimesh.Trimesh:
        """The mesh as a :class:`trimesh.Trimesh` (outward winding, same facet order)."""
        import trimesh

        return trimesh.Trimesh(self.vertices.copy(), self.faces.copy(), process=False)


#: What :func:`load_object` reads: a path, a :class:`trimesh.Trimesh` or an :class:`ObjectModel` (trimesh is imported
#: only when a path or a Trimesh is given).
MeshLike = Union[str, Path, "trimesh.Trimesh", ObjectModel]  # noqa: UP007 (a forward reference keeps trimesh lazy)


def load_object(mesh: MeshLike) -> ObjectModel:
    """Load and validate a mesh from a file path, a :class:`trimesh.Trimesh` or an :class:`ObjectModel`.

    Any format trimesh can read works; scenes are concatenated into one mesh. A watertight mesh wound inward
    (negative volume) is flipped so that normals point outward, with a warning; an open mesh is accepted with a
    warning, its normals taken from the winding as given and its centre of mass replaced by the area-weighted
    surface centroid.

    Raises
    ------
    InvalidMesh
        The file is missing or unreadable, the mesh is empty, a vertex is not finite, a face index is out of
        range, or no facet has positive area.
    """
    if isinstance(mesh, ObjectModel):
        return mesh
    import trimesh  # here, not at import: it costs most of egws's import time

    source: Path | None = None
    if isinstance(mesh, str | Path):
        source = Path(mesh)
        if source.is_dir():
            raise InvalidMesh(f"mesh path is a directory, not a file: {source}")
        if not source.is_file():
            raise InvalidMesh(f"mesh file not found: {source}")
        try:
            loaded = trimesh.load(str(source), force="mesh", process=False)
        except Exception as exn:  # trimesh raises many unrelated types for a bad file
            raise InvalidMesh(f"cannot read mesh {source}: {exn}") from exn
        if not isinstance(loaded, trimesh.Trimesh):
            raise InvalidMesh(f"{source} holds no triangle mesh (got {type(loaded).__name__})")
        tri = loaded
    elif isinstance(mesh, trimesh.Trimesh):
        tri = mesh
    else:
        raise InvalidMesh(f"mesh must be a path, a trimesh.Trimesh or an ObjectModel, got {type(mesh).__name__}")
    name = str(source) if source is not None else "mesh"
    vertices = np.asarray(tri.vertices, dtype=float)
    faces = np.asarray(tri.faces)
    return _build(vertices, faces, source, name)


def _build(vertices: FloatArray, faces: np.ndarray, source: Path | None, name: str) -> ObjectModel:
    if vertices.size == 0 and source is not None:
        raise InvalidMesh(f"{name} has no vertices (empty or not an OBJ file)")
    if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] < 3:
        raise InvalidMesh(f"{name}: vertices must have shape (V, 3) with V >= 3, got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
        raise InvalidMesh(f"{name}: faces must have shape (F, 3) with F >= 1 triangles, got {faces.shape}")
    if not np.all(np.isfinite(vertices)):
        raise InvalidMesh(f"{name}: vertices must be finite, found NaN or inf")
    if faces.min() < 0 or faces.max() >= vertices.shape[0]:
        raise InvalidMesh(
            f"{name}: face indices must lie in [0, {vertices.shape[0]}), got {faces.min()}..{faces.max()}"
        )
    faces = faces.astype(np.int64)
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    double_area = np.linalg.norm(cross, axis=1)
    scale = float(np.ptp(vertices, axis=0).max())
    valid = double_area > AREA_TOLERANCE * max(scale, 1e-300) ** 2
    if not np.any(valid):
        raise InvalidMesh(f"{name}: no facet has positive area (degenerate mesh)")
    normals = np.zeros_like(cross)
    normals[valid] = cross[valid] / double_area[valid, None]
    centroids = tri.mean(axis=1)
    areas = 0.5 * double_area

    import trimesh

    merged = trimesh.Trimesh(vertices, faces[valid], process=True)
    watertight = bool(merged.is_watertight and merged.is_winding_consistent)
    if watertight:
        volume = float(merged.volume)
        if volume < 0.0:
            warnings.warn(
                f"{name}: facets are wound inward; flipping them so normals point outward",
                EgwsWarning,
                stacklevel=3,
            )
            faces = faces[:, ::-1].copy()
            normals = -normals
            volume = -volume
        if volume <= AREA_TOLERANCE * scale**3:
            raise InvalidMesh(f"{name}: the closed mesh encloses no volume (flat or degenerate)")
        com = np.asarray(merged.center_mass, dtype=float)
    else:
        warnings.warn(
            f"{name}: mesh is not watertight; using the area-weighted surface centroid as centre of mass and "
            "taking facet normals from the winding as given",
            EgwsWarning,
            stacklevel=3,
        )
        volume = float("nan")
        com = (areas[:, None] * centroids).sum(axis=0) / areas.sum()
    return ObjectModel(
        vertices=frozen(vertices),
        faces=frozen(faces, np.int64),
        normals=frozen(normals),
        centroids=frozen(centroids),
        areas=frozen(areas),
        valid=frozen(valid, bool),
        center_of_mass=frozen(com),
        watertight=watertight,
        volume=volume,
        source=source,
    )
