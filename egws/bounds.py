r"""Contact force bounds from joint torque limits: the paper's eqs. (1)-(4), and the coupled whole-hand limits.

Per contact (the paper). A finger with Jacobian :math:`J \in \mathbb{R}^{3 \times n}` at the contact point balances
a contact force :math:`f` [N] with the joint torques :math:`\tau = J^T f` [N*m] (eq. 1). Inverting with the
Moore-Penrose pseudo-inverse, :math:`f = (J J^T)^+ J \tau` (eq. 2, which stays defined when :math:`J J^T` is
singular, e.g. on a proximal link), and the largest normal force the torque limits allow is the linear program

.. math::

    f_{c,\max} = \max_\tau\ n \cdot (J J^T)^+ J \tau \quad \text{s.t.}\quad
    \tau_{\min} \le \tau \le \tau_{\max} \qquad \text{(eqs. 3-4)}.

Coupled (beyond the paper). Contacts on one finger share its joints, so instead of one bound per contact the
finger's torques must satisfy :math:`\tau_{\min} \le \sum_{i \in \text{finger}} J_i^T f_i \le \tau_{\max}`. Two
contacts on one finger then compete for the same torque, where the per-contact model lets each use all of it;
on the other hand a force the finger's structure carries (in the null space of :math:`J_i^T`) costs no torque.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from .arrays import FloatArray
from .contacts import Contact
from .exceptions import InvalidInput
from .gws import ForceLimits
from .solvers import solve

#: Default normal-force bound of contacts on the palm or on links moved by no finger joint [N]. The palm is rigid:
#: its bound is structural, not set by joint torques. 10 N is of the order of what a finger with +-1 N*m joints
#: applies at a 0.1 m lever; pass ``palm_max_force`` to state your own.
PALM_MAX_FORCE = 10.0


def normal_force_gain(J: FloatArray, normal: FloatArray) -> FloatArray:
    r"""The objective's coefficients :math:`c = J^T (J J^T)^+ n`, shape (n,): :math:`n \cdot f = c \cdot \tau`.

    Parameters
    ----------
    J
        Contact Jacobian of the finger at the contact point, shape (3, n) [m/rad].
    normal
        Inward unit contact normal in the same frame, shape (3,).
    """
    return J.T @ (np.linalg.pinv(J @ J.T) @ normal)


def box_maximum(c: FloatArray, lower: FloatArray, upper: FloatArray) -> float:
    r"""Closed-form :math:`\max\{c \cdot \tau : \ell \le \tau \le u\} = \sum_j \max(c_j \ell_j, c_j u_j)`."""
    return float(np.sum(np.maximum(c * lower, c * upper)))


class ForceBoundLP:
    r"""The paper's eq. (4) as cvxpy linear programs, compiled once per joint count and re-solved with Clarabel.

    The gain :math:`c` and the torque limits are Parameters, so every contact of every grasp reuses the compiled
    problem of its finger's size.
    """

    def __init__(self) -> None:
        self._problems: dict[int, tuple[cp.Problem, cp.Parameter, cp.Parameter, cp.Parameter]] = {}

    def _problem(self, n: int) -> tuple[cp.Problem, cp.Parameter, cp.Parameter, cp.Parameter]:
        if n not in self._problems:
            gain, lower, upper = cp.Parameter(n), cp.Parameter(n), cp.Parameter(n)
            tau = cp.Variable(n)
            problem = cp.Problem(cp.Maximize(gain @ tau), [tau >= lower, tau <= upper])
            self._problems[n] = (problem, gain, lower, upper)
        return self._problems[n]

    def max_normal_force(self, J: FloatArray, normal: FloatArray, tau_min: FloatArray, tau_max: FloatArray) -> float:
        r"""Solve eq. (4) for one contact: :math:`f_{c,\max}` [N].

        Parameters
        ----------
        J
            Contact Jacobian, shape (3, n) [m/rad], n >= 1.
        normal
            Inward unit normal in the Jacobian's frame, shape (3,).
        tau_min, tau_max
            Joint torque limits of the finger's joints [N*m], shape (n,) each.

        Raises
        ------
        SolverFailed
            Clarabel did not reach an optimum.
        """
        n = J.shape[1]
        if n == 0:
            raise InvalidInput("a contact Jacobian with no joint column has no torque-limited force bound")
        problem, gain, lower, upper = self._problem(n)
        gain.value = normal_force_gain(J, normal)
        lower.value = np.asarray(tau_min, dtype=float)
        upper.value = np.asarray(tau_max, dtype=float)
        solve(problem, name="force bound LP")
        return float(problem.value)


@dataclass(frozen=True)
class ContactKinematics:
    r"""What the force models need of one contact, in the hand's root frame.

    Attributes
    ----------
    jacobian
        Translational Jacobian of the contact point for its finger's joints, shape (3, n) [m/rad]; n = 0 for the
        palm or a link rigidly attached to it.
    normal, tangent1, tangent2
        The contact frame (inward normal and tangents) in the hand's root frame, shape (3,) each.
    v_indices
        Columns of those joints in the hand's torque vector, length n.
    """

    jacobian: FloatArray
    normal: FloatArray
    tangent1: FloatArray
    tangent2: FloatArray
    v_indices: tuple[int, ...]


def coupled_limits(
    kinematics: Sequence[ContactKinematics],
    tau_min: FloatArray,
    tau_max: FloatArray,
    palm_max_force: float = PALM_MAX_FORCE,
) -> ForceLimits:
    r"""Joint-torque limits shared by the contacts of each finger, as :class:`~egws.gws.ForceLimits`.

    Row j of the limits is joint j's torque, :math:`\tau_j = \sum_i (J_i^T f_i)_j`, with
    :math:`J_i^T f_i = (J_i^T n_i) f_{n,i} + (J_i^T t_{1,i}) f_{1,i} + (J_i^T t_{2,i}) f_{2,i}`, between
    :math:`\tau_{\min,j}` and :math:`\tau_{\max,j}`. Contacts with no joint (palm) get the structural row
    :math:`f_{n,i} \le` ``palm_max_force``.

    Parameters
    ----------
    kinematics
        One entry per contact, in the contacts' order.
    tau_min, tau_max
        The hand's torque limits [N*m], shape (nv,) each.
    palm_max_force
        Normal-force bound of palm contacts [N].
    """
    k = len(kinematics)
    joints = sorted({j for kin in kinematics for j in kin.v_indices})
    palm = [i for i, kin in enumerate(kinematics) if not kin.v_indices]
    column = {j: r for r, j in enumerate(joints)}
    rows = len(joints) + len(palm)
    normal, tangent1, tangent2 = (np.zeros((k, rows)) for _ in range(3))
    for i, kin in enumerate(kinematics):
        cols = [column[j] for j in kin.v_indices]
        normal[i, cols] = kin.jacobian.T @ kin.normal
        tangent1[i, cols] = kin.jacobian.T @ kin.tangent1
        tangent2[i, cols] = kin.jacobian.T @ kin.tangent2
    for r, i in enumerate(palm, start=len(joints)):
        normal[i, r] = 1.0
    lower = np.concatenate([np.asarray(tau_min, dtype=float)[joints], np.full(len(palm), -np.inf)])
    upper = np.concatenate([np.asarray(tau_max, dtype=float)[joints], np.full(len(palm), float(palm_max_force))])
    return ForceLimits(normal, tangent1, tangent2, lower, upper)


def contact_kinematics(
    jacobian: FloatArray, contact: Contact, rotation: FloatArray, v_indices: Sequence[int]
) -> ContactKinematics:
    r"""Express a contact's frame in the hand's root frame: :math:`x_{hand} = R^T x_{object}`.

    Parameters
    ----------
    jacobian
        The finger's contact Jacobian in the hand's root frame, shape (3, n).
    contact
        The contact, in the object frame.
    rotation
        Rotation :math:`R` of the hand's root frame in the object frame, shape (3, 3).
    v_indices
        The finger's joint columns, length n.
    """
    t1, t2 = contact.frame()
    return ContactKinematics(
        jacobian=np.asarray(jacobian, dtype=float),
        normal=rotation.T @ contact.normal,
        tangent1=rotation.T @ t1,
        tangent2=rotation.T @ t2,
        v_indices=tuple(int(j) for j in v_indices),
    )
