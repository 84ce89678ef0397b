r"""Contact force bounds from joint torque limits: the paper's eqs. (1)-(4), and the coupled whole-hand limits.

Per contact (the paper). A finger with Jacobian :math:`J \in \mathbb{R}^{3 \times n}` at the contact point balances
a contact force :math:`f` [N] with the joint torques :math:`\tau = J^T f` [N*m] (eq. 1). Inverting with the
Moore-Penrose pseudo-inverse, :math:`f = (J J^T)^+ J \tau` (eq. 2, which stays defined when :math:`J J^T` is
singular, e.g. on a proximal link), and the largest normal force the torque limits allow is the linear program

.. math::

    f_{c,\max} = \max_\tau\ n \cdot (J J^T)^+ J \tau \quad \text{s.t.}\quad
    \tau_{\min} \le \tau \le \tau_{\max} \qquad \text{(eqs. 3-4)},

solved in closed form by :func:`max_normal_force` (the hot path) and as a cvxpy LP by :class:`ForceBoundLP` (the
documented reference).

Coupled (beyond the paper). Contacts on one finger share its joints, so instead of one bound per contact the
finger's torques must satisfy :math:`\tau_{\min} \le \sum_{i \in \text{finger}} J_i^T f_i \le \tau_{\max}`. Two
contacts on one finger then compete for the same torque, where the per-contact model lets each use all of it;
on the other hand a force the finger's structure carries (in the null space of :math:`J_i^T`) costs no torque.
Those limits live in :mod:`egws.limits` (:func:`~egws.limits.coupled_limits`), re-exported here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .arrays import FloatArray
from .exceptions import InvalidInput
from .limits import PALM_MAX_FORCE, ContactKinematics, contact_kinematics, coupled_limits

if TYPE_CHECKING:
    import cvxpy as cp

__all__ = [
    "PALM_MAX_FORCE",
    "ContactKinematics",
    "ForceBoundLP",
    "box_maximum",
    "contact_kinematics",
    "coupled_limits",
    "max_normal_force",
    "normal_force_gain",
]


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


def _check_columns(J: FloatArray) -> int:
    n = int(np.shape(J)[1])
    if n == 0:
        raise InvalidInput("a contact Jacobian with no joint column has no torque-limited force bound")
    return n


def max_normal_force(J: FloatArray, normal: FloatArray, tau_min: FloatArray, tau_max: FloatArray) -> float:
    r"""Eq. (4) in closed form, the hot path: :math:`f_{c,\max} = \sum_j \max(c_j \tau_{\min,j}, c_j \tau_{\max,j})`.

    The LP of eq. (4) maximises the linear objective :math:`c \cdot \tau`, :math:`c = J^T (J J^T)^+ n`
    (:func:`normal_force_gain`), over the box of torque limits, whose maximum is reached at a corner chosen joint by
    joint (:func:`box_maximum`). :class:`ForceBoundLP` solves the same LP with Clarabel; both agree to 1e-7.

    Parameters
    ----------
    J
        Contact Jacobian, shape (3, n) [m/rad], n >= 1.
    normal
        Inward unit normal in the Jacobian's frame, shape (3,).
    tau_min, tau_max
        Joint torque limits of the finger's joints [N*m], shape (n,) each.

    Returns
    -------
    float
        :math:`f_{c,\max}` [N].
    """
    _check_columns(J)
    return box_maximum(normal_force_gain(J, normal), np.asarray(tau_min, dtype=float), np.asarray(tau_max, dtype=float))


class ForceBoundLP:
    r"""The paper's eq. (4) as cvxpy linear programs, the documented reference of :func:`max_normal_force`.

    Compiled once per joint count and re-solved with Clarabel: the gain :math:`c` and the torque limits are
    Parameters, so every contact of every grasp reuses the compiled problem of its finger's size. cvxpy is imported
    on the first solve.
    """

    def __init__(self) -> None:
        self._problems: dict[int, tuple[cp.Problem, cp.Parameter, cp.Parameter, cp.Parameter]] = {}

    def _problem(self, n: int) -> tuple[cp.Problem, cp.Parameter, cp.Parameter, cp.Parameter]:
        if n not in self._problems:
            import cvxpy as cp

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
        from .solvers import solve

        problem, gain, lower, upper = self._problem(_check_columns(J))
        gain.value = normal_force_gain(J, normal)
        lower.value = np.asarray(tau_min, dtype=float)
        upper.value = np.asarray(tau_max, dtype=float)
        solve(problem, name="force bound LP", backend="force bound")
        value: Any = problem.value
        return float(value)
