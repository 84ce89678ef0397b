r"""Linear limits on contact forces: the aggregations' normal-force bounds and the coupled joint-torque limits.

Every limit is linear in the contact forces written in their frames,
:math:`f_i = f_{n,i} n_i + f_{1,i} t_{1,i} + f_{2,i} t_{2,i}` [N]:

.. math::

    \ell \le \sum_i \bigl(N_i f_{n,i} + T^1_i f_{1,i} + T^2_i f_{2,i}\bigr) \le u .

The l1 and linf aggregations of :mod:`egws.gws` are special cases; :func:`coupled_limits` puts every finger's joint
torques :math:`\tau = \sum_{i \in \text{finger}} J_i^T f_i` [N*m] between the hand's limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .arrays import FloatArray, frozen
from .contacts import MAX_FORCE, Contact, tangent_basis
from .exceptions import InvalidInput

#: Default normal-force bound of contacts on the palm or on links moved by no finger joint [N]. The palm is rigid:
#: its bound is structural, not set by joint torques. 10 N is of the order of what a finger with +-1 N*m joints
#: applies at a 0.1 m lever; pass ``palm_max_force`` to state your own.
PALM_MAX_FORCE = 10.0


@dataclass(frozen=True)
class ForceLimits:
    r"""Linear limits on the contact forces of an exact-cone wrench set.

    With each contact force written in its frame, :math:`f_i = f_{n,i} n_i + f_{1,i} t_{1,i} + f_{2,i} t_{2,i}`,
    the set is :math:`\{\sum_i G_i f_i : \|f_{t,i}\| \le \mu_i f_{n,i},\ \ell \le \sum_i (N_i f_{n,i} +
    T^1_i f_{1,i} + T^2_i f_{2,i}) \le u\}`, with rows :math:`N_i, T^1_i, T^2_i` of the matrices below. The l1 and
    linf aggregations are the special cases :meth:`l1` and :meth:`linf`; the coupled hand model of
    :mod:`egws.bounds` puts every finger's joint torques :math:`\sum_i J_i^T f_i` between its limits.

    Attributes
    ----------
    normal, tangent1, tangent2
        Coefficients of :math:`f_n`, :math:`f_1`, :math:`f_2` of each contact, shape (k, r) each.
    lower, upper
        Bounds, shape (r,); ``-inf`` / ``inf`` where absent. Zero forces must satisfy them strictly
        (:math:`\ell < 0 < u`), so that force closure depends on the cones only.
    """

    normal: FloatArray
    tangent1: FloatArray
    tangent2: FloatArray
    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        k, r = np.shape(self.normal)
        for name in ("tangent1", "tangent2"):
            if np.shape(getattr(self, name)) != (k, r):
                raise InvalidInput(f"{name} must have shape ({k}, {r}), got {np.shape(getattr(self, name))}")
        for name in ("lower", "upper"):
            if np.shape(getattr(self, name)) != (r,):
                raise InvalidInput(f"{name} must have shape ({r},), got {np.shape(getattr(self, name))}")
        if not (np.all(np.asarray(self.lower) < 0.0) and np.all(np.asarray(self.upper) > 0.0)):
            raise InvalidInput("force limits must admit zero force strictly (lower < 0 < upper)")
        for name in ("normal", "tangent1", "tangent2", "lower", "upper"):
            object.__setattr__(self, name, frozen(getattr(self, name)))

    @classmethod
    def l1(cls, contacts: tuple[Contact, ...]) -> ForceLimits:
        r""":math:`\sum_i f_{n,i} / f_{c,\max,i} \le 1`."""
        k = len(contacts)
        normal = np.array([[1.0 / c.max_force] for c in contacts])
        return cls(normal, np.zeros((k, 1)), np.zeros((k, 1)), np.array([-np.inf]), np.array([1.0]))

    @classmethod
    def linf(cls, contacts: tuple[Contact, ...]) -> ForceLimits:
        r""":math:`f_{n,i} \le f_{c,\max,i}` for every contact."""
        k = len(contacts)
        upper = np.array([c.max_force for c in contacts])
        return cls(np.eye(k), np.zeros((k, k)), np.zeros((k, k)), np.full(k, -np.inf), upper)

    @classmethod
    def of(cls, aggregation: str, contacts: tuple[Contact, ...]) -> ForceLimits:
        """The limits of an aggregation (``"l1"`` or ``"linf"``, a key of :data:`AGGREGATION_LIMITS`)."""
        return getattr(cls, AGGREGATION_LIMITS[aggregation])(contacts)


#: The constructor of :class:`ForceLimits` (a classmethod name) of each aggregation of the grasp wrench space.
AGGREGATION_LIMITS: dict[str, str] = {"l1": "l1", "linf": "linf"}


@dataclass(frozen=True)
class ContactKinematics:
    r"""What the force models need of one contact, in the hand's root frame: its Jacobian and its frame.

    Not a contact value (that is :class:`~egws.contacts.Contact`, in the object frame): the link between a
    contact and the joints behind it, made by :func:`contact_kinematics` from the hand's state and read by
    :func:`coupled_limits` and the torque models (:mod:`egws.hand.transmission`).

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
    r"""Joint-torque limits shared by the contacts of each finger, as :class:`ForceLimits`.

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


def engaged_limits(limits: ForceLimits, weights: FloatArray, structural: float = PALM_MAX_FORCE) -> ForceLimits:
    r"""The limits of contacts weighted by their engagement :math:`w_i \in (0, 1]` (shape (k,)).

    Contact :math:`i` of weight :math:`w_i` delivers the force :math:`f_i` at the cost, in every limit row, of
    :math:`f_i / w_i`: its coefficients :math:`N_i, T^1_i, T^2_i` are divided by :math:`w_i`, so the forces its
    joint torques can push are :math:`w_i` times those of the unweighted contact. A force its link's structure
    carries (in the null space of :math:`J_i^T`) costs no torque and would not fade: a contact of weight below 1
    also gets the row

    .. math:: f_{n,i} \le F \frac{w_i}{1 - w_i},

    :math:`F` = ``structural`` [N] (the analyzer's palm bound, the structural bound egws knows), which vanishes
    with :math:`w_i` and leaves for :math:`w_i \to 1`. Q is then continuous in every weight, and the limits are
    unchanged where every weight is 1 (the same object is returned).
    """
    w = np.asarray(weights, dtype=float)
    if np.all(w == 1.0):
        return limits
    scale = 1.0 / w[:, None]
    fading = np.flatnonzero(w < 1.0)
    caps = structural_caps(w[fading], structural)
    rows = np.zeros((len(w), len(fading)))
    rows[fading, np.arange(len(fading))] = 1.0
    none = np.zeros_like(rows)
    return ForceLimits(
        np.hstack([limits.normal * scale, rows]),
        np.hstack([limits.tangent1 * scale, none]),
        np.hstack([limits.tangent2 * scale, none]),
        np.concatenate([limits.lower, np.full(len(fading), -np.inf)]),
        np.concatenate([limits.upper, caps]),
    )


def structural_caps(weights: FloatArray, structural: float = PALM_MAX_FORCE) -> FloatArray:
    r"""The structural normal-force caps :math:`\min(F w_i / (1 - w_i), f_{\max})` [N] of fading contacts (k,).

    The row :func:`engaged_limits` gives a contact of weight :math:`w_i < 1` (``weights``, shape (k,)), with
    :math:`F` = ``structural`` [N] and :math:`f_{\max}` = :data:`~egws.contacts.MAX_FORCE`.
    """
    w = np.asarray(weights, dtype=float)
    out: FloatArray = np.minimum(structural * w / (1.0 - w), MAX_FORCE)
    return out


def contact_kinematics(
    jacobian: FloatArray, normal: FloatArray, rotation: FloatArray, v_indices: Sequence[int]
) -> ContactKinematics:
    r"""Express a contact's frame in the hand's root frame: :math:`x_B = R^T x_O`.

    The frame is the normal and the tangents :func:`~egws.contacts.tangent_basis` gives it, the frame of a
    :class:`~egws.contacts.Contact` without a reference tangent.

    Parameters
    ----------
    jacobian
        The finger's contact Jacobian in the hand's root frame, shape (3, n) [m/rad].
    normal
        The contact's inward unit normal in the object frame, shape (3,).
    rotation
        Rotation :math:`R` of the hand's root frame in the object frame (of :math:`T_{OB}`), shape (3, 3).
    v_indices
        The finger's joint columns, length n.
    """
    n = np.asarray(normal, dtype=float)
    t1, t2 = tangent_basis(n)
    return ContactKinematics(
        jacobian=np.asarray(jacobian, dtype=float),
        normal=rotation.T @ n,
        tangent1=rotation.T @ t1,
        tangent2=rotation.T @ t2,
        v_indices=tuple(int(j) for j in v_indices),
    )
