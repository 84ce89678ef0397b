r"""Grasp wrench space: what the contacts can resist, with each contact's force bound (the extended GWS).

Two aggregations of the contacts' bounded friction cones :math:`C_i = \{f : \|f_t\| \le \mu_i f_n,\ f_n \ge 0\}`:

``"l1"``
    :math:`\{\sum_i G_i f_i : f_i \in C_i,\ \sum_i f_{n,i} / f_{c,\max,i} \le 1\}`: the contacts share one
    budget of normal force, each measured against its own bound. This is the paper's and GraspIt!'s convention
    (with unit bounds it is Ferrari and Canny's :math:`\mathcal{W}_{L_1}`); the linearised set is the convex hull of
    the union of every contact's edge wrenches.
``"linf"``
    :math:`\{\sum_i G_i f_i : f_i \in C_i,\ f_{n,i} \le f_{c,\max,i}\}`: every contact pushes independently up to
    its own bound, which is what independent joint-torque limits allow; the linearised set is the Minkowski sum of
    :math:`\mathrm{conv}(\{0\} \cup \text{edges}_i)`.

Wrenches are stored with torques divided by a length :math:`L` [m], :math:`\tilde w = (f, \tau / L)`, which keeps
Qhull well conditioned and gives Ferrari-Canny's epsilon its torque scaling. The ray-shooting scale is the same in
any linear coordinates, so Q does not depend on :math:`L`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from .arrays import FloatArray, frozen
from .contacts import Contact, contact_wrench_maps
from .exceptions import InvalidInput
from .polytope import Polytope, compute_polytope, minkowski_sum

Aggregation = Literal["l1", "linf"]
AGGREGATIONS: tuple[str, ...] = ("l1", "linf")


def check_aggregation(gws: str) -> Aggregation:
    """Return ``gws`` if it names an aggregation, else raise :class:`~egws.exceptions.InvalidInput`."""
    if gws not in AGGREGATIONS:
        raise InvalidInput(f"gws must be one of {', '.join(AGGREGATIONS)}, got {gws!r}")
    return gws  # type: ignore[return-value]


def torque_scaling(length: float) -> FloatArray:
    r"""Diagonal of :math:`D_L = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L)`, shape (6,)."""
    if not np.isfinite(length) or length <= 0.0:
        raise InvalidInput(f"torque_length must be a finite length > 0 [m], got {length!r}")
    return np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])


@dataclass(frozen=True)
class GraspWrenchSpace:
    """The linearised grasp wrench space of a set of contacts, in torque-scaled coordinates.

    Attributes
    ----------
    contacts
        The contacts.
    reference
        Reference point of the torques [m], shape (3,).
    aggregation
        ``"l1"`` or ``"linf"`` (see the module docstring).
    cone_edges
        Number M of pyramid edges per contact.
    torque_length
        Torque-scaling length L [m].
    edges
        Edge wrenches :math:`D_L G_i e_{i,k}`, shape (n_contacts, M, 6).
    """

    contacts: tuple[Contact, ...]
    reference: FloatArray
    aggregation: Aggregation
    cone_edges: int
    torque_length: float
    edges: FloatArray

    @classmethod
    def build(
        cls,
        contacts: tuple[Contact, ...],
        reference: FloatArray,
        aggregation: Aggregation,
        cone_edges: int,
        torque_length: float,
    ) -> GraspWrenchSpace:
        """Compute the edge wrenches of every contact's friction pyramid."""
        scaling = torque_scaling(torque_length)
        maps = contact_wrench_maps(contacts, reference)  # (k, 6, 3)
        forces = np.stack([c.pyramid_edges(cone_edges) for c in contacts])  # (k, M, 3)
        edges = np.einsum("kij,kmj->kmi", maps, forces) * scaling
        return cls(contacts, frozen(reference), aggregation, cone_edges, float(torque_length), frozen(edges))

    @cached_property
    def closure_polytope(self) -> Polytope:
        """Hull of every edge wrench and the origin: the l1 set, which decides force closure for both aggregations.

        The origin is interior to one set iff it is interior to the other: both are truncations of the image of the
        same friction pyramids.
        """
        return compute_polytope(self.edges.reshape(-1, 6))

    @cached_property
    def polytope(self) -> Polytope:
        """H-representation of the set (Qhull); may raise :class:`~egws.polytope.DegenerateHull`.

        For ``"linf"`` all contacts but the last are summed with pairwise vertex reduction; the last sum is handed
        to Qhull unreduced, since the hull that reduces it is the one wanted.
        """
        if self.aggregation == "l1":
            return self.closure_polytope
        pyramids = [np.vstack([np.zeros((1, 6)), e]) for e in self.edges]
        partial = minkowski_sum(pyramids[:-1]) if len(pyramids) > 1 else np.zeros((1, 6))
        return compute_polytope((partial[:, None, :] + pyramids[-1][None, :, :]).reshape(-1, 6))

    def scale(self, wrenches: FloatArray) -> FloatArray:
        """Torque-scaled copies of ``wrenches`` [N; N*m], shape (N, 6)."""
        return np.asarray(wrenches) * torque_scaling(self.torque_length)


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
    def of(cls, aggregation: Aggregation, contacts: tuple[Contact, ...]) -> ForceLimits:
        """The limits of an aggregation (``"l1"`` or ``"linf"``)."""
        return cls.l1(contacts) if aggregation == "l1" else cls.linf(contacts)
