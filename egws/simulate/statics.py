r"""The statics of a closed grasp: its contact forces' constraints, and the coupled joint torques that hold a load.

Contact :math:`i` pushes on the object with :math:`f_i = f_{n,i} n_i + f_{1,i} t_{1,i} + f_{2,i} t_{2,i}` [N]
(inward normal, egws's contact frame); about the centre of mass the contacts exert
:math:`\sum_i G_i f_i` with :math:`G_i = [I_3;\ [p_i - c]_\times]`, and the fingers need the joint torques
:math:`\tau = \sum_i J_i^T f_i / w_i` [N*m] (the coupled model of :func:`egws.bounds.coupled_limits`: contacts of a
finger share its joints; a contact of engagement :math:`w_i < 1`, :mod:`egws.closing.engagement`, delivers its force
at the torque cost :math:`f_i / w_i` and its normal force is capped by its structural row, as in the evaluation,
:func:`egws.limits.engaged_limits`, so that the statics hold the load egws predicts).

The cvxpy expressions of the contact forces (joint torques, friction cones, net wrench) are shared by the
balancing squeeze of no load (:mod:`egws.simulate.squeezing`) and the fed schedule (:mod:`egws.simulate.schedule`).

Holding a load (the coupled statics). For a unit load wrench :math:`w` (a push on a facet, or gravity),

.. math::

    s^\star = \max_{f, s}\ s \quad \text{s.t.}\quad \sum_i G_i f_i = -s\, w,\quad
    \|(f_{1,i}, f_{2,i})\| \le \mu f_{n,i},\quad \tau_{\min} \le \sum_i J_i^T f_i \le \tau_{\max},

which is egws's coupled facet force :math:`s_f` [N]; its torques :math:`\tau^\star` are the feed-forward of the
load. Between the squeeze (:math:`s = 0`) and :math:`s^\star` the convex combination
:math:`\tau(s) = \tau_0 + (s / s^\star)(\tau^\star - \tau_0)` holds :math:`s\, w` within every limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, cast

import cvxpy as cp
import numpy as np

from ..arrays import FloatArray, frozen
from ..contacts import Contact, contact_wrench_maps
from ..limits import PALM_MAX_FORCE, contact_kinematics, coupled_limits, structural_caps
from ..solvers import solve
from ._mujoco import SimulationError

if TYPE_CHECKING:
    from ..closing import Grasp
    from ..hand import Hand
    from .squeezing import Squeeze


@dataclass(frozen=True)
class GraspStatics:
    r"""What the statics need of a closed grasp, in the object frame.

    Attributes
    ----------
    contacts
        The contacts (position [m], inward normal, friction, link), shape k.
    maps
        Wrench of a unit force along each contact-frame axis, :math:`G_i [n_i\ t_{1,i}\ t_{2,i}]`, shape (k, 6, 3).
    torque_maps
        Joint torque of each contact-frame force component, shape (k, 3, nv) [N*m/N = m]; an engaged contact's
        rows are divided by its weight :math:`w_i` (:func:`egws.limits.engaged_limits`).
    tau_min, tau_max
        Torque limits of the hand [N*m], shape (nv,).
    palm
        Contacts on the palm (no joint), whose normal force is capped at ``palm_max_force``.
    palm_max_force
        Structural bound of palm contacts [N].
    joint_names
        The hand's joints, in torque order.
    reference
        Centre of mass the wrenches are taken about [m], shape (3,).
    caps
        Further normal-force caps ``(contact, cap [N])``: a fading contact's structural row
        :math:`f_{n,i} \le F w_i / (1 - w_i)` (:func:`egws.limits.structural_caps`) and a fading palm contact's
        :math:`w_i F`; none without engagement.
    """

    contacts: tuple[Contact, ...]
    maps: FloatArray
    torque_maps: FloatArray
    tau_min: FloatArray
    tau_max: FloatArray
    palm: tuple[int, ...]
    palm_max_force: float
    joint_names: tuple[str, ...]
    reference: FloatArray
    caps: tuple[tuple[int, float], ...] = ()

    @property
    def normal_caps(self) -> dict[int, float]:
        """``{contact: cap [N]}`` of every capped normal force: the palm's ``palm_max_force`` and :attr:`caps`."""
        out = dict.fromkeys(self.palm, self.palm_max_force)
        for i, cap in self.caps:
            out[i] = min(out.get(i, np.inf), cap)
        return out

    @property
    def friction(self) -> FloatArray:
        """Friction coefficient of each contact, shape (k,)."""
        return np.array([c.friction for c in self.contacts])

    def torques(self, forces: FloatArray) -> FloatArray:
        r"""Joint torques :math:`\tau = \sum_i J_i^T f_i / w_i` [N*m] (nv,) of contact-frame forces (k, 3) [N]."""
        return np.asarray(np.einsum("kc,kcj->j", np.asarray(forces), self.torque_maps), dtype=float)

    def wrench(self, forces: FloatArray) -> FloatArray:
        r"""Net wrench :math:`\sum_i G_i f_i` [N; N*m] about the centre of mass, shape (6,)."""
        return np.asarray(np.einsum("kc,kwc->w", np.asarray(forces), self.maps), dtype=float)

    def world_forces(self, forces: FloatArray) -> FloatArray:
        """Contact forces as vectors in the object frame [N], shape (k, 3)."""
        frames = np.stack([np.column_stack([c.normal, *c.frame()]) for c in self.contacts])
        return np.asarray(np.einsum("kxc,kc->kx", frames, np.asarray(forces)), dtype=float)


def grasp_statics(
    hand: Hand,
    grasp: Grasp,
    contacts: Sequence[Contact],
    friction: float,
    reference: FloatArray,
    palm_max_force: float = PALM_MAX_FORCE,
) -> GraspStatics:
    """Build the statics of a closed grasp from its evaluated contacts and the hand's Jacobians.

    Parameters
    ----------
    hand
        The :class:`egws.Hand` the grasp was closed with.
    grasp
        The :class:`egws.Grasp` (configuration ``q`` and ``base_pose``).
    contacts
        The contacts that entered the GWS (``GraspQuality.contacts``: link, position, normal, engagement).
    friction
        Coulomb coefficient of the contacts, capped by each contact's own (``Contact.friction``, which the
        coupled model narrows near creases of the mesh, :mod:`egws.creases`).
    reference
        The object's centre of mass [m], shape (3,).
    palm_max_force
        Structural bound of palm contacts [N].
    """
    if not contacts:
        raise SimulationError("the grasp has no contact that can push: there is nothing to simulate")
    base = np.asarray(grasp.base_pose, dtype=float)
    rotation = base[:3, :3]
    in_hand = (np.array([c.position for c in contacts], dtype=float) - base[:3, 3]) @ rotation  # R^T (x_O - p)
    fingers = {f.name: f for f in hand.fingers}
    kinematics, egws_contacts, palm = [], [], []
    for i, raw in enumerate(contacts):
        contact = raw if raw.friction <= friction else replace(raw, friction=friction)
        finger = fingers.get(raw.finger) if raw.finger is not None else None
        J = hand.contact_jacobian(grasp.q, str(raw.link), in_hand[i])
        columns = () if finger is None else tuple(finger.v_indices)
        kinematics.append(contact_kinematics(J, contact.normal, rotation, columns))
        egws_contacts.append(contact)
        if not columns:
            palm.append(i)
    tau_min, tau_max = np.asarray(hand.tau_min, dtype=float), np.asarray(hand.tau_max, dtype=float)
    limits = coupled_limits(kinematics, tau_min, tau_max, palm_max_force)
    joints = sorted({j for kin in kinematics for j in kin.v_indices})
    k, nv = len(contacts), len(tau_min)
    torque_maps = np.zeros((k, 3, nv))
    for c, rows in enumerate((limits.normal, limits.tangent1, limits.tangent2)):
        torque_maps[:, c, joints] = np.asarray(rows)[:, : len(joints)]
    weights = np.array([float(raw.engagement) for raw in contacts])
    torque_maps /= weights[:, None, None]
    frames = np.stack([np.column_stack([c.normal, *c.frame()]) for c in egws_contacts])
    maps = np.einsum("kwx,kxc->kwc", contact_wrench_maps(egws_contacts, np.asarray(reference)), frames)
    return GraspStatics(
        contacts=tuple(egws_contacts),
        maps=frozen(maps),
        torque_maps=frozen(torque_maps),
        tau_min=frozen(tau_min),
        tau_max=frozen(tau_max),
        palm=tuple(palm),
        palm_max_force=float(palm_max_force),
        joint_names=tuple(hand.joint_names),
        reference=frozen(np.asarray(reference, dtype=float)),
        caps=_engagement_caps(weights, palm, float(palm_max_force)),
    )


def _engagement_caps(weights: FloatArray, palm: Sequence[int], structural: float) -> tuple[tuple[int, float], ...]:
    r"""The normal-force caps of fading contacts (weights :math:`w_i < 1`, shape (k,)), as in the evaluation.

    As :func:`~egws.limits.engaged_limits` has them: a finger contact gets its structural row
    :math:`F w_i / (1 - w_i)`; a palm contact's row :math:`f_{n,i} / w_i \le F` is the cap :math:`w_i F`, the
    lower of its two (:math:`F` = ``structural`` [N]).
    """
    fading = np.flatnonzero(np.asarray(weights) < 1.0)
    caps = structural_caps(np.asarray(weights)[fading], structural)
    on_palm = set(palm)
    return tuple(
        (int(i), float(weights[i] * structural if i in on_palm else cap))
        for i, cap in zip(fading.tolist(), caps.tolist(), strict=True)
    )


def joint_torques(statics: GraspStatics, forces: cp.Variable) -> cp.Expression:
    r"""The cvxpy expression of :math:`\tau = \sum_i J_i^T f_i` [N*m], shape (nv,)."""
    maps = statics.torque_maps
    tau = forces[:, 0] @ maps[:, 0, :] + forces[:, 1] @ maps[:, 1, :] + forces[:, 2] @ maps[:, 2, :]
    return cast(cp.Expression, tau)  # cvxpy types its operators' results as Any


def used_joints(statics: GraspStatics) -> np.ndarray:
    """The joints some contact force loads, shape (u,)."""
    return np.flatnonzero(np.any(statics.torque_maps != 0.0, axis=(0, 1)))


def torque_constraints(statics: GraspStatics, forces: cp.Variable, fraction: float) -> list[cp.Constraint]:
    r"""Joint limits on :math:`\sum_i J_i^T f_i / w_i` and the normal-force caps (:attr:`GraspStatics.normal_caps`)."""
    tau, used = joint_torques(statics, forces), used_joints(statics)
    constraints: list[cp.Constraint] = []
    if used.size:
        constraints += [tau[used] >= fraction * statics.tau_min[used], tau[used] <= fraction * statics.tau_max[used]]
    constraints += [forces[i, 0] <= cap for i, cap in statics.normal_caps.items()]
    return constraints


def cone_constraints(statics: GraspStatics, forces: cp.Variable, fraction: float) -> list[cp.Constraint]:
    r"""Friction cones :math:`\|(f_{1,i}, f_{2,i})\| \le \kappa \mu_i f_{n,i}`."""
    mu = statics.friction
    return [cp.SOC(fraction * mu[i] * forces[i, 0], forces[i, 1:]) for i in range(len(statics.contacts))]


def net_wrench(statics: GraspStatics, forces: cp.Variable) -> cp.Expression:
    r"""The cvxpy expression of :math:`\sum_i G_i f_i` [N; N*m], shape (6,)."""
    total = forces[0] @ statics.maps[0].T
    for i in range(1, len(statics.contacts)):
        total = total + forces[i] @ statics.maps[i].T
    return cast(cp.Expression, total)


@dataclass(frozen=True)
class Hold:
    r"""The coupled statics of one load: the largest scale and the joint torques that hold it.

    Attributes
    ----------
    scale
        :math:`s^\star` [N] (``inf`` when the grasp holds any multiple of the load).
    forces
        Contact-frame forces at :math:`s^\star` [N], shape (k, 3) (NaN when unbounded).
    torques
        Their joint torques :math:`\tau^\star` [N*m], shape (nv,).
    """

    scale: float
    forces: FloatArray
    torques: FloatArray

    def feed_forward(self, squeeze: Squeeze, magnitude: float) -> FloatArray:
        r"""Joint torques for a load of ``magnitude`` [N]: :math:`\tau_0 + (s / s^\star)(\tau^\star - \tau_0)`."""
        if not np.isfinite(self.scale) or self.scale <= 0.0:
            return np.asarray(squeeze.torques).copy()
        return squeeze.torques + (magnitude / self.scale) * (self.torques - squeeze.torques)


def coupled_hold(statics: GraspStatics, wrench: FloatArray) -> Hold:
    """Solve the coupled statics of the module docstring for a unit load wrench [N; N*m] about the centre of mass."""
    k = len(statics.contacts)
    forces, s = cp.Variable((k, 3)), cp.Variable(nonneg=True)
    w = np.asarray(wrench, dtype=float)
    constraints = [net_wrench(statics, forces) == -s * w]
    constraints += cone_constraints(statics, forces, 1.0) + torque_constraints(statics, forces, 1.0)
    problem = cp.Problem(cp.Maximize(s), constraints)
    status = solve(problem, name="coupled statics SOCP", accept=("optimal", "unbounded"))
    nv = len(statics.tau_min)
    if status == "unbounded":
        return Hold(float("inf"), frozen(np.full((k, 3), np.nan)), frozen(np.zeros(nv)))
    value = np.asarray(forces.value)
    return Hold(float(np.asarray(s.value)), frozen(value), frozen(statics.torques(value)))
