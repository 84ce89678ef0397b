r"""What binds at a facet: the contact forces and joint torques resisting a push of Q, and the marginal values.

For facet :math:`f` (default the weakest) its ray problem is re-solved (:mod:`egws.explain.rays`; the l1 pyramid
hull's active facet for a ``"hull"`` or ``"lp"`` result, the exact cones otherwise, so that :math:`s_f` is the
result's; a linf pyramid result is explained with exact cones, whose :math:`s_f` is larger):
its optimal contact forces :math:`F_i` [N] resist a push of :math:`s_f` [N] (:math:`= Q` at the weakest facet) on
the facet, and the joint torques that produce them are

.. math:: \tau = \sum_i J_i^T F_i \quad [\text{N*m}],

for the coupled model the rows :math:`L f` of its limits: the feed-forward torques to command against that push.
A joint binds when :math:`\tau_j` is at :math:`\tau_{\max,j}` or :math:`\tau_{\min,j}`; a contact slides when
:math:`\|f_t\| = \mu f_n > 0`; a contact carries no force when :math:`\|F_i\| \approx 0`.

Marginal values (envelope theorem; :func:`~egws.explain.rays.solve_facets`):

- coupled: :math:`\partial s_f / \partial \tau_{\max,j} = z_j`, the dual of joint j's upper row [N/(N*m)];
- paper: the limits are the per-contact bounds of eq. (4), :math:`f_{c,\max,i} = \sum_j \max(c_{ij}
  \tau_{\min,j}, c_{ij} \tau_{\max,j})` with :math:`c_i = J_i^T (J_i J_i^T)^+ n_i`, so :math:`\partial s_f /
  \partial \tau_{\max,j} = \sum_i (\partial s_f / \partial f_{c,\max,i})\, [c_{ij} > 0]\, c_{ij}`;
- both: :math:`\partial s_f / \partial \mu_i` [N] per contact.

Under the paper model the torques :math:`\tau` are those the forces need (they may exceed the limits: the paper's
bound is per contact); "binding joints" are then the joints with a non-zero marginal value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..arrays import FloatArray, frozen
from ..bounds import normal_force_gain
from .rays import FacetSolution, explained_facet, motor_rows

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..evaluation import GraspQuality
    from ..hand import Hand

__all__ = ["EVALUATE_KEYS", "Binding", "evaluate_entries", "explain", "hold_torques", "weakest_binding"]

#: Relative slack under which a torque limit or a friction cone counts as reached.
ACTIVE = 1e-4

#: A contact force below this fraction of the largest one [N/N] counts as no force.
UNLOADED = 1e-6


@dataclass(frozen=True, eq=False)
class Binding:
    r"""Why a facet's scale is what it is (see the module docstring); JSON through :meth:`to_dict`.

    Attributes
    ----------
    facet
        The facet.
    scale
        :math:`s_f` [N] (Q at the weakest facet), of the result's backend (pyramid hull or exact cones).
    force_model
        ``"coupled"`` or ``"paper"``.
    links
        The link of each contact.
    contact_forces
        :math:`F_i` [N] in the object frame, shape (k, 3).
    joint_names
        The hand's joints, in torque order.
    joint_torques
        :math:`\tau` [N*m], shape (nv,).
    binding_joints
        Joints at a torque limit (coupled) or with a non-zero marginal value (paper), with ``"max"``/``"min"``.
    sliding_contacts, unloaded_contacts
        Indices of contacts at the edge of their friction cone, and of those carrying no force.
    torque_limit, torque_limit_min
        :math:`\partial s_f / \partial \tau_{\max,j}` and :math:`\partial s_f / \partial \tau_{\min,j}`
        [N/(N*m)], shape (nv,).
    friction
        :math:`\partial s_f / \partial \mu_i` [N], shape (k,).
    solution
        The facet's solution (forces in contact frames, every multiplier).
    """

    facet: int
    scale: float
    force_model: str
    links: tuple[str, ...]
    contact_forces: FloatArray
    joint_names: tuple[str, ...]
    joint_torques: FloatArray
    binding_joints: tuple[tuple[str, str], ...]
    sliding_contacts: tuple[int, ...]
    unloaded_contacts: tuple[int, ...]
    torque_limit: FloatArray
    torque_limit_min: FloatArray
    friction: FloatArray
    solution: FacetSolution

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape of ``egws evaluate --json``: contact_forces, joint_torques, binding, sensitivities."""
        names = self.joint_names
        return {
            "facet": self.facet,
            "scale": self.scale,
            "force_model": self.force_model,
            "contact_forces": np.asarray(self.contact_forces).tolist(),
            "joint_torques": {n: float(t) for n, t in zip(names, self.joint_torques, strict=True)},
            "binding": {
                "joints": [name for name, _ in self.binding_joints],
                "limits": [f"{name} {side}" for name, side in self.binding_joints],
                "sliding_contacts": list(self.sliding_contacts),
                "unloaded_contacts": list(self.unloaded_contacts),
            },
            "sensitivities": {
                "torque_limit": {n: float(v) for n, v in zip(names, self.torque_limit, strict=True)},
                "torque_limit_min": {n: float(v) for n, v in zip(names, self.torque_limit_min, strict=True)},
                "friction": [float(v) for v in self.friction],
            },
        }

    def table(self) -> str:
        """Lines for ``egws evaluate``'s table: what binds at the weakest facet, forces, torques, marginal values."""

        def row(label: str, text: str) -> str:
            return f"  {label:16s}{text}"

        joints = ", ".join(f"{n} ({s})" for n, s in self.binding_joints) or "none"
        sliding = ", ".join(f"{i} ({self.links[i]})" for i in self.sliding_contacts) or "none"
        largest = float(np.abs(self.torque_limit).max(initial=0.0))
        marginal = ", ".join(
            f"{n} {v:.4g}"
            for n, v in zip(self.joint_names, self.torque_limit, strict=True)
            if abs(v) > ACTIVE * largest > 0.0
        )
        lines = [
            row("binding joints", joints),
            row("sliding", sliding),
            row("dQ/dtau_max", (marginal or "0") + "  [N/(N*m)]"),
            row("dQ/dmu", ", ".join(f"{v:.4g}" for v in self.friction) + "  [N]"),
            row(
                "joint torques",
                ", ".join(f"{n} {t:+.4f}" for n, t in zip(self.joint_names, self.joint_torques, strict=True))
                + "  [N*m]",
            ),
            row("contact forces", f"[N], object frame, resisting a push of {self.scale:.4g} N on facet {self.facet}"),
        ]
        for link, force in zip(self.links, np.asarray(self.contact_forces), strict=True):
            lines.append(row("", f"{link:24s}  (" + ", ".join(f"{v:+.4f}" for v in force) + ")"))
        return "\n".join(lines)

    def summary(self) -> str:
        """A few lines for a terminal: the binding joints, sliding contacts and the largest marginal value."""
        j = int(np.argmax(np.abs(self.torque_limit))) if len(self.torque_limit) else 0
        lines = [
            f"facet {self.facet}: s = {self.scale:.4g} N ({self.force_model} model, {self.solution.method})",
            "binding joints: " + (", ".join(f"{n} ({s})" for n, s in self.binding_joints) or "none"),
            "sliding contacts: " + (", ".join(f"{i} ({self.links[i]})" for i in self.sliding_contacts) or "none"),
        ]
        if len(self.torque_limit):
            lines.append(f"dQ/dtau_max largest at {self.joint_names[j]}: {self.torque_limit[j]:.4g} N/(N*m)")
        return "\n".join(lines)


def explain(analyzer: GraspAnalyzer, evaluation: GraspQuality, facet: int | None = None) -> Binding:
    r"""The binding limits of a facet (default the weakest) of an evaluated grasp.

    Stages: the facet's force solution (the hull facet, or the facet's conic problem), the joint torques
    :math:`\tau = \sum_i J_i^T f_i` it needs, which limits bind (:func:`_coupled_binding` or
    :func:`_paper_binding`), and which contacts slide or carry nothing (:func:`_contact_states`).

    Parameters
    ----------
    analyzer
        The :class:`~egws.analyzer.GraspAnalyzer` that evaluated the grasp (hand, object, friction, model).
    evaluation
        Its :class:`~egws.evaluation.GraspQuality`; ``evaluation.limits`` holds the coupled limits (``None``:
        the paper's per-contact bounds with the analyzer's aggregation).
    facet
        Any facet index; default ``evaluation.quality.weakest_facet``.

    Raises
    ------
    NoWeakestFacet
        The grasp is not force closure (and no facet was given), or has no contact.
    InvalidInput
        The analyzer's torque model is not ``"joints"`` (motor rows are not named yet).
    """
    from ..simulate.statics import grasp_statics

    chosen, solution = explained_facet(analyzer, evaluation, facet, "explain")
    space = evaluation.quality.space
    assert space is not None  # explained_facet refuses a result without its wrench space
    hand = analyzer.hand
    statics = grasp_statics(
        hand, evaluation.grasp, evaluation.contacts, analyzer.friction, space.reference, analyzer.palm_max_force
    )
    comp = np.asarray(solution.components)
    tau = statics.torques(comp)
    coupled = evaluation.limits is not None
    if coupled:
        d_max, d_min, binding = _coupled_binding(hand, evaluation, solution, tau)
    else:
        d_max, d_min, binding = _paper_binding(hand, evaluation, solution)
    sliding, loaded = _contact_states(np.array([c.friction for c in space.contacts]), comp, solution)
    return Binding(
        facet=chosen,
        scale=float(solution.scale),
        force_model="coupled" if coupled else "paper",
        links=tuple(str(c.link) for c in evaluation.contacts),
        contact_forces=frozen(np.asarray(solution.forces)),
        joint_names=tuple(hand.joint_names),
        joint_torques=frozen(tau),
        binding_joints=tuple(binding),
        sliding_contacts=tuple(int(i) for i in np.flatnonzero(sliding)),
        unloaded_contacts=tuple(int(i) for i in np.flatnonzero(~loaded)),
        torque_limit=frozen(d_max),
        torque_limit_min=frozen(d_min),
        friction=frozen(np.asarray(solution.friction)),
        solution=solution,
    )


Limits = tuple[FloatArray, FloatArray, list[tuple[str, str]]]


def _coupled_binding(hand: Hand, evaluation: GraspQuality, solution: FacetSolution, tau: FloatArray) -> Limits:
    r"""The coupled model's sensitivities of s to the joint limits, and the joints at a limit.

    :math:`\partial s / \partial \tau_{\max}` and :math:`\partial s / \partial \tau_{\min}` are the duals of the
    touching fingers' joint rows; a joint binds where :math:`|\tau_j - \tau_{j,\lim}|` is within :data:`ACTIVE`
    of the limit.
    """
    nv = len(tau)
    d_max, d_min = np.zeros(nv), np.zeros(nv)
    joints = sorted({j for finger in hand.fingers for j in finger.v_indices if _touches(evaluation, finger.name)})
    d_max[joints] = np.asarray(solution.upper)[: len(joints)]
    d_min[joints] = np.asarray(solution.lower)[: len(joints)]
    tau_max, tau_min = np.asarray(hand.tau_max), np.asarray(hand.tau_min)
    binding = [
        (hand.joint_names[j], side)
        for j in joints
        for side, bound in (("max", tau_max[j]), ("min", tau_min[j]))
        if abs(tau[j] - bound) <= ACTIVE * max(abs(bound), 1e-12)
    ]
    return d_max, d_min, binding


def _paper_binding(hand: Hand, evaluation: GraspQuality, solution: FacetSolution) -> Limits:
    """The paper model's torque sensitivities, and the joints whose sensitivity is near the largest.

    Near means within :data:`ACTIVE` of it: the limits its per-contact bounds of eq. (4) come from.
    """
    d_max, d_min = _paper_torque_sensitivity(hand, evaluation.grasp, evaluation, solution)
    scale = max(float(np.abs(d_max).max(initial=0.0)), float(np.abs(d_min).max(initial=0.0)))
    binding = [
        (hand.joint_names[j], side)
        for j in range(len(d_max))
        for side, value in (("max", d_max[j]), ("min", d_min[j]))
        if scale > 0.0 and abs(value) > ACTIVE * scale
    ]
    return d_max, d_min, binding


def _contact_states(
    mu: FloatArray, comp: FloatArray, solution: FacetSolution
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    r"""Which contacts slide, and which carry a load, from the components ``(n, t1, t2)`` [N], shape (k, 3).

    A contact slides on its cone where :math:`\|f_t\| \ge \mu f_n (1 - \text{ACTIVE})`; it is loaded where its
    force is above :data:`UNLOADED` of the largest.
    """
    tangential = np.linalg.norm(comp[:, 1:], axis=1)
    norms = np.linalg.norm(solution.forces, axis=1)
    loaded = norms > UNLOADED * max(float(norms.max(initial=0.0)), 1e-300)
    sliding = loaded & (comp[:, 0] > 0.0) & (tangential >= mu * comp[:, 0] * (1.0 - ACTIVE))
    return sliding, loaded


def weakest_binding(analyzer: GraspAnalyzer, evaluation: GraspQuality) -> Binding | None:
    """:func:`explain` at the weakest facet; ``None`` when nothing binds (not force closure) or for motor rows."""
    if evaluation.quality.weakest_facet is None or not evaluation.contacts:
        return None
    if motor_rows(analyzer, evaluation):
        return None
    return explain(analyzer, evaluation)


#: The entries ``egws evaluate --json`` takes from :meth:`Binding.to_dict` (the weakest facet's).
EVALUATE_KEYS = ("contact_forces", "joint_torques", "binding", "sensitivities")


def evaluate_entries(binding: Binding | None) -> dict[str, Any]:
    """The weakest facet's :data:`EVALUATE_KEYS` for ``egws evaluate --json``; ``null`` each when nothing binds."""
    data = {} if binding is None else binding.to_dict()
    return {key: data.get(key) for key in EVALUATE_KEYS}


def _touches(evaluation: Any, finger: str) -> bool:
    return any(c.finger == finger for c in evaluation.contacts)


def _paper_torque_sensitivity(
    hand: Any, grasp: Any, evaluation: Any, solution: FacetSolution
) -> tuple[FloatArray, FloatArray]:
    r""":math:`\partial s / \partial \tau_{\max}` and :math:`\partial s / \partial \tau_{\min}` through eq. (4)."""
    nv = len(hand.tau_max)
    d_max, d_min = np.zeros(nv), np.zeros(nv)
    if solution.max_force is None:
        return d_max, d_min
    rotation = np.asarray(grasp.base_pose)[:3, :3]
    fingers = {f.name: f for f in hand.fingers}
    for i, raw in enumerate(evaluation.contacts):
        if raw.finger is None:
            continue  # the palm's bound is structural
        cols = list(fingers[raw.finger].v_indices)
        J = hand.contact_jacobian(grasp.q, raw.link, grasp.hand_point(raw))
        c = normal_force_gain(J, rotation.T @ np.asarray(raw.normal))
        g = float(solution.max_force[i])
        d_max[cols] += g * np.where(c > 0.0, c, 0.0)
        d_min[cols] += g * np.where(c < 0.0, c, 0.0)
    return d_max, d_min


def hold_torques(analyzer: Any, grasp: Any, cone_fraction: float = 0.7, torque_fraction: float = 1.0) -> Any:
    r"""The balancing squeeze: joint torques [N*m] that hold the object with the largest margin when nothing pushes.

    The SOCP of :func:`egws.simulate.squeezing.balancing_squeeze` (no physics engine), reused through
    :func:`egws.simulate.squeeze`; ``hold_torques(...).joint_torques`` is ``{joint: N*m}``, a command for the hand.
    """
    from ..simulate import squeeze

    return squeeze(analyzer, grasp, cone_fraction, torque_fraction)
