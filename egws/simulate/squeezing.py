r"""The balancing squeeze: the joint torques that hold a closed grasp's object in equilibrium when nothing pushes.

Contact forces, cones and joint torques are those of :class:`~egws.simulate.statics.GraspStatics`.

The preload the servos hold while nothing pushes is the second-order cone program

.. math::

    \max_{f, t}\ t \quad \text{s.t.}\quad \sum_i G_i f_i = 0,\quad
    \|(f_{1,i}, f_{2,i})\| \le \kappa \mu f_{n,i},\quad f_{n,i} \ge t,\quad
    \rho\,\tau_{\min} \le \sum_i J_i^T f_i \le \rho\,\tau_{\max},

an internal force with the largest smallest normal force, :math:`\kappa` = ``squeeze_cone_fraction`` away from
sliding and within :math:`\rho` = ``squeeze_torque_fraction`` of the torque range.

When no internal force presses every contact, :func:`least_violation_squeeze` gives the forces closest to
balancing; :func:`best_squeeze` takes whichever exists.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from ..arrays import FloatArray, frozen
from ..exceptions import SolverFailed
from ..solvers import solve
from ._mujoco import SimulationError
from .statics import GraspStatics, cone_constraints, joint_torques, net_wrench, torque_constraints, used_joints

#: Kinds of :class:`Squeeze`: name -> what it is.
SQUEEZE_KINDS: dict[str, str] = {
    "balanced": "an internal force: zero net wrench, every contact pressed (the SOCP of the module docstring)",
    "least violation": "no internal force presses every contact: the forces of unit normal force or more with the "
    "smallest net wrench, scaled to the torque limits (:func:`least_violation_squeeze`)",
}


@dataclass(frozen=True)
class Squeeze:
    r"""Joint torques that hold the object in equilibrium when nothing pushes: a command a user can send to the hand.

    Attributes
    ----------
    joint_names
        The hand's joints, in torque order.
    torques
        Joint torques :math:`\tau_0` [N*m], shape (nv,).
    forces
        Contact forces in the contact frames :math:`(f_n, f_1, f_2)` [N], shape (k, 3).
    contact_forces
        The same forces as vectors in the object frame [N], shape (k, 3).
    min_normal_force
        The smallest normal force [N] (the objective).
    net_wrench
        Residual :math:`\sum_i G_i f_i` [N; N*m], shape (6,): zero up to the solver's tolerance for a
        ``"balanced"`` squeeze, the least there is for a ``"least violation"`` one.
    kind
        A key of :data:`SQUEEZE_KINDS`.
    """

    joint_names: tuple[str, ...]
    torques: FloatArray
    forces: FloatArray
    contact_forces: FloatArray
    min_normal_force: float
    net_wrench: FloatArray
    kind: str = "balanced"

    @property
    def joint_torques(self) -> dict[str, float]:
        """``{joint name: torque [N*m]}``, the command for the hand's torque or servo interface."""
        return {name: float(t) for name, t in zip(self.joint_names, self.torques, strict=True)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {
            "kind": self.kind,
            "joint_torques": self.joint_torques,
            "contact_forces": self.contact_forces.tolist(),
            "min_normal_force": self.min_normal_force,
            "net_wrench": self.net_wrench.tolist(),
        }


def _squeeze(statics: GraspStatics, forces: FloatArray, kind: str) -> Squeeze:
    """The :class:`Squeeze` of contact-frame forces (k, 3) [N]."""
    return Squeeze(
        joint_names=statics.joint_names,
        torques=frozen(statics.torques(forces)),
        forces=frozen(forces),
        contact_forces=frozen(statics.world_forces(forces)),
        min_normal_force=float(np.min(forces[:, 0])),
        net_wrench=frozen(statics.wrench(forces)),
        kind=kind,
    )


def balancing_squeeze(statics: GraspStatics, cone_fraction: float = 0.7, torque_fraction: float = 1.0) -> Squeeze:
    """Solve the squeeze SOCP of the module docstring.

    Raises
    ------
    SimulationError
        No internal force presses every contact (the contacts cannot balance one another).
    """
    k = len(statics.contacts)
    forces, t = cp.Variable((k, 3)), cp.Variable()
    constraints = [net_wrench(statics, forces) == 0, forces[:, 0] >= t]
    constraints += cone_constraints(statics, forces, cone_fraction) + torque_constraints(
        statics, forces, torque_fraction
    )
    problem = cp.Problem(cp.Maximize(t), constraints)
    try:
        solve(problem, name="balancing squeeze SOCP")
    except SolverFailed as exn:
        raise SimulationError(f"no balancing squeeze: {exn}") from exn
    best = float(np.asarray(t.value))
    if not best > 1e-6:
        raise SimulationError(
            f"no balancing squeeze: the contacts cannot press one another (best smallest normal force {best:.3g} N)"
        )
    return _squeeze(statics, np.asarray(forces.value, dtype=float), "balanced")


def least_violation_squeeze(statics: GraspStatics, cone_fraction: float = 0.7, torque_fraction: float = 1.0) -> Squeeze:
    r"""The squeeze that comes closest to balancing when no internal force presses every contact.

    With :math:`D = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L)` (:math:`L` the largest distance of a contact from the
    centre of mass [m]) the forces of one unit of normal force or more that leave the smallest net wrench,

    .. math::

        f^\circ = \arg\min_f\ \Big\| D \sum_i G_i f_i \Big\| \quad \text{s.t.}\quad f_{n,i} \ge 1,\quad
        \|(f_{1,i}, f_{2,i})\| \le \kappa \mu f_{n,i},\quad
        \tau_j \ge 0 \text{ where } \tau_{\min,j} = 0,\quad \tau_j \le 0 \text{ where } \tau_{\max,j} = 0,

    are scaled by the largest :math:`\lambda` that keeps :math:`\lambda \sum_i J_i^T f^\circ_i` within
    :math:`\rho` of the torque limits and the palm's normal forces below their cap. Every constraint but the
    last two is homogeneous, so :math:`\lambda f^\circ` has the least relative net wrench at its squeeze; the
    object then moves under the residual :attr:`Squeeze.net_wrench` until the contacts balance it (or it does not
    settle: :func:`egws.simulate.simulate` says which).

    Raises
    ------
    SimulationError
        No force presses every contact within the cones and the torques' signs, or nothing bounds the scale.
    """
    k = len(statics.contacts)
    positions = np.array([c.position for c in statics.contacts], dtype=float)
    lever = max(float(np.max(np.linalg.norm(positions - statics.reference, axis=1))), 1e-9)
    scale = np.r_[np.ones(3), np.full(3, 1.0 / lever)]
    forces, residual = cp.Variable((k, 3)), cp.Variable()
    tau, used = joint_torques(statics, forces), used_joints(statics)
    constraints = [cp.SOC(residual, net_wrench(statics, forces) @ np.diag(scale)), forces[:, 0] >= 1.0]
    constraints += cone_constraints(statics, forces, cone_fraction)
    constraints += [tau[j] >= 0.0 for j in used.tolist() if statics.tau_min[j] == 0.0]
    constraints += [tau[j] <= 0.0 for j in used.tolist() if statics.tau_max[j] == 0.0]
    problem = cp.Problem(cp.Minimize(residual), constraints)
    try:
        solve(problem, name="least-violation squeeze SOCP")
    except SolverFailed as exn:
        raise SimulationError(f"no squeeze: no force presses every contact ({exn})") from exn
    unit = np.asarray(forces.value, dtype=float)
    torques = statics.torques(unit)
    room = [
        torque_fraction * (statics.tau_max[j] if torques[j] > 0.0 else statics.tau_min[j]) / torques[j]
        for j in used.tolist()
        if abs(torques[j]) > 1e-12
    ]
    room += [cap / unit[i, 0] for i, cap in statics.normal_caps.items()]
    if not room:
        raise SimulationError("no squeeze: no joint torque and no palm cap bounds the contact forces")
    return _squeeze(statics, min(room) * unit, "least violation")


def best_squeeze(statics: GraspStatics, cone_fraction: float = 0.7, torque_fraction: float = 1.0) -> Squeeze:
    """:func:`balancing_squeeze`, or :func:`least_violation_squeeze` when no internal force presses every contact.

    Raises
    ------
    SimulationError
        Neither exists (see :func:`least_violation_squeeze`).
    """
    try:
        return balancing_squeeze(statics, cone_fraction, torque_fraction)
    except SimulationError:
        return least_violation_squeeze(statics, cone_fraction, torque_fraction)
