r"""The conic backend: exact Coulomb cones, every facet in one separable second-order cone program.

.. math::

    \max \sum_f s_f \quad\text{s.t.}\quad \sum_i G_i f_{f,i} = -s_f w_f,\quad
    \|f_{f,i,t}\| \le \mu_i f_{f,i,n},\quad \ell \le L(f_{f,\cdot}) \le u,\quad 0 \le s_f \le \bar s,

where the linear force limits :math:`L` are :math:`\sum_i f_{f,i,n} / f_{c,\max,i} \le 1` for ``"l1"``,
:math:`f_{f,i,n} \le f_{c,\max,i}` for ``"linf"``, or any :class:`~egws.limits.ForceLimits` (joint torques of a
coupled hand). The blocks share no variable, so maximising the sum maximises every :math:`s_f`. The cap
:math:`\bar s` keeps the problem bounded when some push is carried by the structure at no cost (a force in the null
space of the finger Jacobians); a scale that reaches it is reported as ``inf``.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from ..arrays import FloatArray
from ..exceptions import ProblemTooLarge
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..solvers import problem_size, solve
from ..tolerances import TOL
from .base import Backend, RayProblem

#: Largest number of scalar variables :math:`F (3k + 1)` of the SOCP that egws builds: cvxpy and Clarabel hold about
#: 2.5 kB per variable while compiling (measured: 120,000 variables, 13.5 s and 0.3 GB; 1.3 million facets ended in
#: ``std::bad_alloc``), so this bound is about 1 GB and a minute.
MAX_SOCP_VARIABLES = 400_000


def socp_variables(facets: int, contacts: int) -> int:
    """Scalar variables of the SOCP: one scale and three force components per contact for every facet."""
    return facets * (3 * contacts + 1)


def default_cap(space: GraspWrenchSpace) -> float:
    r"""The cap :math:`\bar s` [N]: 100 times the largest force the contacts' bounds sum to."""
    return 100.0 * sum(c.max_force * np.sqrt(1.0 + c.friction**2) for c in space.contacts)


class ConicBackend(Backend):
    """Exact friction cones in one SOCP for all facets (see the module docstring)."""

    name = "conic"
    closure = "exact"
    accepts_limits = True
    summary = "exact Coulomb cones, one SOCP for all facets"

    def build(
        self,
        space: GraspWrenchSpace,
        W: FloatArray,
        limits: ForceLimits | None = None,
        cap: float | None = None,
    ) -> RayProblem:
        """The SOCP; ``data`` is ``(problem, s, cap)`` with ``s`` the scale variable.

        Raises
        ------
        ProblemTooLarge
            More than :data:`MAX_SOCP_VARIABLES` variables.
        """
        contacts = space.contacts
        F, k = len(W), len(contacts)
        size = socp_variables(F, k)
        if size > MAX_SOCP_VARIABLES:
            raise ProblemTooLarge(
                f"method='conic' on {F} facets with {k} contacts would build an SOCP of {size} variables (egws builds "
                f"at most {MAX_SOCP_VARIABLES}); use prune=True, method='hull', or a coarser mesh"
            )
        limits = space.limits() if limits is None else limits
        cap = default_cap(space) if cap is None else cap
        Gn, Gt1, Gt2 = space.frame_wrenches
        mu = np.array([c.friction for c in contacts])

        s = cp.Variable(F)
        fn = cp.Variable((F, k), nonneg=True)
        t1 = cp.Variable((F, k))
        t2 = cp.Variable((F, k))
        resultant = fn @ Gn + t1 @ Gt1 + t2 @ Gt2
        constraints = [
            resultant + cp.multiply(cp.reshape(s, (F, 1), order="F"), np.asarray(W)) == 0,
            cp.SOC(
                cp.reshape(fn @ np.diag(mu), (F * k,), order="F"),
                cp.vstack([cp.reshape(t1, (F * k,), order="F"), cp.reshape(t2, (F * k,), order="F")]),
                axis=0,
            ),
            s >= 0,
            s <= cap,
        ]
        limited = fn @ limits.normal + t1 @ limits.tangent1 + t2 @ limits.tangent2  # (F, r)
        upper, lower = np.isfinite(limits.upper), np.isfinite(limits.lower)
        if upper.any():
            constraints.append(limited[:, np.flatnonzero(upper)] <= np.tile(limits.upper[upper], (F, 1)))
        if lower.any():
            constraints.append(limited[:, np.flatnonzero(lower)] >= np.tile(limits.lower[lower], (F, 1)))
        problem = cp.Problem(cp.Maximize(cp.sum(s)), constraints)
        variables, count = problem_size(problem)
        return RayProblem(self.name, space, W, limits, variables, count, (problem, s, cap))

    def solve(self, problem: RayProblem) -> FloatArray:
        """Solve the SOCP; scales at the cap are ``inf``.

        Raises
        ------
        SolverFailed
            Clarabel raised or did not reach an optimum.
        """
        socp, s, cap = problem.data
        solve(socp, name="conic ray SOCP", backend=self.name)
        values = np.clip(np.asarray(s.value, dtype=float), 0.0, None)
        values[values >= cap * (1.0 - TOL.cap)] = np.inf
        return values


CONIC = ConicBackend()


def scales_conic(
    gws: GraspWrenchSpace, W: FloatArray, *, limits: ForceLimits | None = None, cap: float | None = None
) -> FloatArray:
    r"""Exact-cone scales [N] of every row of ``W`` (F, 6) in one SOCP (see the module docstring).

    Parameters
    ----------
    gws
        The grasp wrench space whose contacts, aggregation and torque scaling are used (not its pyramid).
    W
        Torque-scaled task wrenches, shape (F, 6).
    limits
        Linear force limits; default those of ``gws.aggregation``.
    cap
        Upper bound :math:`\bar s` [N]; default :func:`default_cap`.

    Raises
    ------
    SolverFailed
        Clarabel raised or did not reach an optimum.
    """
    return CONIC.solve(CONIC.build(gws, W, limits, cap))
