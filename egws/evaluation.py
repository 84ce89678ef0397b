r"""The evaluation of a closed grasp: each contact's force bound (eq. 4) and the results of the facade.

For a contact on a finger with Jacobian :math:`J \in \mathbb{R}^{3 \times n}` [m/rad] at the contact point
and inward normal :math:`n`, the largest normal force the joint torque box allows is (:mod:`egws.bounds`)

.. math::

    f_{c,\max} = \max_{\tau_{\min} \le \tau \le \tau_{\max}} c \cdot \tau
    = \sum_j \max(c_j \tau_{\min,j},\ c_j \tau_{\max,j}), \qquad c = J^T (J J^T)^+ n,

in closed form (``bounds="closed_form"``, about 0.02 ms) or as the cvxpy LP of the paper's eq. (4)
(``bounds="lp"``, the reference, about 1 ms); the two agree to 1e-7.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .arrays import FloatArray, frozen
from .bounds import ContactKinematics, ForceBoundLP, contact_kinematics, max_normal_force
from .closing.grasp import Grasp, ValueResult
from .contacts import Contact
from .gws import ForceLimits
from .hand import HandState
from .mesh import ObjectModel
from .quality import QualityResult
from .tolerances import TOL

__all__ = [
    "FORCE_BOUNDS",
    "EvaluatedContact",
    "ForceBound",
    "GraspQuality",
    "bound_contacts",
    "no_contact_result",
]

#: :math:`f_{c,\max}(J, n, \tau_{\min}, \tau_{\max})` [N] of one contact.
ForceBound = Callable[[FloatArray, FloatArray, FloatArray, FloatArray], float]


#: How the analyzer bounds each contact's normal force: a name -> a maker of the bound function.
FORCE_BOUNDS: dict[str, Callable[[], ForceBound]] = {
    "closed_form": lambda: max_normal_force,
    "lp": lambda: ForceBoundLP().max_normal_force,
}


@dataclass(frozen=True, eq=False)
class EvaluatedContact(ValueResult):
    """A contact of a closed grasp with its force bound, in the object frame.

    Attributes
    ----------
    link
        URDF link name touching the object.
    position
        Contact point on the object surface [m], shape (3,).
    normal
        Inward unit normal, shape (3,).
    max_force
        Largest normal force the joint torque limits allow there [N] (:data:`~egws.bounds.PALM_MAX_FORCE` or the
        analyzer's palm bound for the palm).
    finger
        Name of the finger owning the link, or ``None`` for the palm.
    friction
        Its Coulomb coefficient.
    """

    link: str
    position: FloatArray
    normal: FloatArray
    max_force: float
    finger: str | None
    friction: float = 0.5

    def to_contact(self) -> Contact:
        """The contact as the quality pipeline takes it."""
        return Contact(self.position, self.normal, self.friction, self.max_force, link=self.link)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "link": self.link,
            "position": self.position.tolist(),
            "normal": self.normal.tolist(),
            "max_force": self.max_force,
            "finger": self.finger,
        }


@dataclass(frozen=True, eq=False)
class GraspQuality(ValueResult):
    """Quality of one closed grasp; it pickles and compares by value.

    Attributes
    ----------
    grasp
        The closed grasp (joint positions, palm pose, raw contacts).
    contacts
        The contacts that entered the GWS, with their force bounds.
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
    contacts: tuple[EvaluatedContact, ...]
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
    contacts: list[EvaluatedContact] = field(default_factory=list)
    left_out: list[str] = field(default_factory=list)
    jacobians: float = 0.0
    bounds: float = 0.0


def bound_contacts(
    state: HandState, grasp: Grasp, friction: float, palm_max_force: float, bound: ForceBound
) -> BoundedContacts:
    r"""Each contact's Jacobian in the hand's root frame and its force bound :math:`f_{c,\max}` [N].

    ``state`` is moved to the grasp's configuration: forward kinematics and joint Jacobians run once for all
    contacts (:meth:`egws.hand.HandState.contact_jacobian`).

    A contact on the palm (or a link rigidly attached to it) gets ``palm_max_force``; one whose bound is at most
    :attr:`~egws.tolerances.Tolerances.min_force` cannot push along its normal and is left out, with why.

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
    out.jacobians += time.perf_counter() - tick
    for raw in grasp.contacts:
        contact = Contact(raw.position, raw.normal, friction, 1.0, link=raw.link)
        tick = time.perf_counter()
        J = state.contact_jacobian(raw.link, grasp.hand_point(raw))
        finger = hand.finger_of(raw.link)
        columns = () if finger is None else finger.v_indices
        kin = contact_kinematics(J, contact, rotation, columns)
        tock = time.perf_counter()
        if finger is None:  # the palm, or a link rigidly attached to it
            f_max = palm_max_force
        else:
            idx = list(columns)
            f_max = bound(J, kin.normal, hand.tau_min[idx], hand.tau_max[idx])
        out.bounds += time.perf_counter() - tock
        out.jacobians += tock - tick
        if f_max <= TOL.min_force:
            out.left_out.append(
                f"{raw.link}: its joints cannot push along the contact normal (f_c,max = {f_max:.3g} N)"
            )
            continue
        out.kinematics.append(kin)
        owner = None if finger is None else finger.name
        out.contacts.append(
            EvaluatedContact(raw.link, frozen(contact.position), frozen(contact.normal), f_max, owner, friction)
        )
    return out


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
