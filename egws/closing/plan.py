r"""Preshapes prepared for one hand: start configuration, closing joints, moved geometries and speed bounds.

For each closing finger the plan holds, per collision geometry :math:`g` it moves and closing joint :math:`j`,
the bound :math:`L_{gj}` [m/rad] on the speed of any point of :math:`g` per unit speed of :math:`j`, on which
the conservative advancement of :mod:`egws.closing.simulation` rests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..arrays import frozen
from ..exceptions import InvalidInput, LinkNotFound
from .collision import HandCollision
from .preshapes import FingerClosing, Preshape

__all__ = ["ClosingPlan", "FingerPlan", "prepare"]

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class FingerPlan:
    """A closing finger, prepared: configuration indices, rates, limits and the geometries it moves."""

    name: str
    q_index: np.ndarray  # (n,) indices in q of the closing joints
    rates: np.ndarray  # (n,) signed rates
    target: np.ndarray  # (n,) limit in the closing direction
    geoms: np.ndarray  # (G,) geometry indices moved by at least one closing joint
    moves: np.ndarray  # (G, n) closing joint j moves geometry g
    lever: np.ndarray  # (G, n) bound on the speed [m/rad] of geometry g per unit speed of joint j


@dataclass(frozen=True)
class ClosingPlan:
    """A preshape prepared for one hand: start configuration, closing fingers, idle fingers."""

    preshape: Preshape
    q0: np.ndarray
    base_in_palm: np.ndarray  # (4, 4) pose T_PB of the hand's root frame in the palm frame at q0
    fingers: tuple[FingerPlan, ...]
    idle: tuple[str, ...]


def prepare(collision: HandCollision, shape: Preshape) -> ClosingPlan:
    """Validate a preshape against the hand and prepare its closing.

    Raises
    ------
    InvalidInput
        The preshape names joints or fingers the hand lacks, or starts outside the joint limits.
    """
    hand = collision.hand
    fingers = {f.name: f for f in hand.fingers}
    try:
        q0 = hand.q_from_dict(shape.start)
    except LinkNotFound as exn:
        raise InvalidInput(f"preshape {shape.name!r} does not fit hand {hand.name!r}: {exn}") from exn
    outside = hand.joints_outside_limits(q0)
    if outside:
        values = {j: round(hand.q_to_dict(q0)[j], 6) for j in outside}
        raise InvalidInput(f"preshape {shape.name!r}: start values outside the joint limits: {values}")
    plans = []
    for closing in shape.closing:
        if closing.finger not in fingers:
            raise InvalidInput(
                f"preshape {shape.name!r} closes finger {closing.finger!r}, which hand {hand.name!r} lacks; "
                f"fingers: {', '.join(fingers)}"
            )
        plans.append(_prepare_finger(collision, shape.name, closing, fingers[closing.finger].joint_names))
    closed = {c.finger for c in shape.closing}
    return ClosingPlan(
        preshape=shape,
        q0=frozen(q0),
        base_in_palm=frozen(np.linalg.inv(hand.frame_pose(hand.palm_frame, q0))),
        fingers=tuple(plans),
        idle=tuple(f for f in fingers if f not in closed),
    )


def _prepare_finger(
    collision: HandCollision, name: str, closing: FingerClosing, finger_joints: Sequence[str]
) -> FingerPlan:
    """Indices, limits, moved geometries and speed bounds of one closing finger."""
    model = collision.hand.model
    joint_ids, q_index = [], []
    for joint in closing.joints:
        if joint not in finger_joints:
            raise InvalidInput(
                f"preshape {name!r}: joint {joint!r} is not a joint of finger {closing.finger!r} "
                f"({', '.join(finger_joints)})"
            )
        j = int(model.getJointId(joint))
        kind = model.joints[j].shortname()
        if kind not in _REVOLUTE | _PRISMATIC:
            raise InvalidInput(
                f"preshape {name!r}: closing joint {joint!r} is of type {kind}; only bounded revolute and "
                "prismatic joints can close"
            )
        joint_ids.append(j)
        q_index.append(int(model.idx_qs[j]))
    q_idx = np.array(q_index)
    rates = np.array(closing.rates)
    target = np.where(rates > 0.0, collision.hand.q_upper[q_idx], collision.hand.q_lower[q_idx])
    if not np.all(np.isfinite(target)):
        raise InvalidInput(f"preshape {name!r}: closing joints of {closing.finger!r} need finite limits")
    supports = [set(model.supports[int(p)]) for p in collision.joint]
    geoms = np.array([k for k, sup in enumerate(supports) if sup & set(joint_ids)], dtype=int)
    moves = np.array([[j in supports[k] for j in joint_ids] for k in geoms], dtype=bool).reshape(-1, len(joint_ids))
    lever = np.array([[_lever(collision, int(k), j) for j in joint_ids] for k in geoms]).reshape(-1, len(joint_ids))
    return FingerPlan(closing.finger, q_idx, rates, target, geoms, moves, lever)


def _lever(collision: HandCollision, k: int, joint: int) -> float:
    r"""Bound on the speed [m/rad] of any point of geometry ``k`` per unit speed of ``joint`` (0 if not moved).

    For a revolute joint, the lever arm of a point :math:`x` is at most :math:`|x - o_j|`, and along the
    chain :math:`j = i_0, i_1, \dots, i_m` (the geometry's parent joint) the joint origins are rigidly
    linked: :math:`|x - o_j| \le \sum_{l \ge 1} |o_{i_l} - o_{i_{l-1}}| + |c_k - o_{i_m}| + \rho_k`, with
    :math:`c_k, \rho_k` the bounding sphere; prismatic joints on the path add their largest travel.
    A prismatic closing joint moves every point at its own speed (1).
    """
    model = collision.hand.model
    path = [int(i) for i in model.supports[int(collision.joint[k])]]
    if joint not in path:
        return 0.0
    if model.joints[joint].shortname() in _PRISMATIC:
        return 1.0
    arm = float(np.linalg.norm(collision.joint_centre[k])) + float(collision.radius[k])
    for i in path[path.index(joint) :]:
        if i != joint:
            arm += float(np.linalg.norm(model.jointPlacements[i].translation))
        if model.joints[i].shortname() in _PRISMATIC:
            qi = int(model.idx_qs[i])
            arm += max(abs(float(model.lowerPositionLimit[qi])), abs(float(model.upperPositionLimit[qi])))
    return arm
