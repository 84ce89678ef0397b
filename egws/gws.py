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

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from .arrays import FloatArray, frozen
from .contacts import Contact, contact_wrench_maps
from .exceptions import ProblemTooLarge
from .limits import AGGREGATION_LIMITS, ForceLimits
from .polytope import Polytope, compute_polytope, minkowski_sum
from .validation import check_choice, check_length

__all__ = [
    "AGGREGATIONS",
    "MAX_LINF_SUMS",
    "Aggregation",
    "ForceLimits",
    "GraspWrenchSpace",
    "check_aggregation",
    "linf_hull_sums",
    "torque_scaling",
]

Aggregation = Literal["l1", "linf"]
AGGREGATIONS: tuple[str, ...] = tuple(AGGREGATION_LIMITS)

#: Largest number of vertex sums :math:`\prod_i (M_i + 1)` of a linf Minkowski hull that egws builds. Measured on
#: random grasps: 729 sums (3 contacts, M = 8) take 1.2 s and 0.3 GB, 2197 sums 12 s and 0.5 GB, and 6561 (4
#: contacts, M = 8) 40 s and 8.6 GB; the hull has roughly 10 to 20 facets per sum.
MAX_LINF_SUMS = 1500


def check_aggregation(gws: str) -> Aggregation:
    """Return ``gws`` if it names an aggregation, else raise :class:`~egws.exceptions.InvalidInput`."""
    return check_choice(gws, "gws", AGGREGATIONS)  # type: ignore[return-value]


def torque_scaling(length: float) -> FloatArray:
    r"""Diagonal of :math:`D_L = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L)`, shape (6,)."""
    length = check_length(length)
    return np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])


def linf_hull_sums(edges: FloatArray) -> int:
    r"""Number of vertex sums :math:`\prod_i |\{0\} \cup \text{edges}_i|` of the linf set of the edge wrenches.

    ``edges`` has shape (k, M, 6); coincident edges (a frictionless contact's) count once, so the number is
    :math:`(M + 1)^k` with friction and :math:`2^k` without. It bounds the vertex count of the Minkowski sum and
    sets the cost of its hull (see :data:`MAX_LINF_SUMS`).
    """
    E = np.asarray(edges, dtype=float)
    scale = float(np.abs(E).max()) if E.size else 1.0
    sums = 1
    for pyramid in E:
        points = np.vstack([np.zeros((1, E.shape[2])), pyramid]) / (scale if scale > 0.0 else 1.0)
        sums *= len(np.unique(np.round(points, 9), axis=0))
    return sums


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

    def check_hull_size(self) -> None:
        """Raise :class:`~egws.exceptions.ProblemTooLarge` if the hull of this set would be too costly to build.

        Only the linf Minkowski sum can be: its vertex sums grow as :math:`(M + 1)^k` (:func:`linf_hull_sums`,
        :data:`MAX_LINF_SUMS`).
        """
        size = HULL_SIZES[self.aggregation]
        sums = 0 if size is None else size(self.edges)
        if sums > MAX_LINF_SUMS:
            k = len(self.contacts)
            raise ProblemTooLarge(
                f"gws='linf' with {k} contacts and {self.cone_edges} cone edges would build a Minkowski hull of "
                f"{sums} vertex sums (roughly {10 * sums:.0e} to {20 * sums:.0e} facets; egws builds at most "
                f"{MAX_LINF_SUMS} sums); use method='conic' or 'lp' with metrics=False, fewer cone_edges, or gws='l1'"
            )

    @cached_property
    def frame_wrenches(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Torque-scaled wrenches of a unit force along each contact's normal, t1 and t2, each of shape (k, 6)."""
        maps = contact_wrench_maps(self.contacts, self.reference) * torque_scaling(self.torque_length)[None, :, None]
        frames = [c.frame() for c in self.contacts]
        Gn = np.stack([maps[i] @ c.normal for i, c in enumerate(self.contacts)])
        Gt1 = np.stack([maps[i] @ frame[0] for i, frame in enumerate(frames)])
        Gt2 = np.stack([maps[i] @ frame[1] for i, frame in enumerate(frames)])
        return frozen(Gn), frozen(Gt1), frozen(Gt2)

    def limits(self) -> ForceLimits:
        """The linear force limits of this set's aggregation (for the exact-cone backend)."""
        return ForceLimits.of(self.aggregation, self.contacts)

    @cached_property
    def polytope(self) -> Polytope:
        """H-representation of the set (Qhull).

        For ``"linf"`` all contacts but the last are summed with pairwise vertex reduction; the last sum is handed
        to Qhull unreduced, since the hull that reduces it is the one wanted.

        Raises
        ------
        ProblemTooLarge
            The linf hull would be too large (:meth:`check_hull_size`), checked before anything is built.
        DegenerateHull
            Qhull failed.
        """
        self.check_hull_size()
        return HULLS[self.aggregation](self)

    @property
    def hull_built(self) -> bool:
        """Whether :attr:`polytope` is already computed (and cached on this space)."""
        return "closure_polytope" in vars(self) if self.aggregation == "l1" else "polytope" in vars(self)

    @property
    def generator_groups(self) -> np.ndarray:
        r"""Group of each contact's edges, shape (k,) (:data:`GENERATOR_GROUPS`).

        The set is :math:`\{\sum_{i,m} \lambda_{im} e_{im} : \lambda \ge 0,\
        \sum_{i \in g} \sum_m \lambda_{im} \le 1 \ \forall g\}`.
        """
        return GENERATOR_GROUPS[self.aggregation](len(self.contacts))

    def scale(self, wrenches: FloatArray) -> FloatArray:
        """Torque-scaled copies of ``wrenches`` [N; N*m], shape (N, 6)."""
        return np.asarray(wrenches) * torque_scaling(self.torque_length)


def _l1_hull(space: GraspWrenchSpace) -> Polytope:
    """The l1 set is the hull of every edge wrench and the origin (the closure polytope)."""
    return space.closure_polytope


def _linf_hull(space: GraspWrenchSpace) -> Polytope:
    r"""The linf set :math:`\bigoplus_i \mathrm{conv}(\{0\} \cup \text{edges}_i)`, reduced pairwise."""
    pyramids = [np.vstack([np.zeros((1, 6)), e]) for e in space.edges]
    partial = minkowski_sum(pyramids[:-1]) if len(pyramids) > 1 else np.zeros((1, 6))
    return compute_polytope((partial[:, None, :] + pyramids[-1][None, :, :]).reshape(-1, 6))


#: How each aggregation's linearised set is built.
HULLS: dict[str, Callable[[GraspWrenchSpace], Polytope]] = {"l1": _l1_hull, "linf": _linf_hull}

#: Each aggregation's set as weighted edges: the group of each contact, whose weights sum to at most 1 (l1: one
#: budget shared by every contact; linf: one per contact, the Minkowski sum of the pyramids).
GENERATOR_GROUPS: dict[str, Callable[[int], np.ndarray]] = {
    "l1": lambda k: np.zeros(k, dtype=int),
    "linf": lambda k: np.arange(k),
}

#: How each aggregation's hull size is estimated before it is built (``None``: always affordable).
HULL_SIZES: dict[str, Callable[[FloatArray], int] | None] = {"l1": None, "linf": linf_hull_sums}
