r"""The LP backend: the paper's eq. (5), one linear program per ray, compiled once and re-solved.

.. math::

    z^* = \max_x\ T^T x \quad \text{s.t.}\quad G_j^T x \le 1 \ \ \forall j, \qquad s = 1 / z^*,

with :math:`T = -w_f` and :math:`G_j` the vertices of the set. :math:`z^*` is the gauge of the set at :math:`T`:
an unbounded LP means the ray leaves the set at once (:math:`s = 0`), :math:`z^* = 0` an unbounded ray
(:math:`s = \infty`). For ``"l1"`` the :math:`G_j` are the edge wrenches. For ``"linf"`` the vertices are the
sums :math:`\sum_i v_i` with :math:`v_i \in \{0\} \cup \text{edges}_i`, and the constraints on all of them are
written without enumerating them: :math:`\sum_i \max(0, \max_k e_{ik}^T x) \le 1`, i.e.
:math:`E_i x \le u_i,\ u \ge 0,\ \sum_i u_i \le 1`.
"""

from __future__ import annotations

from collections.abc import Callable

import cvxpy as cp
import numpy as np

from ..arrays import FloatArray
from ..exceptions import SolverFailed
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..solvers import problem_size, solve
from ..tolerances import TOL
from .base import Backend, RayProblem


def _l1_constraints(space: GraspWrenchSpace, x: cp.Variable) -> list[cp.Constraint]:
    return [space.edges.reshape(-1, 6) @ x <= 1.0]


def _linf_constraints(space: GraspWrenchSpace, x: cp.Variable) -> list[cp.Constraint]:
    # Minkowski vertices v = sum_i v_i, v_i in {0} u edges_i: v^T x <= 1 for all of them is
    # sum_i max(0, max_k e_ik^T x) <= 1, written with one epigraph variable per contact.
    u = cp.Variable(len(space.contacts), nonneg=True)
    return [e @ x <= u[i] for i, e in enumerate(space.edges)] + [cp.sum(u) <= 1.0]


#: The polar constraints of each aggregation's vertex set.
POLAR_CONSTRAINTS: dict[str, Callable[[GraspWrenchSpace, cp.Variable], list[cp.Constraint]]] = {
    "l1": _l1_constraints,
    "linf": _linf_constraints,
}


class LPBackend(Backend):
    """One gauge LP per ray on the linearised set (a cvxpy Parameter holds the ray; compiled once)."""

    name = "lp"
    closure = "pyramid"
    summary = "the paper's eq. (5), one LP per facet on the linearised set"

    def build(
        self, space: GraspWrenchSpace, W: FloatArray, limits: ForceLimits | None = None, *, all_facets: bool = True
    ) -> RayProblem:
        """The gauge LP with the ray as a Parameter; ``data`` is ``(problem, ray)``."""
        self.check_limits(limits)
        ray = cp.Parameter(6)
        x = cp.Variable(6)
        problem = cp.Problem(cp.Maximize(ray @ x), POLAR_CONSTRAINTS[space.aggregation](space, x))
        variables, constraints = problem_size(problem)
        return RayProblem(self.name, space, W, None, variables, constraints, (problem, ray))

    def solve(self, problem: RayProblem) -> FloatArray:
        """Solve the LP once per row of ``W``; an unbounded LP is a zero scale, a zero optimum an infinite one.

        Raises
        ------
        SolverFailed
            A task wrench is not finite, or Clarabel raised or returned anything but optimal or unbounded.
        """
        lp, ray = problem.data
        if not np.all(np.isfinite(problem.W)):  # cvxpy would raise its own ValueError on the Parameter
            raise SolverFailed(
                "ray LP",
                "invalid_data",
                "a task wrench is not finite",
                backend=self.name,
                variables=problem.variables,
                constraints=problem.constraints,
            )
        out = np.empty(len(problem.W))
        for f, w in enumerate(problem.W):
            ray.value = -w
            status = solve(lp, name=f"ray LP (facet {f})", accept=("optimal", "unbounded"), backend=self.name)
            if status == "unbounded":
                out[f] = 0.0
                continue
            z = float(lp.value)
            out[f] = np.inf if z <= TOL.lp_zero else 1.0 / z
        return out


LP = LPBackend()


def scales_lp(gws: GraspWrenchSpace, W: FloatArray) -> FloatArray:
    """The paper's eq. (5) for every row of ``W`` (F, 6): the scales [N], shape (F,) (see the module docstring).

    Raises
    ------
    SolverFailed
        Clarabel raised or returned anything but optimal or unbounded.
    """
    return LP.scales(gws, W)
