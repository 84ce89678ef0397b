r"""MJCF files flattened for Pinocchio's parser: includes inlined, asset folders absolute, no free joint, one subtree.

Pinocchio 4.1 parses MJCF bodies, joints and collision geometry, but not ``<include>`` nor a ``meshdir`` relative to
a file it reads from elsewhere; :func:`flattened_mjcf` writes what it can read. Elements egws cannot model
(:data:`UNSUPPORTED`) and bodies with several joints are refused with one line.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

from ..exceptions import InvalidHand, LinkNotFound

__all__ = ["UNSUPPORTED", "bodies", "flattened_mjcf"]

_MAX_INCLUDE_DEPTH = 20


def _parse(path: Path) -> ET.Element:
    """The root element of an XML file; InvalidHand on a parse error."""
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exn:
        raise InvalidHand(f"cannot parse MJCF {path}: {exn}") from exn


def _inline_includes(element: ET.Element, folder: Path, depth: int = 0) -> None:
    """Replace every ``<include file>`` below ``element`` by the children of that file's root, recursively."""
    for k, child in enumerate(list(element)):
        if child.tag != "include":
            _inline_includes(child, folder, depth)
            continue
        if depth >= _MAX_INCLUDE_DEPTH:
            raise InvalidHand(f"MJCF includes nest deeper than {_MAX_INCLUDE_DEPTH} files (a cycle?)")
        target = folder / (child.get("file") or "")
        if not target.is_file():
            raise InvalidHand(f"MJCF include {child.get('file')!r} not found (looked for {target})")
        included = _parse(target)
        _inline_includes(included, folder, depth + 1)
        element.remove(child)
        for offset, grand in enumerate(list(included)):
            element.insert(k + offset, grand)


def bodies(root: ET.Element) -> Iterator[ET.Element]:
    """Every ``<body>`` of the worldbody, depth first."""
    for world in root.iter("worldbody"):
        yield from world.iter("body")


def _keep_subtree(root: ET.Element, body: str) -> None:
    """Make body ``body`` the worldbody's only child and drop its own joints (it hangs from the world)."""
    found = next((b for b in bodies(root) if b.get("name") == body), None)
    if found is None:
        raise LinkNotFound(body, [b.get("name") or "" for b in bodies(root)], kind="body")
    for world in root.iter("worldbody"):
        for child in list(world):
            world.remove(child)
        world.append(found)
        break
    for joint in [j for j in found if j.tag in ("joint", "freejoint")]:
        found.remove(joint)


#: MJCF elements egws cannot model (deformables, procedural macros, engine plugins), refused by name.
UNSUPPORTED = {
    "flexcomp": "a deformable",
    "flex": "a deformable",
    "composite": "a procedural body",
    "replicate": "a procedural copy",
    "skin": "a deformable's skin",
    "plugin": "an engine plugin",
}


def _check_supported(root: ET.Element, path: Path) -> None:
    """InvalidHand for an element of :data:`UNSUPPORTED`, or a body with several joints (one line each)."""
    for element in root.iter():
        if element.tag in UNSUPPORTED:
            raise InvalidHand(
                f"MJCF {path}: <{element.tag}> ({UNSUPPORTED[element.tag]}) is not supported by egws; remove it "
                "or pass hand_root (--hand-root BODY) to keep a subtree without it"
            )
    for body in bodies(root):
        joints = [j.get("name") or "?" for j in body.findall("joint") if j.get("type") != "free"]
        if len(joints) > 1:
            raise InvalidHand(
                f"MJCF {path}: body {body.get('name')!r} has {len(joints)} joints ({', '.join(joints)}); egws hand "
                "joints must be one per body (split the body, one joint each)"
            )


def _drop_free_joints(root: ET.Element) -> None:
    """Remove the free joints (``<freejoint>``, ``<joint type="free">``) of the worldbody's bodies: a floating base."""
    for world in root.iter("worldbody"):
        for body in world.findall("body"):
            for joint in list(body):
                if joint.tag == "freejoint" or joint.tag == "joint" and joint.get("type") == "free":
                    body.remove(joint)


def flattened_mjcf(path: Path, hand_root: str | None = None) -> ET.Element:
    """The MJCF of ``path`` ready for Pinocchio: includes inlined, asset folders absolute, no free joint.

    ``hand_root`` keeps only that body's subtree, fixed to the world. The keyframes, sensors and contact pairs,
    which may name dropped elements, are removed.

    Raises
    ------
    InvalidHand
        The file or an include cannot be read or is not ``<mujoco>``.
    LinkNotFound
        ``hand_root`` is not a body (``kind="body"``).
    """
    root = _parse(path)
    if root.tag != "mujoco":
        raise InvalidHand(f"cannot parse MJCF {path}: its root element is <{root.tag}>, not <mujoco>")
    folder = path.resolve().parent
    _inline_includes(root, folder)
    compilers = root.findall("compiler") or [ET.Element("compiler")]
    for k, compiler in enumerate(compilers):  # first: Pinocchio reads the assets with the compiler settings seen so far
        if compiler in list(root):
            root.remove(compiler)
        root.insert(k, compiler)
    for compiler in compilers:
        assets = compiler.get("assetdir", "")
        for key in ("meshdir", "texturedir"):
            compiler.set(key, str(folder / compiler.get(key, assets)))
    if hand_root is not None:
        _keep_subtree(root, hand_root)
    _drop_free_joints(root)
    _check_supported(root, path)
    for tag in ("keyframe", "sensor", "contact"):
        for element in root.findall(tag):
            root.remove(element)
    return root
