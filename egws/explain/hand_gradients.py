r"""Gradients of Q with respect to a hand's joint angles and its palm pose, contacts carried by their links.

Each contact point and normal is fixed on its link. A joint velocity :math:`\delta q` moves contact :math:`i` by
:math:`\delta p_i = R\, J_{p,i} \delta q` and turns its link by :math:`\omega_i = R\, J_{\omega,i} \delta q`
(Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobians in the hand's root frame, :math:`R` the root's rotation in the
object frame); a palm twist :math:`\xi = (v, \omega)` in the object frame (:math:`T \leftarrow \exp(\hat\xi) T`)
moves every point by :math:`v + \omega \times p_i` and turns every link by :math:`\omega`. The optimal forces turn
with their links (the exact cone is invariant), so by the envelope theorem (:mod:`egws.explain.gradients`, with
:math:`g_i = F_i \times a_t` and the force prices :math:`h_i`)

.. math::

    \frac{\partial Q}{\partial q} = \sum_i J_{p,i}^T R^T g_i + J_{\omega,i}^T R^T (F_i \times h_i)
        - \eta \cdot \frac{\partial \tau}{\partial q}, \qquad
    \frac{\partial Q}{\partial v} = \sum_i g_i, \quad
    \frac{\partial Q}{\partial \omega} = \sum_i p_i \times g_i + F_i \times h_i .

The limits' dependence on :math:`q` (the coupled rows :math:`\tau(q) = \sum_i J_i(q)^T F_i(q)`, or the paper's
bounds :math:`f_{c,\max,i}(q)` of eq. (4) through :math:`J_i(q)`) is a central finite difference of the contact
Jacobians only (step :data:`JACOBIAN_STEP`), not of Q; a palm twist leaves the limits unchanged (the hand moves
rigidly).

Exact cones are invariant under a spin of the contact frame about the normal, so the forces may turn rigidly with
their links. The pyramid of the hull backend (l1, the paper's model) is not: its edges follow the tangents of
:func:`egws.contacts.tangent_basis`, so for a hull result the turn of a link moves each force through the frame,
:math:`\delta F_i = (f_n I + f_1 \partial t_1/\partial n + f_2 \partial t_2/\partial n)\, (\omega_i \times n_i)`,
and the rotation term :math:`F_i \times h_i` becomes :math:`-[n_i]_\times^T M_i^T h_i` with :math:`M_i` that
matrix.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..evaluation import closed_form_bounds
from ..gws import GraspWrenchSpace
from .gradients import force_prices, tangent_derivatives
from .rays import PYRAMID_METHODS, FacetSolution, NoWeakestFacet, explained_facet

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..evaluation import GraspQuality
    from ..hand import Hand

__all__ = ["HandGradient", "hand_gradient", "moved_grasp", "raw_contacts", "twist_pose"]

#: Step [rad] of the central difference of the contact Jacobians in :math:`q` (the limits' dependence on q).
JACOBIAN_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class HandGradient:
    r"""Gradient of one facet's scale (Q at the weakest) with respect to the hand's configuration and palm pose.

    Attributes
    ----------
    value
        :math:`s_f` [N].
    facet
        The facet.
    joints
        :math:`\partial s / \partial q` [N/rad], shape (nq,), in ``hand.joint_names`` order.
    twist
        :math:`\partial s / \partial \xi` for :math:`\xi = (v, \omega)`: [N/m] for :math:`v`, [N/rad] for
        :math:`\omega`, shape (6,), object frame.
    """

    value: float
    facet: int
    joints: FloatArray
    twist: FloatArray


def twist_pose(pose: FloatArray, twist: FloatArray) -> FloatArray:
    r""":math:`\exp(\hat\xi)\, T` for a twist :math:`\xi = (v, \omega)` [m, rad] in the object frame, shape (4, 4)."""
    xi = np.asarray(twist, dtype=float)
    step = pin.exp6(pin.Motion(xi[:3], xi[3:])).homogeneous
    return np.asarray(step @ np.asarray(pose, dtype=float))


def moved_grasp(hand: Any, grasp: Any, q: FloatArray | None = None, twist: FloatArray | None = None) -> Any:
    r"""The grasp with its contacts carried by their links to configuration ``q`` and the palm moved by ``twist``.

    Each contact's point and normal keep their coordinates in their link's frame; nothing is re-closed.
    """
    q0 = np.asarray(grasp.q, dtype=float)
    q1 = q0 if q is None else np.asarray(q, dtype=float)
    pose1 = np.asarray(grasp.palm_pose) if twist is None else twist_pose(grasp.palm_pose, twist)
    base0 = np.asarray(grasp.base_pose)
    base1 = pose1 @ np.linalg.inv(np.asarray(grasp.palm_pose)) @ base0
    s0, s1 = hand.state(q0), hand.state(q1)

    def carried(c: Any) -> Any:
        motion = base1 @ s1.frame_pose(c.link) @ np.linalg.inv(base0 @ s0.frame_pose(c.link))
        position = motion[:3, :3] @ np.asarray(c.position) + motion[:3, 3]
        return dataclasses.replace(c, position=position, normal=motion[:3, :3] @ np.asarray(c.normal))

    moved = {"contacts": tuple(carried(c) for c in grasp.contacts)}
    if getattr(grasp, "patches", ()):  # the patch contacts (corners of each touching region) move with their links
        moved["patches"] = tuple(carried(c) for c in grasp.patches)
    return dataclasses.replace(
        grasp,
        palm_pose=pose1,
        q=q1,
        base_pose=base1,
        joint_positions=dict(zip(hand.joint_names, q1.tolist(), strict=True)),
        **moved,
    )


def raw_contacts(grasp: Any, contacts: Any) -> list[Any]:
    """The grasp's own contact behind each evaluated contact (a closest point or a patch corner): same link, nearest."""
    pool = tuple(grasp.contacts) + tuple(getattr(grasp, "patches", ()))
    out = []
    for c in contacts:
        same = [r for r in pool if r.link == c.link]
        out.append(min(same, key=lambda r: float(np.linalg.norm(np.asarray(r.position) - np.asarray(c.position)))))
    return out


def _link_jacobians(hand: Any, state: Any, link: str, point: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Point and angular Jacobians (3, nv) of a point fixed on ``link`` (root frame)."""
    state.contact_jacobian(link, point)  # makes the state compute its joint Jacobians
    fid = hand.link_frame_id(link)
    J = pin.getFrameJacobian(hand.model, state.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    r = np.asarray(point) - state.data.oMf[fid].translation
    return J[:3] - np.cross(r, J[3:], axis=0), np.array(J[3:])


def _limit_rows(hand: Any, grasp: Any, contacts: Any, forces: FloatArray, coupled: bool) -> FloatArray:
    r"""The limits as a function of the configuration: :math:`\tau(q)` (coupled, nv) or :math:`f_{c,\max}(q)` (k)."""
    state = hand.state(grasp.q)
    rotation = np.asarray(grasp.base_pose)[:3, :3]
    fingers = {f.name: f for f in hand.fingers}
    tau = np.zeros(hand.nv)
    jacobians, normals, lower, upper, rows, weights = [], [], [], [], [], []
    for i, raw in enumerate(raw_contacts(grasp, contacts)):
        if raw.finger is None:
            continue
        cols = list(fingers[raw.finger].v_indices)
        J = state.contact_jacobian(raw.link, grasp.hand_point(raw))
        tau[cols] += J.T @ (rotation.T @ forces[i]) / raw.engagement  # an engaged contact's rows are J^T / w
        weights.append(raw.engagement)
        jacobians.append(J)
        normals.append(rotation.T @ np.asarray(raw.normal))
        lower.append(np.asarray(hand.tau_min)[cols])
        upper.append(np.asarray(hand.tau_max)[cols])
        rows.append(i)
    if coupled:
        return tau
    fmax = np.zeros(len(contacts))
    if rows:
        fmax[rows] = np.array(weights) * closed_form_bounds(jacobians, np.array(normals), lower, upper)
    return fmax


def hand_gradient(analyzer: GraspAnalyzer, evaluation: GraspQuality, facet: int | None = None) -> HandGradient:
    r"""The gradient of Q (or of facet ``facet``'s scale) of an evaluated grasp w.r.t. q and the palm twist.

    Stages: the facet's solution (:func:`~egws.explain.rays.explained_facet`), the gradient of its scale w.r.t.
    each contact's point and frame and so the palm twist (:func:`_contact_terms`), then w.r.t. the joints
    (:func:`_joint_gradient`: the contacts carried by their links, plus the limit rows' change).

    Parameters
    ----------
    analyzer
        The :class:`~egws.analyzer.GraspAnalyzer` (hand, object, force model).
    evaluation
        Its :class:`~egws.evaluation.GraspQuality` of the grasp.
    facet
        A facet; default the weakest.

    Raises
    ------
    NoWeakestFacet
        The grasp is not force closure, or the facet's scale is unbounded.
    InvalidInput
        The limits are motor rows (``torque_model="motors"``).
    """
    chosen, sol = explained_facet(analyzer, evaluation, facet, "hand_gradient")
    if not np.isfinite(sol.scale):
        raise NoWeakestFacet(f"facet {chosen} resists any push (scale at the cap): no gradient")
    space = evaluation.quality.space
    assert space is not None  # explained_facet refuses a result without its wrench space
    hull = evaluation.quality.method in PYRAMID_METHODS and space.aggregation == "l1"
    g, turn, twist = _contact_terms(space, sol, hull)
    dq = _joint_gradient(analyzer.hand, evaluation, sol, g, turn)
    return HandGradient(float(sol.scale), chosen, frozen(dq), frozen(twist))


def _contact_terms(
    space: GraspWrenchSpace, sol: FacetSolution, hull: bool
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Per contact the gradients w.r.t. the point and the frame turn, and the palm twist's gradient.

    :math:`\partial s / \partial p_i`, shape (k, 3), the frame turn (k, 3) and the twist's (6,): the sum of
    the forces' moments of the wrench dual :math:`y`.
    """
    y = np.asarray(sol.wrench_dual)
    a_t = y[3:] / space.torque_length
    h = force_prices(space, y)
    F = np.asarray(sol.forces)
    p = np.array([c.position for c in space.contacts])
    g = np.cross(F, a_t[None, :])
    turn = _frame_turn(space, sol, h) if hull else np.cross(F, h)
    twist = np.concatenate([g.sum(axis=0), (np.cross(p, g) + turn).sum(axis=0)])
    return g, turn, twist


def _joint_gradient(
    hand: Hand, evaluation: GraspQuality, sol: FacetSolution, g: FloatArray, turn: FloatArray
) -> FloatArray:
    r"""The gradient :math:`\partial s / \partial q`, shape (nq,).

    Each contact moves with its link's Jacobian; the limit rows change as central differences of step
    :data:`JACOBIAN_STEP` give (weighted by the coupled rows' duals, or by the paper's bounds).
    """
    grasp = evaluation.grasp
    rotation = np.asarray(grasp.base_pose)[:3, :3]
    state = hand.state(grasp.q)
    dq = np.zeros(hand.nq)
    for i, raw in enumerate(raw_contacts(grasp, evaluation.contacts)):
        Jp, Jw = _link_jacobians(hand, state, raw.link, grasp.hand_point(raw))
        dq += Jp.T @ (rotation.T @ g[i]) + Jw.T @ (rotation.T @ turn[i])
    coupled = evaluation.limits is not None
    touching = {c.finger for c in evaluation.contacts}
    joints = sorted({v for f in hand.fingers if f.name in touching for v in f.v_indices})
    F = np.asarray(sol.forces)
    for j in range(hand.nq):
        step = np.zeros(hand.nq)
        step[j] = JACOBIAN_STEP
        rows = [_carried_rows(hand, grasp, evaluation.contacts, F, sign * step, coupled) for sign in (1.0, -1.0)]
        d_rows = (rows[0] - rows[1]) / (2.0 * JACOBIAN_STEP)
        if coupled:
            dq[j] -= float(np.asarray(sol.limit_dual)[: len(joints)] @ d_rows[joints])
        elif sol.max_force is not None:
            dq[j] += float(np.asarray(sol.max_force) @ d_rows)
    return dq


def _frame_turn(space: Any, sol: FacetSolution, h: FloatArray) -> FloatArray:
    r""":math:`\partial s / \partial \omega_i` of link turns, the forces following the contact frames, (k, 3)."""
    out = np.zeros((len(space.contacts), 3))
    comp = np.asarray(sol.components)
    for i, c in enumerate(space.contacts):
        dt1, dt2 = tangent_derivatives(c)
        M = comp[i, 0] * np.eye(3) + comp[i, 1] * dt1 + comp[i, 2] * dt2
        n = np.asarray(c.normal)
        skew = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
        out[i] = (-skew).T @ (M.T @ h[i])
    return out


def _carried_rows(
    hand: Any, grasp: Any, contacts: Any, forces: FloatArray, dq: FloatArray, coupled: bool
) -> FloatArray:
    """The limit rows at ``q + dq`` with the contacts and forces carried by their links."""
    moved = moved_grasp(hand, grasp, np.asarray(grasp.q) + dq)
    turned = np.zeros_like(forces)
    s0, s1 = hand.state(grasp.q), hand.state(moved.q)
    R = np.asarray(grasp.base_pose)[:3, :3]
    for i, c in enumerate(contacts):
        r = (s1.frame_pose(c.link) @ np.linalg.inv(s0.frame_pose(c.link)))[:3, :3]
        turned[i] = R @ r @ R.T @ forces[i]
    return _limit_rows(hand, moved, contacts, turned, coupled)
