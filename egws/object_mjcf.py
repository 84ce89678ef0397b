r"""MJCF object files: the collision geoms of the ``<worldbody>`` bodies, their meshes, scales, poses and inertials.

Read with :mod:`xml.etree` (MuJoCo itself is only an optional extra): ``<compiler angle meshdir assetdir
eulerseq>``, ``<asset><mesh name file scale>``, ``<default>`` classes (nested, inherited, selected by ``class`` and
``childclass``), nested ``<body pos quat euler axisangle xyaxes zaxis>``, their ``<inertial pos quat mass
diaginertia fullinertia>`` and ``<geom>`` of type mesh, box, sphere, cylinder, capsule. A geom with ``contype`` and
``conaffinity`` both 0 is visual only and skipped. MJCF sizes are half sizes: a box's three half edges, a
cylinder's or capsule's radius and half length. Mass comes only from explicit ``mass`` attributes (an inertial's,
or a geom's, at the geom's position); a ``density`` is not turned into a mass.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from .arrays import FloatArray
from .exceptions import InvalidMesh
from .object_files import Description, combine, parse_xml, placed, pose_matrix, primitive, read_mesh_file, resolve


def _numbers(attrs: dict[str, str], key: str, count: int, default: Sequence[float] | None = None) -> FloatArray:
    text = attrs.get(key)
    if text is None:
        if default is None:
            raise InvalidMesh(f"MJCF attribute {key!r} is missing")
        return np.asarray(default, dtype=float)
    try:
        values = np.asarray([float(x) for x in text.split()], dtype=float)
    except ValueError as exn:
        raise InvalidMesh(f"MJCF attribute {key}={text!r} must be numbers") from exn
    if len(values) < count or not np.all(np.isfinite(values)):
        raise InvalidMesh(f"MJCF attribute {key}={text!r} must be {count} finite numbers")
    return values


class _Compiler:
    """The ``<compiler>`` settings that change how poses and mesh paths read."""

    def __init__(self, root: Any, folder: Path) -> None:
        compiler = root.find("compiler")
        attrs = {} if compiler is None else compiler.attrib
        self.degrees = attrs.get("angle", "degree") == "degree"
        seq = attrs.get("eulerseq", "xyz")
        self.eulerseq = seq.swapcase()  # MuJoCo's lower case rotates with the frame: scipy's upper case
        self.meshdir = folder / attrs.get("meshdir", attrs.get("assetdir", ""))

    def rotation(self, attrs: dict[str, str]) -> FloatArray:
        """Rotation matrix of an element's orientation attribute (identity when it has none)."""
        if "quat" in attrs:
            w, x, y, z = _numbers(attrs, "quat", 4)[:4]
            return np.asarray(Rotation.from_quat([x, y, z, w]).as_matrix())
        if "euler" in attrs:
            angles = _numbers(attrs, "euler", 3)[:3]
            return np.asarray(Rotation.from_euler(self.eulerseq, angles, self.degrees).as_matrix())
        if "axisangle" in attrs:
            axis_angle = _numbers(attrs, "axisangle", 4)
            angle = np.radians(axis_angle[3]) if self.degrees else axis_angle[3]
            axis = axis_angle[:3] / np.linalg.norm(axis_angle[:3])
            return np.asarray(Rotation.from_rotvec(angle * axis).as_matrix())
        if "xyaxes" in attrs:
            v = _numbers(attrs, "xyaxes", 6)
            x = v[:3] / np.linalg.norm(v[:3])
            y = v[3:6] - (v[3:6] @ x) * x
            y /= np.linalg.norm(y)
            return np.column_stack([x, y, np.cross(x, y)])
        if "zaxis" in attrs:
            z = _numbers(attrs, "zaxis", 3)[:3]
            rotation, _ = Rotation.align_vectors([z / np.linalg.norm(z)], [[0.0, 0.0, 1.0]])
            return np.asarray(rotation.as_matrix())
        return np.eye(3)

    def pose(self, attrs: dict[str, str]) -> FloatArray:
        """The (4, 4) pose of an element in its parent's frame."""
        return pose_matrix(self.rotation(attrs), _numbers(attrs, "pos", 3, [0.0, 0.0, 0.0])[:3])


def _defaults(root: Any) -> dict[str, dict[str, str]]:
    """Geom attributes of every ``<default>`` class, each inheriting its parents' (the top class is ``main``)."""
    out: dict[str, dict[str, str]] = {}

    def visit(element: Any, inherited: dict[str, str]) -> None:
        name = element.get("class", "main")
        geom = element.find("geom")
        attrs = {**inherited, **({} if geom is None else geom.attrib)}
        out[name] = attrs
        for child in element.findall("default"):
            visit(child, attrs)

    for top in root.findall("default"):
        visit(top, {})
    return out


class _Reader:
    """Walks the ``<worldbody>`` tree, collecting collision parts and inertials in the world frame."""

    def __init__(self, path: Path, package_dirs: Sequence[Path]) -> None:
        self.root = parse_xml(path, "mujoco")
        if self.root.find(".//include") is not None:
            raise InvalidMesh(f"{path}: MJCF <include> is not read; give the file that holds the object's bodies")
        self.path = path
        self.compiler = _Compiler(self.root, path.parent)
        self.defaults = _defaults(self.root)
        self.meshes = {m.get("name") or Path(m.get("file", "")).stem: m.attrib for m in self.root.findall("asset/mesh")}
        self.package_dirs = package_dirs
        self.parts: list[tuple[FloatArray, np.ndarray]] = []
        self.inertials: list[tuple[float, FloatArray, FloatArray | None]] = []
        self.files: list[Path] = []

    def body(self, element: Any, frame: FloatArray, childclass: str) -> None:
        childclass = element.get("childclass", childclass)
        inertial = element.find("inertial")
        if inertial is not None and "mass" in inertial.attrib:
            self._inertial(inertial.attrib, frame)
        for geom in element.findall("geom"):
            attrs = {**self.defaults.get(geom.get("class", childclass), {}), **geom.attrib}
            if attrs.get("contype", "1") == "0" and attrs.get("conaffinity", "1") == "0":
                continue
            pose = frame @ self.compiler.pose(attrs)
            self.parts.append(placed(self._geometry(attrs), pose))
            if inertial is None and "mass" in attrs:
                self.inertials.append((float(_numbers(attrs, "mass", 1)[0]), pose[:3, 3], None))
        for child in element.findall("body"):
            self.body(child, frame @ self.compiler.pose(child.attrib), childclass)

    def _inertial(self, attrs: dict[str, str], frame: FloatArray) -> None:
        pose = frame @ self.compiler.pose(attrs)
        if "fullinertia" in attrs:
            xx, yy, zz, xy, xz, yz = _numbers(attrs, "fullinertia", 6)[:6]
            tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        elif "diaginertia" in attrs:
            tensor = np.diag(_numbers(attrs, "diaginertia", 3)[:3])
        else:
            tensor = None
        rotated = None if tensor is None else pose[:3, :3] @ tensor @ pose[:3, :3].T
        self.inertials.append((float(_numbers(attrs, "mass", 1)[0]), pose[:3, 3], rotated))

    def _geometry(self, attrs: dict[str, str]) -> tuple[FloatArray, np.ndarray]:
        if "fromto" in attrs:
            raise InvalidMesh(f"{self.path.name}: geom fromto is not read; give pos, an orientation and size")
        kind = attrs.get("type", "mesh" if "mesh" in attrs else "sphere")
        if kind == "mesh":
            name = attrs.get("mesh", "")
            if name not in self.meshes:
                raise InvalidMesh(f"{self.path.name}: geom names mesh {name!r}, not in <asset> ({sorted(self.meshes)})")
            asset = self.meshes[name]
            path = resolve(str(self.compiler.meshdir / asset.get("file", "")), self.path.parent, self.package_dirs)
            self.files.append(path)
            return read_mesh_file(path, _numbers(asset, "scale", 3, [1.0, 1.0, 1.0])[:3])
        size = _numbers(attrs, "size", 1, [0.0, 0.0, 0.0])
        if kind == "box":
            return primitive("box", 2.0 * size[:3])
        if kind in ("cylinder", "capsule"):
            return primitive(kind, [size[0], 2.0 * size[1]])
        return primitive(kind, size[:1])


def read_mjcf(path: Path, package_dirs: Sequence[Path]) -> Description:
    """The collision geoms and inertials of an MJCF file's ``<worldbody>``, in the world frame (module docstring)."""
    reader = _Reader(path, package_dirs)
    world = reader.root.find("worldbody")
    if world is None:
        raise InvalidMesh(f"{path}: no <worldbody> in the MJCF file")
    reader.body(world, np.eye(4), "main")
    return Description("mjcf", tuple(reader.parts), combine(reader.inertials), tuple(reader.files))
