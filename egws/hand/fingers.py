"""Fingers: the kinematic chains from the palm frame to each tip frame, and frame lookups by name."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import pinocchio as pin

from ..exceptions import InvalidHand, LinkNotFound

__all__ = [
    "DEFAULT_PALM",
    "TIP_SUFFIX",
    "Finger",
    "FingerChains",
    "build_fingers",
    "default_palm_frame",
    "frame_id",
    "leaf_links",
    "root_link",
]

#: Default tip frames are the links (or frames) whose names end in this suffix.
TIP_SUFFIX = "_tip"

#: The palm frame looked for first when none is named.
DEFAULT_PALM = "palm"


@dataclass(frozen=True)
class Finger:
    """One finger: the kinematic chain from the palm frame to a tip frame.

    Parameters
    ----------
    name
        Finger name: the tip frame's name without its ``_tip`` suffix (``"f1"``, ``"link_3.0"``).
    tip_frame
        Name of the fingertip frame.
    joint_names
        Actuated joints from the palm to the tip, in chain order (palm side first).
    q_indices
        Indices of those joints in the configuration vector ``q`` (nq,), one per joint for 1-coordinate
        joints, two (cos, sin) for unbounded revolute joints.
    v_indices
        Indices of those joints in the velocity / torque vector (nv,), one per joint; these are the columns
        of the hand Jacobian that belong to the finger, in ``joint_names`` order.
    link_names
        Links moved by the finger's joints and by no joint outside the finger (the tip frame's link included).
    """

    name: str
    tip_frame: str
    joint_names: tuple[str, ...]
    q_indices: tuple[int, ...]
    v_indices: tuple[int, ...]
    link_names: tuple[str, ...]

    @property
    def n_joints(self) -> int:
        """Number of actuated joints of the finger (columns of its contact Jacobian)."""
        return len(self.joint_names)


def frame_id(model: pin.Model, frame: str) -> int:
    """Return a frame index by name, a link (body frame) first.

    Raises
    ------
    LinkNotFound
        ``kind="frame"``, listing every frame of the model.
    """
    if model.existFrame(frame, pin.FrameType.BODY):
        return int(model.getFrameId(frame, pin.FrameType.BODY))
    if model.existFrame(frame):
        return int(model.getFrameId(frame))
    raise LinkNotFound(frame, {f.name for f in model.frames}, kind="frame")


def root_link(model: pin.Model) -> str:
    """Return the URDF's root link: the first body frame attached to the universe (joint 0).

    Raises
    ------
    InvalidHand
        The model has no link fixed to the universe.
    """
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == 0:
            return str(f.name)
    raise InvalidHand(f"model {model.name!r} has no root link")


def default_palm_frame(model: pin.Model) -> str:
    """Return the palm frame used when none is named: ``"palm"`` when the model has it, else the root link."""
    return DEFAULT_PALM if model.existFrame(DEFAULT_PALM) else root_link(model)


def leaf_links(model: pin.Model) -> tuple[str, ...]:
    """Return the links no other link hangs from (the fingertip candidates of a URDF), in model order."""
    frames = model.frames
    parents = set()
    for f in frames:
        if f.type == pin.FrameType.BODY:
            k = f.parentFrame  # the joint frame above this link, then the link above that joint
            while k != 0 and frames[k].type != pin.FrameType.BODY:
                k = frames[k].parentFrame
            parents.add(k)
    return tuple(f.name for i, f in enumerate(frames) if f.type == pin.FrameType.BODY and i not in parents)


def _default_tip_frames(model: pin.Model) -> list[str]:
    """Links whose names end in ``_tip`` or, when there is none, frames whose names do, in model order."""
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name.endswith(TIP_SUFFIX)]
    names = links or list(dict.fromkeys(f.name for f in model.frames if f.name.endswith(TIP_SUFFIX)))
    if not names:
        raise InvalidHand(
            f"no frame name ends in {TIP_SUFFIX!r}; pass tip_frames=[...] (the links at the chain ends are "
            f"{', '.join(leaf_links(model))}); frames: " + ", ".join(f.name for f in model.frames)
        )
    return names


def build_fingers(model: pin.Model, palm_frame: str, tip_frames: Iterable[str] | None) -> tuple[Finger, ...]:
    """Build the finger chains: the actuated joints between the palm's parent joint and each tip frame.

    Parameters
    ----------
    model
        The kinematic model.
    palm_frame
        The frame the fingers start from.
    tip_frames
        One tip frame per finger; default: the links (or frames) ending in ``_tip``, in model order.

    Returns
    -------
    tuple of Finger
        In tip-frame order.

    Raises
    ------
    LinkNotFound
        The palm or a tip frame is not in the model.
    InvalidHand
        No tip frame, a tip not downstream of the palm or rigidly attached to it, or two fingers sharing a joint.
    """
    palm_joint = model.frames[frame_id(model, palm_frame)].parentJoint
    names = _default_tip_frames(model) if tip_frames is None else list(tip_frames)
    if not names:
        raise InvalidHand("tip_frames is empty; a hand needs at least one fingertip frame")
    owner: dict[int, str] = {}
    fingers = []
    for tip in names:
        joints = _finger_joints(model, palm_joint, palm_frame, tip)
        for j in joints:
            if j in owner:
                raise InvalidHand(
                    f"tip frames {owner[j]!r} and {tip!r} share joint {model.names[j]!r}; "
                    "egws needs fingers with disjoint joint chains (a hand on an arm or a body: pass "
                    "hand_root=LINK, --hand-root LINK, the link the hand hangs from)"
                )
            owner[j] = tip
        fingers.append(_finger(model, tip, joints))
    return tuple(fingers)


def _finger_joints(model: pin.Model, palm_joint: int, palm_frame: str, tip: str) -> list[int]:
    """The actuated joints from the palm's parent joint (excluded) to tip frame ``tip``'s, in chain order.

    Raises
    ------
    InvalidHand
        The tip is not downstream of the palm, or rigidly attached to it.
    """
    support = list(model.supports[model.frames[frame_id(model, tip)].parentJoint])
    if palm_joint not in support:
        raise InvalidHand(f"tip frame {tip!r} is not downstream of the palm frame {palm_frame!r}")
    palm_support = set(model.supports[palm_joint])
    joints = [j for j in support if j not in palm_support and model.nvs[j] > 0]
    if not joints:
        raise InvalidHand(f"tip frame {tip!r} is rigidly attached to the palm: its finger has no joint")
    return joints


def _finger(model: pin.Model, tip: str, joints: list[int]) -> Finger:
    """The finger of tip frame ``tip`` moved by ``joints``: its configuration and velocity indices and links."""
    q_idx = [k for j in joints for k in range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])]
    moved = set(joints)
    return Finger(
        name=tip.removesuffix(TIP_SUFFIX),
        tip_frame=tip,
        joint_names=tuple(model.names[j] for j in joints),
        q_indices=tuple(q_idx),
        v_indices=tuple(int(model.idx_vs[j]) for j in joints),
        link_names=tuple(f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint in moved),
    )


class FingerChains:
    """The fingers of a model, from a palm frame to each tip frame, and the finger that moves each link.

    Parameters
    ----------
    model
        The kinematic model.
    palm_frame
        The palm frame; None: :func:`default_palm_frame`.
    tip_frames
        As in :func:`build_fingers`.

    Raises
    ------
    LinkNotFound, InvalidHand
        As :func:`build_fingers`.
    """

    def __init__(self, model: pin.Model, palm_frame: str | None, tip_frames: Iterable[str] | None) -> None:
        self._model = model
        self.palm_frame: str = default_palm_frame(model) if palm_frame is None else palm_frame
        self.palm_joint: int = int(model.frames[frame_id(model, self.palm_frame)].parentJoint)
        self.fingers: tuple[Finger, ...] = build_fingers(model, self.palm_frame, tip_frames)
        self.link_names: tuple[str, ...] = tuple(f.name for f in model.frames if f.type == pin.FrameType.BODY)
        self._of_link = {link: f for f in self.fingers for link in f.link_names}

    def link_id(self, link: str) -> int:
        """Return the body-frame index of a link; LinkNotFound(kind="link") listing the links if absent."""
        if not self._model.existFrame(link, pin.FrameType.BODY):
            raise LinkNotFound(link, self.link_names, kind="link")
        return int(self._model.getFrameId(link, pin.FrameType.BODY))

    def finger_of(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, or None (palm, links fixed to it, links of no finger)."""
        self.link_id(link)
        return self._of_link.get(link)

    def moving_finger(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``; None for the palm and links rigidly attached to it.

        Raises
        ------
        LinkNotFound
            ``link`` is not a link of the model.
        InvalidHand
            ``link`` is moved by joints of no finger (its contacts cannot be bounded: add its tip frame).
        """
        finger = self.finger_of(link)
        if finger is None:
            joint = self._model.frames[self.link_id(link)].parentJoint
            if joint not in self._model.supports[self.palm_joint]:
                raise InvalidHand(
                    f"link {link!r} is moved by joint {self._model.names[joint]!r} of no finger; "
                    f"fingers end at {[f.tip_frame for f in self.fingers]}"
                )
        return finger

    def geometry_link(self, geometry_model: pin.GeometryModel, geometry: int | str) -> str:
        """Return the link that carries a collision object, given by index or name.

        Raises
        ------
        LinkNotFound
            No collision object has that index or name (``kind="geometry"``).
        """
        names = [g.name for g in geometry_model.geometryObjects]
        if isinstance(geometry, str):
            if geometry not in names:
                raise LinkNotFound(geometry, names, kind="geometry")
            index = names.index(geometry)
        else:
            index = int(geometry)
            if not 0 <= index < len(names):
                raise LinkNotFound(str(geometry), map(str, range(len(names))), kind="geometry")
        return str(self._model.frames[geometry_model.geometryObjects[index].parentFrame].name)
