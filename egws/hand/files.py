"""A URDF file's text made loadable: every mesh path resolved to a file, and the hand's subtree cut from an arm.

Pinocchio resolves ``package://NAME/...`` only in the package directories it is given and a mesh named relative
to the URDF not at all when the text is parsed from a string. :func:`prepared_urdf` rewrites every ``<mesh
filename>`` to an absolute path first (:func:`resolve_mesh`), and with ``hand_root`` keeps only the links that hang
from that link (:func:`cut_subtree`): the arm joints above it are dropped, never loaded, never fingers.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import InvalidHand, LinkNotFound

__all__ = ["HandSource", "NotXml", "cut_subtree", "package_roots", "prepared_urdf", "resolve_mesh"]


class NotXml(InvalidHand):
    """A URDF file that is not well-formed XML (the loader then quotes urdfdom's own error)."""


#: Suffixes of MJCF (MuJoCo XML) hand files; any other file is read as a URDF.
MJCF_SUFFIXES = (".xml", ".mjcf")


@dataclass(frozen=True)
class HandSource:
    """The file a hand was loaded from and how it was read, so that others read it again the same way.

    The MuJoCo model of :mod:`egws.simulate` and the viewer's visual geometry read the file with these settings,
    so that a hand cut at ``hand_root`` or found through ``package_dirs`` is the same hand everywhere.

    Attributes
    ----------
    path
        The hand file.
    format
        ``"urdf"`` or ``"mjcf"``.
    package_dirs
        The folders searched first for ``package://`` URIs (URDF).
    hand_root
        The link (URDF) or body (MJCF) the hand was cut at; None for the whole file.
    """

    path: Path
    format: str
    package_dirs: tuple[str, ...] = ()
    hand_root: str | None = None

    @staticmethod
    def of_file(path: str | Path, package_dirs: Iterable[str | Path] = (), hand_root: str | None = None) -> HandSource:
        """The source of a hand file, its format told by its suffix (:data:`MJCF_SUFFIXES`: MJCF, else URDF)."""
        path = Path(path)
        kind = "mjcf" if path.suffix.lower() in MJCF_SUFFIXES else "urdf"
        return HandSource(path, kind, tuple(str(d) for d in package_dirs), hand_root)

    def urdf_text(self, *, visual: bool = False) -> str:
        """The URDF's text as the hand was loaded (:func:`prepared_urdf`); InvalidHand for an MJCF source."""
        if self.format != "urdf":
            raise InvalidHand(f"{self.path} is an MJCF file, not a URDF")
        return prepared_urdf(self.path, self.package_dirs, self.hand_root, visual=visual)


_PACKAGE = "package://"
_FILE = "file://"


def package_roots(urdf: Path, package_dirs: Sequence[str | Path]) -> tuple[Path, ...]:
    """Where ``package://`` URIs are looked up: ``package_dirs``, then the URDF's folder and each of its parents."""
    folder = urdf.resolve().parent
    return (*(Path(d) for d in package_dirs), folder, *folder.parents)


def resolve_mesh(filename: str, urdf: Path, roots: Sequence[Path]) -> Path | None:
    """The file a URDF ``<mesh filename>`` names, or None when it is nowhere.

    ``package://NAME/REST`` is ``ROOT/NAME/REST`` or, for a root that is the package itself (its folder is called
    ``NAME``), ``ROOT/REST``, for the first root of ``roots`` that has it; ``file://PATH`` and an absolute path are
    that path; any other name is relative to the URDF's folder.
    """
    if filename.startswith(_PACKAGE):
        name, _, rest = filename[len(_PACKAGE) :].partition("/")
        for root in roots:
            for candidate in (root / name / rest, root / rest if root.name == name else None):
                if candidate is not None and candidate.is_file():
                    return candidate.resolve()
        return None
    path = Path(filename.removeprefix(_FILE))
    path = path if path.is_absolute() else urdf.resolve().parent / path
    return path.resolve() if path.is_file() else None


def _resolve_meshes(robot: ET.Element, urdf: Path, package_dirs: Sequence[str | Path], kind: str) -> None:
    """Rewrite every mesh of the ``kind`` elements (``collision``, ``visual``) to its absolute path, in place."""
    roots = package_roots(urdf, package_dirs)
    for link in robot.findall("link"):
        for mesh in link.findall(f"{kind}/geometry/mesh"):
            filename = (mesh.get("filename") or "").strip()
            found = resolve_mesh(filename, urdf, roots)
            if found is None:
                hint = (
                    "pass the folder that holds that package as package_dirs (--package-dir DIR)"
                    if filename.startswith(_PACKAGE)
                    else f"it is looked for relative to {urdf.resolve().parent}"
                )
                raise InvalidHand(
                    f"mesh {filename!r} of link {link.get('name')!r} in {urdf} not found; looked in "
                    f"{', '.join(str(r) for r in roots[:4])}{' ...' if len(roots) > 4 else ''}; {hint}"
                )
            mesh.set("filename", str(found))


def _subtree(robot: ET.Element, root: str) -> set[str]:
    """The links of ``root``'s subtree (``root`` included), following the joints from parent to child."""
    children: dict[str, list[str]] = {}
    for joint in robot.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link") or "", []).append(child.get("link") or "")
    kept: set[str] = set()
    stack = [root]
    while stack:
        link = stack.pop()
        if link not in kept:
            kept.add(link)
            stack.extend(children.get(link, []))
    return kept


def _check_parents(robot: ET.Element, urdf: Path) -> None:
    """InvalidHand for a link that is the child of several joints (a URDF is a tree; urdfdom keeps the last)."""
    parents: dict[str, list[str]] = {}
    for joint in robot.findall("joint"):
        child = joint.find("child")
        if child is not None:
            parents.setdefault(child.get("link") or "", []).append(joint.get("name") or "?")
    for link, joints in parents.items():
        if len(joints) > 1:
            raise InvalidHand(
                f"link {link!r} of {urdf} is the child of joints {', '.join(joints)}: a URDF is a tree, every "
                "link has one parent joint (a closed loop cannot be a hand's kinematics)"
            )


def _inside(joint: ET.Element, links: set[str]) -> bool:
    """Whether both ends of a joint are among ``links``."""
    ends = [joint.find("parent"), joint.find("child")]
    return all(end is not None and end.get("link") in links for end in ends)


def cut_subtree(robot: ET.Element, root: str) -> None:
    """Keep only link ``root`` and the links below it, with the joints between them (in place).

    Joints whose parent or child is dropped go too, and so do ``<mimic>`` tags naming a dropped joint and the
    ``<transmission>`` and ``<gazebo>`` elements, which may name dropped joints.

    Raises
    ------
    LinkNotFound
        ``root`` is not a link of the URDF (the message lists the links).
    """
    links = [el.get("name") or "" for el in robot.findall("link")]
    if root not in links:
        raise LinkNotFound(root, links, kind="link")
    kept = _subtree(robot, root)
    for el in list(robot):
        dropped_link = el.tag == "link" and el.get("name") not in kept
        if dropped_link or el.tag in ("transmission", "gazebo") or el.tag == "joint" and not _inside(el, kept):
            robot.remove(el)
    joints = {el.get("name") for el in robot.findall("joint")}
    for joint in robot.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and mimic.get("joint") not in joints:
            joint.remove(mimic)


def _unknown_efforts_as_zero(robot: ET.Element) -> None:
    """Write ``effort="0"`` where a joint limit gives no finite effort (urdfdom rejects none and ``inf``).

    An effort of 0 is no torque limit: :func:`~egws.hand.torque.resolve_torque_limits` then asks for one by name,
    and an explicit ``torque_limits`` loads the hand.
    """
    for limit in robot.findall("joint/limit"):
        try:
            effort = float(limit.get("effort", "nan"))
        except ValueError:
            effort = math.nan
        if not math.isfinite(effort):
            limit.set("effort", "0")


def prepared_urdf(
    urdf: Path, package_dirs: Iterable[str | Path] = (), hand_root: str | None = None, *, visual: bool = False
) -> str:
    """The URDF's text with every mesh path absolute (:func:`resolve_mesh`), cut at ``hand_root`` if given.

    A joint limit without a finite effort gets ``effort="0"``: no limit, which the hand asks for by name.

    Parameters
    ----------
    urdf
        The URDF file (it exists).
    package_dirs
        Folders searched first for ``package://`` URIs (then the URDF's folder and its parents).
    hand_root
        The link the hand hangs from: only its subtree is kept (:func:`cut_subtree`); None keeps the whole file.
    visual
        Resolve the visual meshes too (default: the collision meshes only; visual meshes are left as written).

    Raises
    ------
    NotXml
        The file is not well-formed XML.
    InvalidHand
        The root element is not ``<robot>``, or a mesh is not found (the message says where it looked
        and what to pass).
    LinkNotFound
        ``hand_root`` is not a link.
    """
    try:
        robot = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as exn:
        raise NotXml(f"cannot parse URDF {urdf}: {exn}") from exn
    if robot.tag != "robot":
        raise InvalidHand(f"cannot parse URDF {urdf}: its root element is <{robot.tag}>, not <robot>")
    _check_parents(robot, urdf)
    if hand_root is not None:
        cut_subtree(robot, hand_root)
    _unknown_efforts_as_zero(robot)
    dirs = list(package_dirs)
    for kind in ("collision", "visual") if visual else ("collision",):
        _resolve_meshes(robot, urdf, dirs, kind)
    return ET.tostring(robot, encoding="unicode")
