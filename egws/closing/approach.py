r"""The approach slide: the palm pose on an approach line where the preshaped hand first nears the object.

Conservative advancement along the line, from lower bounds of every geometry's distance (see
:func:`slide_to_clearance`); :meth:`egws.closing.ClosingScene.approach_pose` calls it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..exceptions import InvalidInput
from .collision import HandCollision
from .plan import ClosingPlan
from .poses import hand_pose

__all__ = ["slide_to_clearance"]

_MAX_APPROACH_ITERATIONS = 200


def slide_to_clearance(
    collision: HandCollision,
    plan: ClosingPlan,
    a: FloatArray,
    roll: float,
    eps: float,
    lazy: bool = True,
    through: FloatArray | None = None,
) -> tuple[FloatArray, np.ndarray]:
    r"""Palm pose on the line :math:`p(s) = c - s\,a` where the preshaped hand is :math:`\epsilon` off the object.

    :math:`c` is the object's centre of mass, or the point ``through`` [m], shape (3,), when it is given.

    Conservative advancement: a translation by :math:`\delta` along :math:`a` shortens every distance by at most
    :math:`\delta`, so :math:`s \leftarrow s - (m(s) - \epsilon)`, with :math:`m(s)` the smallest distance of any
    collision geometry [m], never overshoots (see :meth:`egws.closing.ClosingScene.approach_pose`).

    With ``lazy`` the minimum :math:`m(s)` is found without querying every geometry: each keeps a lower bound
    :math:`\ell_k`, the larger of its bounding sphere's distance to the object's bounding box
    (:meth:`~egws.closing.collision.HandCollision.box_bounds`) and its last distance less the travel since; the
    geometry of the smallest bound is queried until that smallest value is a distance, which is then the
    minimum itself. The poses are those of querying every geometry, bit for bit. Returns the pose, shape (4, 4),
    and lower bounds of every geometry's distance there [m], shape (K,) (:func:`check_start` starts from them).

    Raises
    ------
    InvalidInput
        The hand slides along the whole line without meeting the object, or does not settle.
    """
    obj = collision.target.obj
    c = np.asarray(obj.center_of_mass if through is None else through, dtype=float)
    vertices = np.asarray(obj.vertices)
    s = float(np.max((vertices - c) @ -a)) + plan.reach + eps + 0.01
    s_end = -float(np.max((vertices - c) @ a)) - plan.reach
    oriented = np.array(hand_pose(c, a, roll))  # the orientation; the position is set at each s
    bound = np.full(collision.count, -np.inf)  # lower bound of each geometry's distance at s
    gap = np.inf
    for _ in range(_MAX_APPROACH_ITERATIONS):
        oriented[:3, 3] = c - s * a
        T_OB = oriented @ plan.base_in_palm
        place = pin.SE3(T_OB).inverse()
        if lazy:
            bound = np.maximum(bound, collision.box_bounds(plan.centres @ T_OB[:3, :3].T + T_OB[:3, 3]))
            least = _least_distance(collision, plan.q0, place, bound)
        else:
            bound = collision.distances(collision.every, plan.q0, place)
            least = float(np.min(bound))
        gap = least - eps
        if gap <= max(1e-7, 1e-3 * eps):
            return frozen(oriented), bound
        s -= gap
        bound -= abs(gap)  # the translation by |gap| shortens no distance by more
        if s < s_end:
            raise InvalidInput(f"the hand slides past the object along approach {a.tolist()} without touching it")
    raise InvalidInput(
        f"the approach along {a.tolist()} did not settle within {_MAX_APPROACH_ITERATIONS} distance queries "
        f"(last gap {gap:.3g} m); pass an explicit pose"
    )


def _least_distance(collision: HandCollision, q: np.ndarray, place: pin.SE3, bound: np.ndarray) -> float:
    """The smallest distance [m] of any geometry, querying those of smallest lower bound ``bound`` (K,) in turn.

    ``bound`` is updated in place: a queried geometry's entry becomes its distance.
    """
    level = np.zeros(len(bound), dtype=np.int8)  # 0: a bound, 1: the hull's bound taken too, 2: the distance
    while True:
        k = int(np.argmin(bound))
        if level[k] == 2:
            return float(bound[k])
        if level[k] == 1:
            bound[k] = collision.distance(k, q, place)
        else:
            bound[k] = max(float(bound[k]), collision.hull_bound(k, q, place))
        level[k] += 1
