r"""The Franka Panda hand of example-robot-data: a parallel-jaw gripper with two prismatic fingers.

example-robot-data ships the Panda arm with its hand (``panda_description/urdf/panda.urdf``). egws takes the
hand's subtree (root link ``panda_hand``, its two fingers and the ``panda_hand_tcp`` frame), drops the arm, and
adds what a grasp analysis needs and the URDF lacks:

- tip frames ``panda_leftfinger_tip`` and ``panda_rightfinger_tip`` at the centre of each rubber pad's gripping
  face (the URDF has none, so the raw file gives "no frame name ends in '_tip'");
- a contact patch on each pad: six small spheres (radius :data:`PAD_RADIUS`) on links of their own, in two rows
  (:data:`PAD_ROWS`, near the pad's top and bottom edges) of three (:data:`PAD_COLUMNS`: both sides and the
  middle), standing :data:`PAD_PROUD` proud of the pad's face, whose own collision box is kept. egws's closing
  reports one contact per touching link, and two point contacts (one per jaw) can never hold an object: it spins
  about the line through them. The patch makes a flat pad touch a flat face at six points, and a cylinder
  standing between the jaws along its middle column (two points per jaw).

Joints.  ``panda_finger_joint1`` (left finger, along +y of ``panda_hand``) and ``panda_finger_joint2`` (right,
along -y) travel 0 .. 0.04 m each, 0 closed; the URDF couples the second to the first (``<mimic>``) and egws
loads them as two independent joints. Their URDF effort, 100 N, bounds each finger's force: for a prismatic joint
the "torque" :math:`\tau = J^T f` is a force [N]. Under the paper's force model every contact of a pad gets the
whole 100 N as its own bound (eq. 4; the L1 grasp wrench space then bounds the sum of the normal forces, not each
one); the coupled model (``force_model="coupled"``) makes the contacts of a pad share their finger's 100 N, with
both fingers pushing at once.

Frames.  The palm frame is ``panda_hand``: its z axis points along the fingers, out of the hand (the approach
direction), y across the jaws. Its preshapes are ``parallel``, the generic ``close`` (the same jaws closing from
0.04 m) and ``flexion``, which opens the jaws and is not among its default preshapes.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from ..exceptions import InvalidHand
from .model import Hand
from .preshape import FingerClosing, Preshape, PreshapeFactory
from .torque import TorqueLimits
from .urdf import example_robot_data_dir, example_robot_data_file

__all__ = [
    "PANDA_DEFAULT_PRESHAPES",
    "PANDA_FINGER_JOINTS",
    "PANDA_PALM_FRAME",
    "PANDA_PRESHAPES",
    "PANDA_TIP_FRAMES",
    "panda_hand",
    "panda_hand_urdf",
    "panda_parallel",
    "panda_urdf_path",
]

#: The Panda's hand link: egws's palm frame (z along the fingers, y across the jaws).
PANDA_PALM_FRAME = "panda_hand"

#: The finger joints (left, right), prismatic, 0 .. 0.04 m, 0 closed.
PANDA_FINGER_JOINTS: tuple[str, str] = ("panda_finger_joint1", "panda_finger_joint2")

#: The tip frames egws adds, one per finger (left, right).
PANDA_TIP_FRAMES: tuple[str, str] = ("panda_leftfinger_tip", "panda_rightfinger_tip")

#: The pad's gripping face in its finger link's frame: centre height z [m], half-width (x) and half-height (z) [m],
#: and the face's offset y [m] (on the left finger; mirrored on the right). From the URDF's rubber-tip box:
#: centre (0, 7.58, 45.25) mm, size 17.5 x 15.2 x 18.5 mm.
PAD_CENTER_Z = 0.04525
PAD_HALF_X = 0.00875
PAD_HALF_Z = 0.00925
PAD_FACE_Y = 0.00758 - 0.0076
#: Contact spheres of a pad: radius [m], how far they stand proud of the face [m] (more than the closing
#: tolerance, so that the pad's box never touches first) and their inset from the pad's edges [m].
PAD_RADIUS = 0.001
PAD_PROUD = 0.0005
PAD_INSET = 0.0015
#: Rows (z, top and bottom) and columns (x, sides and middle) of the contact spheres, in pad half-sizes less the inset.
PAD_ROWS = (1.0, -1.0)
PAD_COLUMNS = (-1.0, 0.0, 1.0)

_PANDA_URDF = "example-robot-data/robots/panda_description/urdf/panda.urdf"
_HAND_LINKS = ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger")
_FINGERS = (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0))  # link, side of its pad's outward y


def panda_urdf_path() -> Path:
    """Return the path of the Panda arm-and-hand URDF of example-robot-data.

    Raises
    ------
    FileNotFoundError
        When example-robot-data is not installed or the URDF is missing.
    """
    return example_robot_data_file(_PANDA_URDF, "Panda URDF")


def panda_hand_urdf(source: str | Path | None = None) -> str:
    """The URDF text of the Panda hand alone, with tip frames and pad contact links (see the module docstring).

    Parameters
    ----------
    source
        The Panda URDF to cut the hand from; default :func:`panda_urdf_path`.

    Returns
    -------
    str
        The hand's URDF (robot name ``panda_hand``); mesh URIs stay ``package://example-robot-data/...``.

    Raises
    ------
    InvalidHand
        The source cannot be parsed or lacks a link of the hand.
    """
    path = panda_urdf_path() if source is None else Path(source)
    try:
        robot = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exn:
        raise InvalidHand(f"cannot read the Panda URDF {path}: {exn}") from exn
    links = {el.get("name") for el in robot.findall("link")}
    missing = [name for name in _HAND_LINKS if name not in links]
    if missing:
        raise InvalidHand(f"{path} is not the Panda URDF: it lacks the link(s) {', '.join(missing)}")
    _keep_hand_links(robot)
    robot.set("name", "panda_hand")
    for link, side in _FINGERS:
        _add_pads(robot, link, side)
    return ET.tostring(robot, encoding="unicode")


def _keep_hand_links(robot: ET.Element) -> None:
    """Drop (in place) every link but the hand's and every joint not between two of them; unmimic the jaws."""
    for el in list(robot):
        if el.tag == "link" and el.get("name") not in _HAND_LINKS:
            robot.remove(el)
        elif el.tag == "joint":
            ends = (el.find("parent"), el.find("child"))
            mimic = el.find("mimic")
            if any(end is None or end.get("link") not in _HAND_LINKS for end in ends):
                robot.remove(el)
            elif mimic is not None:
                el.remove(mimic)


def _add_pads(robot: ET.Element, link: str, side: float) -> None:
    """Add the tip frame and the pad contact spheres of one jaw (``side`` +1 left, -1 right) as fixed links."""
    _add_fixed_link(robot, link, f"{link}_tip", (0.0, side * PAD_FACE_Y, PAD_CENTER_Z), None)
    y = side * (PAD_FACE_Y + PAD_RADIUS - PAD_PROUD)  # sphere centre: its surface PAD_PROUD beyond the face
    points = [(sx, sz) for sz in PAD_ROWS for sx in PAD_COLUMNS]
    for k, (sx, sz) in enumerate(points):
        xyz = (sx * (PAD_HALF_X - PAD_INSET), y, PAD_CENTER_Z + sz * (PAD_HALF_Z - PAD_INSET))
        _add_fixed_link(robot, link, f"{link}_pad{k}", xyz, PAD_RADIUS)


def panda_parallel(hand: Hand) -> Preshape:
    """The parallel-jaw grasp: both jaws start open (0.04 m each) and close toward each other at one rate."""
    del hand  # the same for every Panda hand
    return Preshape(
        name="parallel",
        spread=None,
        start=dict.fromkeys(PANDA_FINGER_JOINTS, 0.04),
        closing=tuple(
            FingerClosing(tip.removesuffix("_tip"), (joint,), (-1.0,))
            for tip, joint in zip(PANDA_TIP_FRAMES, PANDA_FINGER_JOINTS, strict=True)
        ),
        description="both jaws open, then close toward each other until each touches",
    )


#: The preshapes a Panda hand knows besides ``"flexion"`` and ``"close"``.
PANDA_PRESHAPES: dict[str, PreshapeFactory] = {"parallel": panda_parallel}

#: The Panda's default preshapes (:attr:`Hand.default_preshapes`): those that close the jaws (``flexion`` opens
#: them: it drives every joint to its upper limit, 0.04 m, the jaws' open end).
PANDA_DEFAULT_PRESHAPES: tuple[str, ...] = ("parallel", "close")


def panda_hand(torque_limits: TorqueLimits = None) -> Hand:
    """Load the Franka Panda hand of example-robot-data (two prismatic fingers, URDF effort 100 N each).

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`, in newtons for these prismatic joints; default the URDF's 100 N.

    Returns
    -------
    Hand
        Palm frame :data:`PANDA_PALM_FRAME`, fingers ``panda_leftfinger`` and ``panda_rightfinger`` ending at
        :data:`PANDA_TIP_FRAMES`, preshapes ``parallel`` and ``flexion``. Its URDF (:attr:`Hand.urdf_path`) is the
        text of :func:`panda_hand_urdf`, written once to egws's cache directory.

    Raises
    ------
    FileNotFoundError
        example-robot-data is not installed.
    InvalidHand
        Its Panda URDF cannot be read.
    """
    path = _cached(panda_hand_urdf(), "panda_hand")
    return Hand.from_urdf(
        path,
        torque_limits,
        package_dirs=[example_robot_data_dir()],
        tip_frames=PANDA_TIP_FRAMES,
        palm_frame=PANDA_PALM_FRAME,
        name="panda_hand",
        preshapes=PANDA_PRESHAPES,
        default_preshapes=PANDA_DEFAULT_PRESHAPES,
    )


def _add_fixed_link(robot: ET.Element, parent: str, name: str, xyz: tuple[float, ...], radius: float | None) -> None:
    """Append a link fixed to ``parent`` at ``xyz`` [m], with a collision sphere of ``radius`` [m] if given."""
    link = ET.SubElement(robot, "link", name=name)
    if radius is not None:
        collision = ET.SubElement(link, "collision")
        ET.SubElement(ET.SubElement(collision, "geometry"), "sphere", radius=f"{radius:.6g}")
    joint = ET.SubElement(robot, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(joint, "origin", xyz=" ".join(f"{v:.6g}" for v in xyz), rpy="0 0 0")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)


def _cached(text: str, stem: str) -> Path:
    """Write ``text`` once to ``<cache>/egws/<stem>-<hash>.urdf`` and return the path.

    The cache is ``$XDG_CACHE_HOME`` (default ``~/.cache``), or the temporary directory when that cannot be
    written; the file is written to a temporary name and renamed, so concurrent loaders never read half a file.
    """
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    for base in (Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")), Path(tempfile.gettempdir())):
        path = base / "egws" / f"{stem}-{digest}.urdf"
        if path.is_file() and path.read_text() == text:
            return path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".tmp", delete=False) as handle:
                handle.write(text)
            os.replace(handle.name, path)
        except OSError:
            continue
        return path
    raise InvalidHand("cannot write the Panda hand's URDF to the cache directory or the temporary directory")
