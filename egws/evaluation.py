r"""The evaluation of a closed grasp: each contact's force bound (eq. 4) and the results of the facade.

For a contact on a finger with Jacobian :math:`J \in \mathbb{R}^{3 \times n}` [m/rad] at the contact point
and inward normal :math:`n`, the largest normal force the joint torque box allows is (:mod:`egws.bounds`)

.. math::

    f_{c,\max} = \max_{\tau_{\min} \le \tau \le \tau_{\max}} c \cdot \tau
    = \sum_j \max(c_j \tau_{\min,j},\ c_j \tau_{\max,j}), \qquad c = J^T (J J^T)^+ n,

in closed form for every contact of a grasp at once (``bounds="closed_form"``, :func:`closed_form_bounds`, well
under 0.2 ms per grasp) or as one cvxpy LP of the paper's eq. (4) per contact (``bounds="lp"``, the reference,
about 1 ms each); the two agree to 1e-7.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .arrays import FloatArray, frozen
from .bounds import ContactKinematics, ForceBoundLP, contact_kinematics
from .closing.grasp import Grasp, GraspContact, ValueResult
from .contacts import MAX_FORCE, Contact
from .exceptions import InvalidHand
from .gws import ForceLimits
from .hand import Finger, HandState
from .mesh import ObjectModel
from .quality import QualityResult
from .tolerances import TOL

__all__ = [
    "FORCE_BOUNDS",
    "ForceBound",
    "GraspQuality",
    "bound_contacts",
    "closed_form_bounds",
    "lp_bounds",
    "no_contact_result",
]

#: :math:`f_{c,\max}` [N] of k contacts, shape (k,), from their Jacobians (3, n_i), inward normals (k, 3) in the
#: Jacobians' frame and torque limits (n_i,) of their fingers' joints [N*m].
ForceBound = Callable[[Sequence[FloatArray], FloatArray, Sequence[FloatArray], Sequence[FloatArray]], FloatArray]


def closed_form_bounds(
    jacobians: Sequence[FloatArray], normals: FloatArray, lower: Sequence[FloatArray], upper: Sequence[FloatArray]
) -> FloatArray:
    r"""Eq. (4) in closed form for k contacts at once (:func:`egws.bounds.max_normal_force`, batched), shape (k,).

    The Jacobians are padded with zero columns to the widest finger, :math:`J_i \in \mathbb{R}^{3 \times m}`: a
    zero column adds nothing to :math:`J_i J_i^T` and has gain :math:`c_{ij} = 0`, so it adds nothing to

    .. math:: f_{c,\max,i} = \sum_j \max(c_{ij} \tau_{\min,ij},\ c_{ij} \tau_{\max,ij}),
        \qquad c_i = J_i^T (J_i J_i^T)^+ n_i,

    and the k pseudo-inverses are one stacked call.

    Parameters
    ----------
    jacobians
        Contact Jacobians, shape (3, n_i) each [m/rad], n_i >= 1.
    normals
        Inward unit normals in the Jacobians' frame, shape (k, 3).
    lower, upper
        Torque limits of each contact's finger joints [N*m], shape (n_i,) each.
    """
    k = len(jacobians)
    width = max((int(np.shape(J)[1]) for J in jacobians), default=0)
    if k == 0 or width == 0:
        return np.zeros(k)
    J = np.zeros((k, 3, width))
    lo, hi = np.zeros((k, width)), np.zeros((k, width))
    for i, (Ji, li, ui) in enumerate(zip(jacobians, lower, upper, strict=True)):
        n_i = int(np.shape(Ji)[1])
        J[i, :, :n_i], lo[i, :n_i], hi[i, :n_i] = Ji, li, ui
    y = np.einsum("kab,kb->ka", np.linalg.pinv(J @ J.transpose(0, 2, 1)), np.asarray(normals, dtype=float))
    c = np.einsum("kaj,ka->kj", J, y)
    out: FloatArray = np.maximum(c * lo, c * hi).sum(axis=1)
    return out


def lp_bounds() -> ForceBound:
    """The reference: one cvxpy LP of eq. (4) per contact (:class:`egws.bounds.ForceBoundLP`, compiled once)."""
    lp = ForceBoundLP()

    def bounds(
        jacobians: Sequence[FloatArray], normals: FloatArray, lower: Sequence[FloatArray], upper: Sequence[FloatArray]
    ) -> FloatArray:
        return np.array([lp.max_normal_force(*args) for args in zip(jacobians, normals, lower, upper, strict=True)])

    return bounds


#: How the analyzer bounds the contacts' normal forces: a name -> a maker of the bound function.
FORCE_BOUNDS: dict[str, Callable[[], ForceBound]] = {
    "closed_form": lambda: closed_form_bounds,
    "lp": lp_bounds,
}


@dataclass(frozen=True, eq=False)
class GraspQuality(ValueResult):
    r"""Quality of one closed grasp; it pickles and compares by value.

    Attributes
    ----------
    grasp
        The closed grasp (joint positions, palm pose, raw contacts).
    contacts
        The contacts that entered the GWS, with their force bounds :math:`w f_{c,\max}` [N], friction, link,
        finger, facet and engagement :math:`w` (object frame): what :func:`~egws.quality.grasp_quality` takes.
    quality
        The ray-shooting result (Q, weakest facet, facet forces, epsilon...).
    left_out
        Contacts left out, with why (a link that cannot push along the normal).
    timings
        Seconds per stage: ``jacobians``, ``bounds``, ``quality``, ``total``, and ``closing`` (the pose search
        and the closing) from :meth:`~egws.analyzer.GraspAnalyzer.grasp`, whose ``total`` includes it.
    limits
        The shared joint-torque limits of the coupled model (``None`` for the paper's per-contact bounds).
    """

    grasp: Grasp
    contacts: tuple[Contact, ...]
    quality: QualityResult
    left_out: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict, compare=False)
    limits: ForceLimits | None = None

    @property
    def q(self) -> float:
        """Q [N]."""
        return self.quality.q

    @property
    def force_closure(self) -> bool:
        """Whether the contacts make a force-closure grasp."""
        return self.quality.force_closure

    @property
    def reason(self) -> str | None:
        """Why Q is zero, if it is."""
        return self.grasp.reason if self.grasp.reason and not self.contacts else self.quality.reason


@dataclass
class BoundedContacts:
    """The contacts of a grasp that can push, their kinematics, those left out, and the stage times [s]."""

    kinematics: list[ContactKinematics] = field(default_factory=list)
    contacts: list[Contact] = field(default_factory=list)
    left_out: list[str] = field(default_factory=list)
    jacobians: float = 0.0
    bounds: float = 0.0


def bound_contacts(
    state: HandState, grasp: Grasp, friction: float | FloatArray, palm_max_force: float, bound: ForceBound
) -> BoundedContacts:
    r"""Each contact's Jacobian in the hand's root frame and its force bound :math:`f_{c,\max}` [N].

    ``friction`` is one Coulomb coefficient for every contact or one per contact of ``grasp``, shape (k,) (the
    coupled model's worst case near creases, :func:`egws.creases.crease_friction`).

    ``state`` is moved to the grasp's configuration: forward kinematics and joint Jacobians run once for all
    contacts (:meth:`egws.hand.HandState.contact_jacobian`).

    A contact on the palm (or a link rigidly attached to it) gets ``palm_max_force``; one whose bound is at most
    :attr:`~egws.tolerances.Tolerances.min_force` cannot push along its normal and is left out, with why. Each
    bound is then scaled by the weight :math:`w` of the contact's link
    (:attr:`~egws.closing.GraspContact.engagement`); a contact of weight below
    :attr:`~egws.tolerances.Tolerances.engagement` is left out (its capacity is below that fraction).

    Raises
    ------
    InvalidHand
        A contact on a link that joints of no finger move (the hand model lacks its tip frame).
    """
    out = BoundedContacts()
    hand = state.hand
    rotation = np.asarray(grasp.base_pose)[:3, :3]
    tick = time.perf_counter()
    state.update(grasp.q)
    rows = []  # (raw contact, kinematics, finger) per contact
    for raw in grasp.contacts:
        J = state.contact_jacobian(raw.link, grasp.hand_point(raw))
        finger = hand.finger_of(raw.link)
        columns = () if finger is None else finger.v_indices
        rows.append((raw, contact_kinematics(J, raw.normal, rotation, columns), finger))
    tock = time.perf_counter()
    pushing = [i for i, row in enumerate(rows) if row[2] is not None]  # the palm's bound is structural
    f_max = np.full(len(rows), float(palm_max_force))
    if pushing:
        kins = [rows[i][1] for i in pushing]
        idx = [list(k.v_indices) for k in kins]
        f_max[pushing] = bound(
            [k.jacobian for k in kins],
            np.array([k.normal for k in kins]),
            [hand.tau_min[j] for j in idx],
            [hand.tau_max[j] for j in idx],
        )
    out.jacobians, out.bounds = tock - tick, time.perf_counter() - tock
    frictions = np.broadcast_to(np.asarray(friction, dtype=float), (len(rows),)).tolist()
    for (raw, kin, finger), f, mu in zip(rows, f_max.tolist(), frictions, strict=True):
        if f > MAX_FORCE:
            raise InvalidHand(_too_large(raw, f, finger))
        w = float(raw.engagement)
        why = _left_out(raw, f, w)
        if why is not None:
            out.left_out.append(why)
            continue
        out.kinematics.append(kin)
        out.contacts.append(raw.to_contact(mu, w * f))
    return out


def _too_large(raw: GraspContact, f: float, finger: Finger | None) -> str:
    """The message for a bound ``f`` [N] above :data:`~egws.contacts.MAX_FORCE`: the torque limits are not physical."""
    joints = ", ".join(finger.joint_names) if finger is not None else raw.link
    return (
        f"the torque limits of {joints} give a contact force bound of {f:.3g} N at {raw.link}, above the "
        f"{MAX_FORCE:g} N egws accepts; use the hand's physical torque limits [N*m]"
    )


def _left_out(raw: GraspContact, f: float, w: float) -> str | None:
    """Why a contact of bound ``f`` [N] and weight ``w`` is left out of the GWS, or None."""
    if f <= TOL.min_force:
        return f"{raw.link}: its joints cannot push along the contact normal (f_c,max = {f:.3g} N)"
    if w < TOL.engagement or w * f <= TOL.min_force:
        return f"{raw.link}: disengaged at a gap of {raw.distance:.3g} m (weight {w:.3g})"
    return None


def no_contact_result(obj: ObjectModel, reason: str, method: str, gws: str, cone_edges: int) -> QualityResult:
    """Q = 0 for a grasp without usable contacts, with the reason and NaN facet forces."""
    return QualityResult(
        q=0.0,
        force_closure=False,
        reason=f"not force closure: {reason}",
        weakest_facet=None,
        weakest_facets=(),
        weakest_point=None,
        direction=None,
        facet_forces=frozen(np.full(obj.facet_count, np.nan)),
        method=method,
        gws=gws,
        cone_edges=cone_edges,
        epsilon=0.0,
        volume=0.0,
        torque_length=obj.default_torque_length(),
        reference=obj.center_of_mass,
        skipped_facets=obj.skipped_facets,
        timings={"total": 0.0},
    )
