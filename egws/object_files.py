r"""Object description files (URDF, SDF, MJCF): the collision geometry, its scale and placement, mass and inertia.

Robot-learning object sets describe an object by a small XML file beside its meshes: a mesh file (or several, a
convex decomposition) with a scale, sometimes primitive boxes, spheres and cylinders, often the mass and inertia.
:func:`read_description` reads the *collision* geometry of every link (or body) placed in the file's root frame,
which becomes the object frame: a point :math:`x` of a mesh file goes to :math:`T_{link} T_{geom} (s \odot x)`,
with :math:`s` the file's per-axis scale. The inertial elements give the mass [kg], the centre of mass [m] and the
inertia tensor [kg*m^2] about it in the object frame; several links combine by

.. math::

    m = \sum_k m_k, \qquad c = \frac1m \sum_k m_k c_k, \qquad
    I = \sum_k R_k I_k R_k^\top + m_k \left(\|c_k - c\|^2 \mathbb 1 - (c_k - c)(c_k - c)^\top\right).

Mesh paths are resolved by :func:`resolve`: ``package://NAME/rest`` and ``model://NAME/rest`` against the file's
folder, each of its parents and the given package folders (``BASE/NAME/rest``, or ``BASE/rest`` when ``BASE`` is
itself named ``NAME``); relative paths against the file's folder (MJCF: its ``meshdir``). URDF is read with
yourdfpy (in the extra ``egws[meshes]``), SDF and MJCF with :mod:`xml.etree` (only the elements named here).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray
from .exceptions import InvalidMesh
from .plain_obj import read_plain_obj

#: Sections of the cylinders and subdivisions of the spheres made for primitive collision geometry.
PRIMITIVE_SECTIONS = 32
SPHERE_SUBDIVISIONS = 3


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass [m] (3,) and inertia about it [kg*m^2] (3, 3) in the object frame (or None)."""

    mass: float
    center: FloatArray
    inertia: FloatArray | None


@dataclass(frozen=True)
class Description:
    """What a description file holds.

    Attributes
    ----------
    kind
        ``"urdf"``, ``"sdf"`` or ``"mjcf"``.
    parts
        One ``(vertices [m] (V, 3), faces (F, 3))`` per collision geometry, in the object frame.
    inertial
        The combined inertial elements, or None when the file gives no mass.
    files
        The mesh files read.
    """

    kind: str
    parts: tuple[tuple[FloatArray, np.ndarray], ...]
    inertial: Inertial | None
    files: tuple[Path, ...]


def resolve(uri: str, folder: Path, package_dirs: Sequence[Path]) -> Path:
    """The file a mesh ``uri`` of a description file in ``folder`` names (see the module docstring).

    Raises
    ------
    InvalidMesh
        No candidate exists (the message lists where it looked).
    """
    text = uri.strip().removeprefix("file://")
    bases = [folder, *folder.parents, *(Path(p) for p in package_dirs)]
    for scheme in ("package://", "model://"):
        if text.startswith(scheme):
            name, _, rest = text.removeprefix(scheme).partition("/")
            tried = [base / name / rest for base in bases] + [base / rest for base in bases if base.name == name]
            break
    else:
        path = Path(text)
        tried = [path] if path.is_absolute() else [folder / path]
    for candidate in tried:
        if candidate.is_file():
            return candidate
    where = ", ".join(str(p) for p in dict.fromkeys(tried[:4]))
    raise InvalidMesh(f"mesh {uri!r} not found (looked at {where}); pass its package's parent folder as a package dir")


def read_mesh_file(path: Path, scale: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Vertices (scaled per axis by ``scale``) and faces of a mesh file, nothing merged or reordered.

    A plain OBJ file is read without importing trimesh (:func:`~egws.plain_obj.read_plain_obj`, the same arrays).
    """
    if path.suffix.lower() == ".obj":
        plain = read_plain_obj(path)
        if plain is not None:
            return plain[0] * scale, plain[1]
    import trimesh

    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exn:  # trimesh raises many unrelated types for a bad file
        raise InvalidMesh(f"cannot read mesh {path}: {exn}") from exn
    if not isinstance(loaded, trimesh.Trimesh):
        raise InvalidMesh(f"{path} holds no triangle mesh (got {type(loaded).__name__})")
    return np.asarray(loaded.vertices, dtype=float) * scale, np.asarray(loaded.faces, dtype=np.int64)


def primitive(kind: str, size: ArrayLike) -> tuple[FloatArray, np.ndarray]:
    """A closed primitive about its own origin.

    ``box`` takes its edge lengths, ``sphere`` its radius, ``cylinder`` and ``capsule`` radius and length along z [m].
    """
    import trimesh

    size = np.asarray(size, dtype=float).reshape(-1)
    if kind == "box":
        mesh = trimesh.creation.box(extents=size)
    elif kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=float(size[0]))
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=float(size[0]), height=float(size[1]), sections=PRIMITIVE_SECTIONS)
    elif kind == "capsule":
        count = [PRIMITIVE_SECTIONS, PRIMITIVE_SECTIONS]
        mesh = trimesh.creation.capsule(radius=float(size[0]), height=float(size[1]), count=count)
    else:
        raise InvalidMesh(f"collision geometry {kind!r} is not read; use box, sphere, cylinder, capsule or a mesh")
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


def placed(part: tuple[FloatArray, np.ndarray], transform: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """A part moved by a (4, 4) homogeneous transform."""
    vertices, faces = part
    return vertices @ transform[:3, :3].T + transform[:3, 3], faces


def pose_matrix(rotation: FloatArray, translation: ArrayLike) -> FloatArray:
    """The (4, 4) transform of a (3, 3) rotation and a translation [m]."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def rpy_matrix(rpy: ArrayLike) -> FloatArray:
    r"""URDF/SDF roll-pitch-yaw [rad]: :math:`R = R_z(y) R_y(p) R_x(r)` (fixed axes x, y, z)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_euler("xyz", rpy).as_matrix())


def combine(items: Sequence[tuple[float, FloatArray, FloatArray | None]]) -> Inertial | None:
    """Inertial elements ``(mass [kg], centre [m], inertia about it [kg*m^2] or None)`` combined (module docstring).

    The inertia is None when any element lacks one.
    """
    items = [item for item in items if item[0] > 0.0]
    if not items:
        return None
    mass = float(sum(m for m, _, _ in items))
    center = sum(m * np.asarray(c) for m, c, _ in items) / mass
    if any(i is None for _, _, i in items):
        return Inertial(mass, np.asarray(center, dtype=float), None)
    tensor = np.zeros((3, 3))
    for m, c, i in items:
        d = np.asarray(c) - center
        tensor += np.asarray(i) + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return Inertial(mass, np.asarray(center, dtype=float), tensor)


def _urdf_geometry(geometry: Any, folder: Path, package_dirs: Sequence[Path], files: list[Path]) -> Any:
    if geometry.mesh is not None:
        path = resolve(geometry.mesh.filename, folder, package_dirs)
        files.append(path)
        scale = np.ones(3) if geometry.mesh.scale is None else np.broadcast_to(geometry.mesh.scale, (3,))
        return read_mesh_file(path, np.asarray(scale, dtype=float))
    if geometry.box is not None:
        return primitive("box", geometry.box.size)
    if geometry.sphere is not None:
        return primitive("sphere", [geometry.sphere.radius])
    if geometry.cylinder is not None:
        return primitive("cylinder", [geometry.cylinder.radius, geometry.cylinder.length])
    raise InvalidMesh("a URDF collision has no geometry")


def read_urdf(path: Path, package_dirs: Sequence[Path]) -> Description:
    """The collision geometry and inertials of every link of a URDF, at the zero configuration of its joints."""
    try:
        import yourdfpy
    except ImportError as exn:
        raise InvalidMesh(f"reading {path.name} needs yourdfpy: install the extra egws[meshes]") from exn
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    except Exception as exn:  # yourdfpy and lxml raise several types for a bad file
        raise InvalidMesh(f"cannot read URDF {path}: {exn}") from exn
    parts: list[tuple[FloatArray, np.ndarray]] = []
    files: list[Path] = []
    inertials: list[tuple[float, FloatArray, FloatArray | None]] = []
    for link in urdf.robot.links:
        frame = np.asarray(urdf.get_transform(link.name), dtype=float)
        for collision in link.collisions:
            origin = np.eye(4) if collision.origin is None else np.asarray(collision.origin, dtype=float)
            part = _urdf_geometry(collision.geometry, path.parent, package_dirs, files)
            parts.append(placed(part, frame @ origin))
        inertial = link.inertial
        if inertial is not None and inertial.mass:
            origin = frame @ (np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float))
            rotation = origin[:3, :3]
            tensor = None if inertial.inertia is None else rotation @ np.asarray(inertial.inertia) @ rotation.T
            inertials.append((float(inertial.mass), origin[:3, 3], tensor))
    return Description("urdf", tuple(parts), combine(inertials), tuple(files))


def _floats(text: str | None, count: int, default: Sequence[float], what: str) -> FloatArray:
    if text is None or not text.strip():
        return np.asarray(default, dtype=float)
    try:
        values = np.asarray([float(x) for x in text.split()], dtype=float)
    except ValueError as exn:
        raise InvalidMesh(f"{what} must be {count} numbers, got {text!r}") from exn
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise InvalidMesh(f"{what} must be {count} finite numbers, got {text!r}")
    return values


def _sdf_pose(element: Any, what: str) -> FloatArray:
    pose = element.find("pose")
    if pose is None:
        return np.eye(4)
    if pose.get("relative_to"):
        raise InvalidMesh(f"{what}: <pose relative_to=...> is not read; give poses in the parent's frame")
    values = _floats(pose.text, 6, [0.0] * 6, f"{what} <pose>")
    return pose_matrix(rpy_matrix(values[3:]), values[:3])


def _sdf_geometry(element: Any, folder: Path, package_dirs: Sequence[Path], files: list[Path], what: str) -> Any:
    geometry = element.find("geometry")
    shape = None if geometry is None else next(iter(geometry), None)
    if shape is None:
        raise InvalidMesh(f"{what} has no <geometry>")
    if shape.tag == "mesh":
        path = resolve(shape.findtext("uri", ""), folder, package_dirs)
        files.append(path)
        return read_mesh_file(path, _floats(shape.findtext("scale"), 3, [1.0] * 3, f"{what} <scale>"))
    if shape.tag == "box":
        return primitive("box", _floats(shape.findtext("size"), 3, [1.0] * 3, f"{what} <size>"))
    radius = float(_floats(shape.findtext("radius"), 1, [0.5], f"{what} <radius>")[0])
    if shape.tag == "sphere":
        return primitive("sphere", [radius])
    if shape.tag in ("cylinder", "capsule"):
        return primitive(shape.tag, [radius, float(_floats(shape.findtext("length"), 1, [1.0], f"{what} <length>")[0])])
    return primitive(shape.tag, [])


def _sdf_inertial(link: Any, frame: FloatArray, what: str) -> tuple[float, FloatArray, FloatArray | None] | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    mass = float(_floats(inertial.findtext("mass"), 1, [1.0], f"{what} <mass>")[0])
    origin = frame @ _sdf_pose(inertial, f"{what} <inertial>")
    moments = inertial.find("inertia")
    if moments is None:
        return mass, origin[:3, 3], None
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    xx, xy, xz, yy, yz, zz = (float(_floats(moments.findtext(n), 1, [0.0], f"{what} <{n}>")[0]) for n in names)
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return mass, origin[:3, 3], origin[:3, :3] @ tensor @ origin[:3, :3].T


def read_sdf(path: Path, package_dirs: Sequence[Path]) -> Description:
    """The collision geometry and inertials of the first ``<model>`` of an SDF file (its links in the model frame)."""
    root = parse_xml(path, "sdf")
    model = root.find("model")
    if model is None:
        model = root.find("world/model")
    if model is None:
        raise InvalidMesh(f"{path}: no <model> in the SDF file")
    if model.find("include") is not None or model.find("model") is not None:
        raise InvalidMesh(f"{path}: nested <model> and <include> are not read; give the object's own SDF")
    parts: list[tuple[FloatArray, np.ndarray]] = []
    files: list[Path] = []
    inertials: list[tuple[float, FloatArray, FloatArray | None]] = []
    for link in model.findall("link"):
        what = f"{path.name}: link {link.get('name')!r}"
        frame = _sdf_pose(link, what)
        for collision in link.findall("collision"):
            part = _sdf_geometry(collision, path.parent, package_dirs, files, what)
            parts.append(placed(part, frame @ _sdf_pose(collision, what)))
        inertial = _sdf_inertial(link, frame, what)
        if inertial is not None:
            inertials.append(inertial)
    return Description("sdf", tuple(parts), combine(inertials), tuple(files))


def parse_xml(path: Path, root_tag: str) -> Any:
    """The root element of an XML file, which must be ``<root_tag>``."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exn:
        raise InvalidMesh(f"cannot read {path}: {exn}") from exn
    if root.tag != root_tag:
        raise InvalidMesh(f"{path}: expected a <{root_tag}> file, got <{root.tag}>")
    return root


def read_description(path: Path, package_dirs: Sequence[Path] = ()) -> Description:
    """Read a description file by its suffix (:data:`DESCRIPTION_READERS`); see the module docstring.

    Raises
    ------
    InvalidMesh
        The file cannot be read, names a mesh that is not found, uses an element that is not read, or has no
        collision geometry.
    """
    from .object_mjcf import read_mjcf

    readers: dict[str, Callable[[Path, Sequence[Path]], Description]] = {
        ".urdf": read_urdf,
        ".sdf": read_sdf,
        ".xml": read_mjcf,
    }
    description = readers[path.suffix.lower()](path, package_dirs)
    if not description.parts:
        raise InvalidMesh(f"{path}: no collision geometry")
    return description


#: Suffixes of the description files :func:`read_description` reads.
DESCRIPTION_SUFFIXES = (".urdf", ".sdf", ".xml")
