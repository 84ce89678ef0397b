r"""The hull backend: every facet's ray against the Qhull H-representation in one vectorised pass.

.. math::

    s_f = 1 / \max_k \max\bigl(0,\ A_k \cdot (-w_f) / b_k\bigr) \quad [\text{N}].

A few rays on a space whose hull is not built yet (the gravity load of a grasp that is not force closure, whose
quality needed no hull) are instead solved on the edges themselves, one small LP each (:func:`generator_scales`):
the same set, without the milliseconds of Qhull.
"""

from __future__ import annotations

import numpy as np

from ..arrays import FloatArray
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..polytope import Polytope
from ..tolerances import TOL
from .base import Backend, RayProblem


class HullBackend(Backend):
    """Rays against the facets of the linearised (pyramid) set, built by Qhull and cached on the space."""

    name = "hull"
    uses_hull = True
    closure = "pyramid"
    summary = "Qhull facets of the linearised set, every facet's ray in one vectorised pass"

    def build(
        self, space: GraspWrenchSpace, W: FloatArray, limits: ForceLimits | None = None, *, all_facets: bool = True
    ) -> RayProblem:
        """The polytope of ``space`` (built and cached on first use; may raise DegenerateHull or ProblemTooLarge)."""
        self.check_limits(limits)
        polytope = space.polytope
        return RayProblem(self.name, space, W, None, 0, int(polytope.A.shape[0]), polytope)

    def solve(self, problem: RayProblem) -> FloatArray:
        """Ray shooting against the facets, :meth:`~egws.polytope.Polytope.scales` of :math:`-W`."""
        polytope: Polytope = problem.data
        return polytope.scales(-problem.W)

    def scales(self, space: GraspWrenchSpace, W: FloatArray, limits: ForceLimits | None = None) -> FloatArray:
        """The scales of rays ``W`` (F, 6), against the hull or by LPs on the edges.

        At most :data:`FEW_RAYS` nonzero rays on a space whose hull is not built are solved by
        :func:`generator_scales` (equal to the hull's to solver accuracy, tested); the others on the hull.
        """
        self.check_limits(limits)
        W = np.asarray(W, dtype=float)
        if space.hull_built or len(W) > FEW_RAYS or not np.all(np.linalg.norm(W, axis=1) > 0.0):
            return super().scales(space, W, limits)
        return generator_scales(space, W)


HULL = HullBackend()


def scales_hull(gws: GraspWrenchSpace, W: FloatArray) -> FloatArray:
    r"""All scales in one vectorised pass over the Qhull facets: :math:`s_f = 1/\max_k (A_k \cdot (-w_f)/b_k)`.

    Parameters
    ----------
    gws
        The grasp wrench space (its Qhull polytope is computed and cached on first use).
    W
        Torque-scaled task wrenches, shape (F, 6).
    """
    return HULL.scales(gws, W)


#: Rays up to which a space without a built hull is shot by :func:`generator_scales` (one LP of well under a
#: millisecond each, against several milliseconds for Qhull in 6-D).
FEW_RAYS = 4


def generator_scales(space: GraspWrenchSpace, W: FloatArray) -> FloatArray:
    r"""Scales [N] of rays ``W`` (F, 6) on the linearised set written by its edges, one LP per ray, shape (F,).

    With the edges :math:`e_{im}` (:attr:`~egws.gws.GraspWrenchSpace.edges`) and the groups :math:`g` of
    :attr:`~egws.gws.GraspWrenchSpace.generator_groups`,

    .. math::

        s_f = \max_{s, \lambda}\ s \quad\text{s.t.}\quad \sum_{i,m} \lambda_{im} e_{im} = -s\, w_f,\quad
        \lambda \ge 0,\quad \sum_{i \in g} \sum_m \lambda_{im} \le 1,\quad s \ge 0,

    the largest multiple of :math:`-w_f` in the set (0 when :math:`-w_f` leaves it at once), as in Clarabel's
    standard form over :math:`x = (\lambda, s)`. Rays must be nonzero (the set is bounded, so is every LP).
    The solver's answer is accurate to a small fraction of the set's reach along the ray,
    :math:`R_f = G \max_{im} \|e_{im}\| / \|w_f\|` (:math:`G` groups); a scale below
    :attr:`~egws.tolerances.Tolerances.accuracy` :math:`R_f`, an interior-point solver's rendering of a ray
    that leaves at once, is 0.
    """
    from ..solvers import solve_standard_form

    k, M, _ = space.edges.shape
    n = k * M
    groups = space.generator_groups
    count = int(groups.max()) + 1
    A = np.zeros((6 + n + 1 + count, n + 1))  # rows: the 6 equalities, x >= 0, the group budgets
    A[:6, :n] = space.edges.reshape(n, 6).T
    A[6 : 7 + n] = -np.eye(n + 1)
    A[7 + n + np.repeat(groups, M), np.arange(n)] = 1.0
    q = np.zeros(n + 1)
    q[-1] = -1.0
    b = np.concatenate([np.zeros(7 + n), np.ones(count)])
    cones = [("zero", 6), ("nonneg", n + 1 + count)]
    W = np.asarray(W, dtype=float)
    reach = count * float(np.linalg.norm(A[:6, :n], axis=0).max()) / np.linalg.norm(W, axis=1)
    out = np.empty(len(W))
    for f, w in enumerate(W):
        A[:6, n] = w
        x, _ = solve_standard_form(q, A, b, cones, name="ray LP on the edges", backend="hull")
        out[f] = float(x[-1]) if x[-1] > TOL.accuracy * reach[f] else 0.0
    return out
