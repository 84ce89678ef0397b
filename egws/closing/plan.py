r"""Preshapes prepared for one hand: start configuration, closing joints, moved geometries and speed bounds.

For each closing finger the plan holds, per collision geometry :math:`g` it moves and closing joint :math:`j`,
the bound :math:`L_{gj}` [m/rad] on the speed of any point of :math:`g` per unit speed of :math:`j`, on which
the conservative advancement of :mod:`egws.closing.simulation` rests; and the pairs :math:`(g, h)` of a moved
geometry and another of the hand that may collide (:func:`hand_pairs`), whose distance changes at most at the
speed :math:`L_{gj} + L_{hj}`; and each pair's floor, a certified lower bound of its distance over every
configuration the preshape's closings can reach (:mod:`egws.closing.clearance`): a pair whose floor clears the
contact tolerance is not swept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..arrays import frozen
from ..exceptions import InvalidInput, LinkNotFound
from .clearance import pair_floor
from .collision import HandCollision
from .preshapes import FingerClosing, Preshape

__all__ = ["ClosingPlan", "FingerPlan", "hand_pairs", "prepare"]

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
    columns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # (n,) joints' Jacobian columns
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))  # (P, 2) hand geometry pairs
    pair_moves: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))  # (P, n) j moves pair p
    pair_lever: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (P, n) speed bound [m/rad] of p
    pair_start: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (P,) distance [m] in the preshape
    pair_floor: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (P,) certified least distance [m]


@dataclass(frozen=True)
class ClosingPlan:
    """A preshape prepared for one hand: start configuration, closing fingers, idle fingers."""

    preshape: Preshape
    q0: np.ndarray
    base_in_palm: np.ndarray  # (4, 4) pose T_PB of the hand's root frame in the palm frame at q0
    fingers: tuple[FingerPlan, ...]
    idle: tuple[str, ...]
    centres: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3) bounding-sphere centres at q0
    reach: float = 0.0  # [m] bound on the distance from the palm origin to any point of the hand at q0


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
    plans = _with_floors(collision, [_with_pairs(collision, plan, q0) for plan in plans], q0)
    closed = {c.finger for c in shape.closing}
    base_in_palm = np.linalg.inv(hand.approach_frame_pose(q0))  # the palm frame turned to its palm axis
    palm = np.linalg.inv(base_in_palm)[:3, 3]  # palm origin in the root frame
    oMg = collision.forward(q0)
    reach = max(
        float(np.linalg.norm(np.asarray(oMg[k].translation) - palm))
        + float(np.linalg.norm(collision.local_centre[k]))
        + float(collision.radius[k])
        for k in range(collision.count)
    )
    return ClosingPlan(
        preshape=shape,
        q0=frozen(q0),
        base_in_palm=frozen(base_in_palm),
        fingers=tuple(plans),
        idle=tuple(f for f in fingers if f not in closed),
        centres=frozen(collision.centres(q0)),
        reach=reach,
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
    v_indices = next(f.v_indices for f in collision.hand.fingers if f.name == closing.finger)
    columns = np.array([v_indices.index(int(model.idx_vs[j])) for j in joint_ids], dtype=int)  # contact_jacobian's
    return FingerPlan(closing.finger, q_idx, rates, target, geoms, moves, lever, columns)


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


def hand_pairs(collision: HandCollision, geoms: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (P, 2) of a geometry in ``geoms`` and another geometry of the hand that may collide while it closes.

    Left out: two geometries of one link, of adjacent links (one's parent joint is the other's, or its parent:
    they touch by construction, at the joint) and pairs that intersect at the start configuration ``q0``. A pair
    of two moved geometries is listed once. Returns the pairs and their distances [m] at ``q0``, shape (P,).
    """
    parents = collision.hand.model.parents
    joint = collision.joint
    moved = set(geoms.tolist())
    pairs = []
    for g in geoms.tolist():
        for h in range(collision.count):
            if h in moved and h <= g or collision.link[g] == collision.link[h]:
                continue
            a, b = int(joint[g]), int(joint[h])
            if a == b or parents[a] == b or parents[b] == a:
                continue
            pairs.append((g, h))
    out = np.array(pairs, dtype=int).reshape(-1, 2)
    start = collision.pair_distances(out, q0)
    return out[start > 0.0], start[start > 0.0]


def _with_pairs(collision: HandCollision, plan: FingerPlan, q0: np.ndarray) -> FingerPlan:
    r"""The finger's plan with its hand pairs, the joints moving each, their speed bounds :math:`L_{gj} + L_{hj}`."""
    pairs, start = hand_pairs(collision, plan.geoms, q0)
    row = {int(g): i for i, g in enumerate(plan.geoms)}
    n = len(plan.q_index)
    moves, lever = np.zeros((len(pairs), n), dtype=bool), np.zeros((len(pairs), n))
    for p, (g, h) in enumerate(pairs.tolist()):
        for k in (g, h):
            if k in row:
                moves[p] |= plan.moves[row[k]]
                lever[p] += plan.lever[row[k]]
    return replace(
        plan, pairs=pairs, pair_moves=frozen(moves, dtype=bool), pair_lever=frozen(lever), pair_start=frozen(start)
    )


def _with_floors(collision: HandCollision, plans: list[FingerPlan], q0: np.ndarray) -> list[FingerPlan]:
    r"""The plans with each pair's floor: a certified lower bound [m] of its distance in any closing of the preshape.

    Every closing joint stays between its start value and its limit, so the pair's distance is bounded over that
    box (:func:`~egws.closing.clearance.pair_floor`), with the levers :math:`L_{gj} + L_{hj}` of every closing
    joint that moves :math:`g` or :math:`h`, whichever finger it belongs to.
    """
    model = collision.hand.model
    joint_of = {int(model.idx_qs[j]): j for j in range(1, model.njoints) if model.joints[j].nq == 1}
    box: dict[int, tuple[float, float]] = {}
    for plan in plans:
        for i, t in zip(plan.q_index.tolist(), plan.target.tolist(), strict=True):
            lo, hi = box.get(i, (float(q0[i]), float(q0[i])))
            box[i] = (min(lo, t), max(hi, t))
    index = np.array(sorted(box), dtype=int)
    lower = np.array([box[i][0] for i in index.tolist()])
    upper = np.array([box[i][1] for i in index.tolist()])
    levers = np.array([[_lever(collision, k, joint_of[i]) for i in index.tolist()] for k in range(collision.count)])
    out = []
    for plan in plans:
        floors = []
        for g, h in plan.pairs.tolist():
            lever = levers[g] + levers[h]
            used = lever > 0.0
            floors.append(pair_floor(collision, (g, h), q0, index[used], lower[used], upper[used], lever[used]))
        out.append(replace(plan, pair_floor=frozen(np.array(floors, dtype=float).reshape(-1))))
    return out
