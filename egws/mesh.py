r"""Object meshes: loading, validation, facet geometry, centre of mass and the default torque-scaling length.

The facets of the input mesh are the spots where an external force may push (the paper's section 2.2). Facet
indices are those of the input file: nothing is merged, reordered or renumbered; facets of zero area are kept in
place and flagged so that results can skip them and say so. Two things replace the file's facets, and the load
report says so: a mesh of several touching or overlapping bodies becomes their union's outer surface
(:mod:`egws.mesh_union`), and a description file (URDF, SDF, MJCF) becomes its collision geometry
(:mod:`egws.object_files`).
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, Union

import numpy as np

from .arrays import FloatArray, frozen
from .exceptions import EgwsWarning, InvalidInput, InvalidMesh
from .mesh_solid import HOLE_FRACTION, Closure, closure, fill_holes
from .mesh_union import unite
from .object_report import UNITS, LoadReport, scale_vector
from .tolerances import TOL

#: A facet is zero-area (degenerate) when twice its area is below this fraction of the squared largest mesh extent.
AREA_TOLERANCE = TOL.area

T = TypeVar("T")

if TYPE_CHECKING:
    import trimesh

    from .object_files import Inertial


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
        Volume-weighted centre of mass [m] (uniform density) for a watertight mesh; the description file's
        inertial origin when it gives one; for an open mesh that of its filled volume when the holes are small,
        else the area-weighted surface centroid (with one :class:`~egws.exceptions.EgwsWarning`).
    watertight
        Whether the surface is closed: every edge shared by exactly two facets crossing it in opposite directions
        (after merging coincident vertices; zero-area slivers count, null and duplicated facets do not, see
        :mod:`egws.mesh_solid`).
    volume
        Enclosed volume [m^3] for a watertight mesh, else ``nan``.
    source
        Path of the file the mesh came from, or ``None``.
    mass
        Mass [kg] given by a description file, or ``None`` (the default of a ``--mass`` option).
    inertia
        Inertia tensor [kg*m^2] about the centre of mass given by a description file, shape (3, 3), or ``None``.
    report
        What loading did (:class:`~egws.object_report.LoadReport`); ``None`` for a model built by hand.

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
    mass: float | None = None
    inertia: FloatArray | None = None
    report: LoadReport | None = None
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


#: What :func:`load_object` reads: a path (a mesh file, or a ``.urdf``, ``.sdf`` or MJCF ``.xml`` description), a
#: :class:`trimesh.Trimesh` or an :class:`ObjectModel` (trimesh is imported only when a path or a Trimesh is given).
MeshLike = Union[str, Path, "trimesh.Trimesh", ObjectModel]  # noqa: UP007 (a forward reference keeps trimesh lazy)


@dataclass(frozen=True)
class _Loaded:
    """A file or mesh as read, before units, union and validation."""

    vertices: FloatArray
    faces: np.ndarray
    source: Path | None
    kind: str
    parts: int
    inertial: Inertial | None


def load_object(
    mesh: MeshLike,
    *,
    units: str = "m",
    scale: float | Sequence[float] | None = None,
    package_dirs: Sequence[str | Path] = (),
    union: bool = True,
) -> ObjectModel:
    r"""Load and validate an object from a file, a :class:`trimesh.Trimesh` or an :class:`ObjectModel`.

    Any mesh format trimesh can read works (scenes are concatenated into one mesh); ``.urdf``, ``.sdf`` and MJCF
    ``.xml`` files are read for their collision geometry, mass and inertia (:mod:`egws.object_files`). A point
    :math:`x` of the file becomes :math:`u\, (s \odot x)` [m], :math:`u` the length of one ``units``. A mesh of
    several bodies is replaced by their union's outer surface (:mod:`egws.mesh_union`), so the facets where the
    bodies meet never enter the task wrench space. A closed mesh wound inward is flipped so that normals point
    outward; an open mesh is accepted, its normals taken from the winding as given (see ``center_of_mass`` of
    :class:`ObjectModel`). Each of these is said in one :class:`~egws.exceptions.EgwsWarning` and in the
    model's :attr:`~ObjectModel.report`.

    Parameters
    ----------
    mesh
        The object.
    units
        Unit of the file's lengths: ``"m"``, ``"cm"`` or ``"mm"``.
    scale
        Scale applied after the units: one positive number or three (x, y, z); None for 1.
    package_dirs
        Folders searched for ``package://NAME/...`` and ``model://NAME/...`` mesh paths of a description file,
        after the file's own folder and its parents.
    union
        Unite the bodies of a multi-body mesh (needs the extra ``egws[meshes]``); ``False`` keeps the file's
        facets as they are.

    Raises
    ------
    InvalidMesh
        The file is missing or unreadable, the mesh is empty, a vertex is not finite, a face index is out of
        range, no facet has positive area, or a description file cannot be read.
    InvalidInput
        ``units`` or ``scale`` is invalid, or an :class:`ObjectModel` is given with units or a scale.
    """
    if isinstance(mesh, ObjectModel):
        if units != "m" or scale is not None:
            raise InvalidInput("an ObjectModel is already loaded in metres: load its file with units= and scale=")
        return mesh
    factor = scale_vector(units, scale)
    loaded = _read(mesh, tuple(Path(p) for p in package_dirs))
    name = str(loaded.source) if loaded.source is not None else "mesh"
    vertices = _checked(loaded.vertices, loaded.faces, loaded.source, name) * factor
    faces = loaded.faces.astype(np.int64)
    joined = unite(vertices, faces, _positive_area(vertices, faces), union=union)
    notes: list[str] = []
    if joined.united:
        kept = f", {joined.remaining} separate bodies remain" if joined.remaining > 1 else ""
        _warn(f"{name}: {joined.bodies} bodies united, {joined.internal} internal facets dropped{kept}", notes)
    elif joined.bodies > 1 and union:
        _warn(f"{name}: {joined.bodies} bodies, {joined.note}", notes)
    inertial = _scaled_inertial(loaded.inertial, factor)
    report = LoadReport(
        units=units,
        scale=(float(factor[0]) / UNITS[units], float(factor[1]) / UNITS[units], float(factor[2]) / UNITS[units]),
        kind=loaded.kind,
        parts=loaded.parts,
        bodies=joined.bodies,
        remaining=joined.remaining,
        united=joined.united,
        internal=joined.internal,
        degenerate=0,
        merged=0,
        closed=False,
        center_of_mass="volume",
        mass=None if inertial is None else inertial.mass,
    )
    return _build(joined.vertices, joined.faces, loaded.source, name, replace(report, notes=tuple(notes)), inertial)


def _warn(message: str, notes: list[str]) -> None:
    """Issue ``message`` as an :class:`~egws.exceptions.EgwsWarning` and keep it for the load report's notes."""
    notes.append(message)
    warnings.warn(message, EgwsWarning, stacklevel=4)


def _read(mesh: Any, package_dirs: tuple[Path, ...]) -> _Loaded:
    """The mesh or description file as read (no units, no union)."""
    from .object_files import DESCRIPTION_SUFFIXES, read_description, read_mesh_file

    trimesh = sys.modules.get("trimesh")  # not imported here: a Trimesh exists only once something imported trimesh
    if trimesh is not None and isinstance(mesh, trimesh.Trimesh):
        return _Loaded(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces), None, "mesh", 1, None)
    if not isinstance(mesh, str | Path):
        raise InvalidMesh(f"mesh must be a path, a trimesh.Trimesh or an ObjectModel, got {type(mesh).__name__}")
    source = Path(mesh)
    if source.is_dir():
        raise InvalidMesh(f"mesh path is a directory, not a file: {source}")
    if not source.is_file():
        raise InvalidMesh(f"mesh file not found: {source}")
    if source.suffix.lower() not in DESCRIPTION_SUFFIXES:
        vertices, faces = read_mesh_file(source, np.ones(3))
        return _Loaded(vertices, faces, source, "mesh", 1, None)
    description = read_description(source, package_dirs)
    offsets = np.cumsum([0] + [len(v) for v, _ in description.parts])
    vertices = np.vstack([v for v, _ in description.parts])
    faces = np.vstack([f + offset for (_, f), offset in zip(description.parts, offsets, strict=False)])
    return _Loaded(vertices, faces, source, description.kind, len(description.parts), description.inertial)


def _scaled_inertial(inertial: Inertial | None, factor: FloatArray) -> Inertial | None:
    r"""A description's inertial under the per-axis scale :math:`D = \mathrm{diag}(factor)`.

    The centre moves to :math:`D c`; the inertia through the second moment :math:`C = \tfrac12 \mathrm{tr}(I)
    \mathbb 1 - I`, which scales as :math:`D C D`, back to :math:`I' = \mathrm{tr}(C') \mathbb 1 - C'`.
    """
    if inertial is None or np.all(factor == 1.0):
        return inertial
    from .object_files import Inertial

    tensor = inertial.inertia
    if tensor is not None:
        second = 0.5 * np.trace(tensor) * np.eye(3) - tensor
        second = factor[:, None] * second * factor[None, :]
        tensor = np.trace(second) * np.eye(3) - second
    return Inertial(inertial.mass, inertial.center * factor, tensor)


def _checked(vertices: FloatArray, faces: np.ndarray, source: Path | None, name: str) -> FloatArray:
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
    return vertices


def _cross(vertices: FloatArray, faces: np.ndarray) -> FloatArray:
    tri = vertices[faces]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def _positive_area(vertices: FloatArray, faces: np.ndarray) -> np.ndarray:
    """Facets whose doubled area exceeds :data:`AREA_TOLERANCE` times the squared largest extent, shape (F,)."""
    scale = float(np.ptp(vertices, axis=0).max())
    return np.linalg.norm(_cross(vertices, faces), axis=1) > AREA_TOLERANCE * max(scale, 1e-300) ** 2


def _build(
    vertices: FloatArray,
    faces: np.ndarray,
    source: Path | None,
    name: str,
    report: LoadReport,
    inertial: Inertial | None,
) -> ObjectModel:
    notes = list(report.notes)
    cross = _cross(vertices, faces)
    double_area = np.linalg.norm(cross, axis=1)
    valid = double_area > AREA_TOLERANCE * max(float(np.ptp(vertices, axis=0).max()), 1e-300) ** 2
    if not np.any(valid):
        raise InvalidMesh(f"{name}: no facet has positive area (degenerate mesh)")
    normals = np.zeros_like(cross)
    normals[valid] = cross[valid] / double_area[valid, None]
    centroids = vertices[faces].mean(axis=1)
    areas = 0.5 * double_area
    size = float(np.ptp(vertices, axis=0).max())
    check = closure(vertices, faces)
    if check.closed:
        volume = check.volume
        if volume < 0.0:
            _warn(f"{name}: facets are wound inward; flipping them so normals point outward", notes)
            faces = faces[:, ::-1].copy()
            normals = -normals
            volume = -volume
        if volume <= AREA_TOLERANCE * size**3:
            raise InvalidMesh(f"{name}: the closed mesh encloses no volume (flat or degenerate)")
        com, origin = check.center, "volume"
    else:
        volume = float("nan")
        com, origin = _open_center(vertices, faces, check, areas, centroids, name, notes)
    if inertial is not None:
        com, origin = np.asarray(inertial.center, dtype=float), "file"
    merged = check.null + check.duplicated + check.cancelled
    report = replace(
        report,
        degenerate=int(np.count_nonzero(~valid)),
        merged=merged,
        closed=check.closed,
        center_of_mass=origin,
        notes=tuple(notes),
    )
    return ObjectModel(
        vertices=frozen(vertices),
        faces=frozen(faces, np.int64),
        normals=frozen(normals),
        centroids=frozen(centroids),
        areas=frozen(areas),
        valid=frozen(valid, bool),
        center_of_mass=frozen(com),
        watertight=check.closed,
        volume=volume,
        source=source,
        mass=None if inertial is None else float(inertial.mass),
        inertia=None if inertial is None or inertial.inertia is None else frozen(inertial.inertia),
        report=report,
    )


def _open_center(
    vertices: FloatArray,
    faces: np.ndarray,
    check: Closure,
    areas: FloatArray,
    centroids: FloatArray,
    name: str,
    notes: list[str],
) -> tuple[FloatArray, str]:
    """Centre of mass [m] of a mesh that is not closed and where it comes from, with the one warning that says so.

    A surface without a rim whose edges are shared by more than two facets (bodies touching along edges) still
    bounds its bodies: the volume integrals hold. Otherwise the holes decide (:func:`~egws.mesh_solid.fill_holes`).
    """
    normals = "taking facet normals from the winding as given"
    if check.open_edges == 0 and check.volume > 0.0:
        _warn(
            f"{name}: mesh is not watertight (edges shared by more than two facets); using the centre of mass of "
            f"the volume its facets bound and {normals}",
            notes,
        )
        return check.center, "volume (non-manifold)"
    holes = fill_holes(vertices, faces, check.kept)
    if holes.fraction < HOLE_FRACTION and np.all(np.isfinite(holes.center)):
        _warn(
            f"{name}: mesh is not watertight ({holes.count} holes, {holes.fraction:.1%} of the surface); using the "
            f"centre of mass of the volume with its holes filled and {normals}",
            notes,
        )
        return holes.center, "filled holes"
    _warn(
        f"{name}: mesh is not watertight; using the area-weighted surface centroid as centre of mass (a thin shell: "
        f"{holes.count} holes, {holes.fraction:.0%} of the surface) and {normals}",
        notes,
    )
    return (areas[:, None] * centroids).sum(axis=0) / areas.sum(), "surface"
