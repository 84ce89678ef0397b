r"""The generic closing preshape ``close``: every finger joint that brings its tip toward the palm axis closes.

With :math:`a` the palm axis (:mod:`egws.hand.axis`) and :math:`R` the hand's reach (the largest distance from the
palm to a tip point, :class:`~egws.hand.axis.FingerTips`, at the neutral configuration), the *grasp centre* is
:math:`c = R\,a` in the palm frame: in front of the palm, about where the fingertips meet an object. Each joint
:math:`j` of a finger (bounded, one coordinate) is tried at a start configuration :math:`q_s` (the neutral one, the
joint at its start value): the tip's velocity per unit joint speed :math:`v_j = J_j(q_s)` (the Jacobian of the tip
point, in the palm frame) is compared with the unit direction :math:`u = (c - p)/|c - p|` from the tip :math:`p` to
:math:`c`, and the joint closes at rate :math:`\operatorname{sign}(v_j \cdot u)` when
:math:`|v_j \cdot u| \ge` :data:`TOWARD` :math:`|v_j|` and its range leaves travel that way (a tip within a tenth
of :math:`R` of :math:`c` has no such direction). The start value is the joint's neutral value; when that fails, its
limit farther from the neutral value is tried (a jaw closed at zero starts open, at its other limit, and closes from
there).

Joints that move their tip mostly sideways (a Barrett's spread, an Allegro's abduction) stay at their start value.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import InvalidInput
from .axis import PALM_AXES, FingerTips
from .preshape import FingerClosing, Preshape

if TYPE_CHECKING:
    from .model import Hand

__all__ = ["CLOSE", "TOWARD", "close_preshape"]

#: Name of the generic closing preshape, known to every hand.
CLOSE = "close"

#: Smallest cosine between a joint's tip velocity and the direction to the grasp centre for the joint to close
#: (within 60 degrees).
TOWARD = 0.5


#: A tip nearer the grasp centre than this fraction of the reach has no direction toward it (closed jaws meet there).
_AT_CENTRE = 0.1

#: A joint moving its tip slower than this fraction of the reach per unit speed [1/rad] moves it not at all (a joint
#: whose axis runs through the tip).
_STILL = 1e-6


def _closing_joint(
    hand: Hand, tips: FingerTips, finger: int, joint: int, centre: np.ndarray, reach: float
) -> tuple[float, float] | None:
    """``(start value, rate)`` of a finger joint that closes (see the module docstring), or None.

    ``centre`` is the grasp centre (3,) [m] in the palm frame, ``reach`` the hand's reach [m].
    """
    model, q0 = hand.model, hand.neutral()
    i, k = int(model.idx_qs[joint]), int(model.idx_vs[joint])
    lo, hi = float(hand.q_lower[i]), float(hand.q_upper[i])
    if model.nqs[joint] != 1 or not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return None
    other = hi if abs(q0[i] - lo) < abs(q0[i] - hi) else lo
    for value in dict.fromkeys((float(q0[i]), other)):
        q = q0.copy()
        q[i] = value
        tip = tips.positions(q)[finger]
        gap = float(np.linalg.norm(centre - tip))
        v = tips.jacobian(q, finger)[:, k]
        speed = float(np.linalg.norm(v))
        if gap < _AT_CENTRE * reach or speed < _STILL * reach:  # the tip is at the centre, or does not move
            continue
        along = float(v @ (centre - tip)) / gap
        rate = 1.0 if along > 0.0 else -1.0
        travel = rate * ((hi if rate > 0.0 else lo) - value)
        if abs(along) >= TOWARD * speed and travel > 1e-9:
            return value, rate
    return None


def close_preshape(hand: Hand) -> Preshape:
    """The generic closing preshape of a hand (see the module docstring).

    Raises
    ------
    InvalidInput
        No joint of any finger moves its tip toward the grasp centre (the message names the palm axis).
    """
    tips = hand.finger_tips()
    reach = float(np.max(np.linalg.norm(tips.positions(hand.neutral()), axis=1)))
    centre = reach * np.array(PALM_AXES[hand.palm_axis])
    start: dict[str, float] = {}
    closing = []
    for index, finger in enumerate(hand.fingers):
        joints, rates = [], []
        for name in finger.joint_names:
            found = _closing_joint(hand, tips, index, int(hand.model.getJointId(name)), centre, reach)
            if found is not None:
                start[name], rate = found
                joints.append(name)
                rates.append(rate)
        if joints:
            closing.append(FingerClosing(finger.name, tuple(joints), tuple(rates)))
    if not closing:
        fixed = [n for n, lo, hi in zip(hand.joint_names, hand.q_lower, hand.q_upper, strict=True) if hi - lo <= 0.0]
        why = f" (joints {', '.join(fixed)} have no range: lower limit = upper limit)" if fixed else ""
        raise InvalidInput(
            f"hand {hand.name!r}: no finger joint moves its tip toward the palm axis {hand.palm_axis} of "
            f"{hand.palm_frame!r}{why}; pass palm_axis (--palm-axis) or a Preshape"
        )
    return Preshape(CLOSE, None, start, tuple(closing), f"every joint that brings its tip toward {hand.palm_axis}")
