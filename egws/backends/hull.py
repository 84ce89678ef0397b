r"""The hull backend: every facet's ray against the Qhull H-representation in one vectorised pass.

.. math::

    s_f = 1 / \max_k \max\bigl(0,\ A_k \cdot (-w_f) / b_k\bigr) \quad [\text{N}].
"""

from __future__ import annotations

from ..arrays import FloatArray
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..polytope import Polytope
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
