r"""What rigid statics says of a fed torque schedule: the largest load the contacts balance with the torques fed.

The feed-forward check (:mod:`egws.simulate.check`) ramps a load :math:`s\, w` while the hand exerts

.. math:: \tau(s) = \mathrm{clamp}\bigl(\tau_0 + (s / s^\star)(\tau^\star - \tau_0),\ \tau_{\min},\ \tau_{\max}\bigr)

(the squeeze :math:`\tau_0`, the torques :math:`\tau^\star` of egws's statics at its :math:`s^\star`; the servo
clamps at the limits). The hand's joints hold still only when the contact forces make exactly those torques, so
the largest load a *given set of contacts* holds under that schedule is

.. math::

    s_{\text{sched}} = \max\{s \ge 0 :\ \exists f,\ \sum_i G_i f_i = -s\, w,\
    \|(f_{1,i}, f_{2,i})\| \le \mu_i f_{n,i},\ |J^T f - \tau(s)|_j \le \varepsilon\ \forall j,\
    \tau_{\min} \le J^T f \le \tau_{\max}\},

with :math:`\varepsilon` [N*m] a slack for a controller that adds torque as the joints deflect (the check's
impedance adds :math:`K (q_{\text{rest}} - q)`). On the contacts egws evaluated, with no slack, it is
:math:`s^\star` itself (the schedule ends at a solution of that statics); on the contacts as the simulation has
them (every one with the full friction, where egws narrows the cone near a crease) it says how much more the fed
torques can hold there, so a feed-forward result above :math:`s^\star` on a crease load is read against it.

:math:`\tau(s)` is piecewise affine (it bends where a joint reaches a limit), and for fixed clamping the feasible
:math:`s` of a segment form an interval, so the segments are solved in order, one SOCP each, until one stops
short of its end.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput, SolverFailed
from ..solvers import solve
from .statics import GraspStatics, cone_constraints, joint_torques, net_wrench, used_joints

#: How far past :math:`s^\star` the schedule is followed before :func:`schedule_limit` calls it unbounded.
REACH = 4.0

#: A segment whose largest feasible load is within this fraction of its end is followed into the next (the
#: solver's optimum stops short of a segment's end by its tolerance, about 1e-8).
SEGMENT_TOLERANCE = 1e-6


def _breakpoints(
    start: FloatArray, slope: FloatArray, statics: GraspStatics, used: np.ndarray, top: float
) -> list[float]:
    """Loads [N] in (0, ``top``) where a used joint's affine schedule reaches a limit, sorted, then ``top``."""
    points = []
    for j in used.tolist():
        if slope[j] != 0.0:
            for limit in (statics.tau_min[j], statics.tau_max[j]):
                s = (limit - start[j]) / slope[j]
                if 0.0 < s < top:
                    points.append(float(s))
    return [*sorted(set(points)), top]


def _segment_problem(
    statics: GraspStatics,
    wrench: FloatArray,
    start: FloatArray,
    slope: FloatArray,
    bounds: tuple[float, float],
    slack: float,
    caps: bool,
) -> tuple[cp.Problem, cp.Variable]:
    """The SOCP of the largest load on ``bounds`` = (lo, hi) [N] with the clamping of its middle, and its load."""
    lo, hi = bounds
    used = used_joints(statics)
    middle = start + 0.5 * (lo + hi) * slope
    k = len(statics.contacts)
    forces, s = cp.Variable((k, 3)), cp.Variable()
    tau = joint_torques(statics, forces)
    constraints = [net_wrench(statics, forces) == -s * np.asarray(wrench, dtype=float), s >= lo, s <= hi]
    constraints += cone_constraints(statics, forces, 1.0)
    constraints += [forces[i, 0] <= cap for i, cap in statics.normal_caps.items()] if caps else []
    for j in used.tolist():
        t_min, t_max = float(statics.tau_min[j]), float(statics.tau_max[j])
        if middle[j] >= t_max:
            target: cp.Expression | float = t_max
        elif middle[j] <= t_min:
            target = t_min
        else:
            target = start[j] + s * slope[j]
        constraints += [tau[j] >= target - slack, tau[j] <= target + slack, tau[j] >= t_min, tau[j] <= t_max]
    return cp.Problem(cp.Maximize(s), constraints), s


def _segment_max(problem: cp.Problem, load: cp.Variable) -> float | None:
    """The largest feasible load [N] of a segment's SOCP (:func:`_segment_problem`); None if infeasible."""
    try:
        solve(problem, name="fed schedule SOCP")
    except SolverFailed as exn:
        if exn.status in ("infeasible", "infeasible_inaccurate"):
            return None
        raise
    return float(np.asarray(load.value))


def schedule_limit(
    statics: GraspStatics,
    start: FloatArray,
    end: FloatArray,
    scale: float,
    wrench: FloatArray,
    slack: float = 0.0,
    caps: bool = True,
) -> float:
    r"""The largest load [N] the contacts of ``statics`` balance under the fed torque schedule (module docstring).

    Parameters
    ----------
    statics
        The contacts, their cones and Jacobians (:func:`~egws.simulate.statics.grasp_statics`).
    start
        :math:`\tau_0` [N*m], the torques at no load, shape (nv,).
    end
        :math:`\tau^\star` [N*m], the torques at ``scale``, shape (nv,).
    scale
        :math:`s^\star` [N] > 0, the load at which the schedule reaches ``end``.
    wrench
        The unit load wrench about the centre of mass [N; N*m], shape (6,).
    slack
        :math:`\varepsilon` [N*m] >= 0 by which each joint torque may differ from the schedule.
    caps
        Keep the normal-force caps of ``statics`` (:attr:`~egws.simulate.statics.GraspStatics.normal_caps`: the
        palm's structural bound, a fading contact's row); ``False`` for a simulated hand whose palm is rigid.

    Returns
    -------
    float
        :math:`s_{\text{sched}}` [N]: 0 when even no load is balanced by :math:`\tau_0`, ``inf`` when the contacts
        still hold at :data:`REACH` times ``scale``.

    Raises
    ------
    InvalidInput
        A non-positive or non-finite ``scale``, a negative ``slack`` or arrays of the wrong shape.
    """
    nv = len(statics.tau_min)
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    if start.shape != (nv,) or end.shape != (nv,):
        raise InvalidInput(f"start and end must have shape ({nv},), got {start.shape} and {end.shape}")
    if not (np.isfinite(scale) and scale > 0.0) or not (np.isfinite(slack) and slack >= 0.0):
        raise InvalidInput(f"scale must be a positive force and slack >= 0, got {scale!r} and {slack!r}")
    slope = (end - start) / scale
    lo = 0.0
    for hi in _breakpoints(start, slope, statics, used_joints(statics), REACH * scale):
        best = _segment_max(*_segment_problem(statics, wrench, start, slope, (lo, hi), slack, caps))
        if best is None:
            return lo
        if best < hi * (1.0 - SEGMENT_TOLERANCE):
            return best
        lo = hi
    return float("inf")
