r"""The conic backend: exact Coulomb cones, the rays solved in batches of independent SOCP blocks.

For every ray (facet :math:`f`, :math:`d_f = -w_f`)

.. math::

    s_f = \max\ s \quad\text{s.t.}\quad \sum_i G_i f_{i} = s\, d_f,\quad
    \|f_{i,t}\| \le \mu_i f_{i,n},\quad \ell \le L(f) \le u,\quad 0 \le s \le \bar s,

where the linear force limits :math:`L` are :math:`\sum_i f_{i,n} / f_{c,\max,i} \le 1` for ``"l1"``,
:math:`f_{i,n} \le f_{c,\max,i}` for ``"linf"``, or any :class:`~egws.limits.ForceLimits` (joint torques of a
coupled hand). The cap :math:`\bar s` keeps a block bounded when some push is carried by the structure at no cost (a
force in the null space of the finger Jacobians); a scale that reaches it is reported as ``inf``.

The blocks are built from one template in Clarabel's standard form (:mod:`egws.backends.socp`) and solved in
programs of at most :data:`~egws.backends.socp.BATCH` rays, so memory stays bounded whatever the mesh. By default
(``all_facets=False``) only the facets that can still be the weakest are solved (:mod:`egws.backends.screening`):
Q, the weakest facet and its ties are those of the full solve; the other facets' forces are ``nan``.
"""

from __future__ import annotations

import numpy as np

from ..arrays import FloatArray, frozen
from ..closure import CLOSURE_TESTS
from ..exceptions import ProblemTooLarge
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..tolerances import TOL
from .base import Backend, RayOutcome, RayProblem
from .screening import facet_rays, screen_weakest, unit_axis_scales
from .socp import BATCH, RayTemplate, ray_scales, ray_template

#: Directions sampled over the sphere for the weakest pure force (gravity's worst direction).
WORST_SAMPLES = 1024

#: Most facets whose exact forces are all computed (``all_facets=True``): about 0.1 ms each, so a few seconds.
MAX_EXACT_FACETS = 60_000


def socp_variables(facets: int, contacts: int) -> int:
    """Scalar variables of the exact problem of ``facets`` rays: one scale and three force components per contact."""
    return facets * (3 * contacts + 1)


def default_cap(space: GraspWrenchSpace) -> float:
    r"""The cap :math:`\bar s` [N]: 100 times the largest force the contacts' bounds sum to."""
    return 100.0 * _bound_sum(space)


def resolution(space: GraspWrenchSpace) -> float:
    r"""The smallest scale [N] the SOCPs resolve.

    :attr:`~egws.tolerances.Tolerances.accuracy` times the largest force the contacts' bounds sum to,
    :math:`\epsilon \sum_i f_{c,\max,i} \sqrt{1 + \mu_i^2}`. A scale below it is an interior-point solver's
    rendering of a ray that leaves the set at once (a grasp on the edge of closure shows 1e-10 N), reported as 0 as
    the hull backend does with its reach.
    """
    return TOL.accuracy * _bound_sum(space)


def _bound_sum(space: GraspWrenchSpace) -> float:
    return float(sum(c.max_force * np.sqrt(1.0 + c.friction**2) for c in space.contacts))


class ConicBackend(Backend):
    """Exact friction cones, the rays in batched SOCP blocks, screened by default (see the module docstring)."""

    name = "conic"
    closure = "exact"
    decides_closure = True
    accepts_limits = True
    summary = "exact Coulomb cones, exact SOCPs only for the facets that can be the weakest"

    def build(
        self,
        space: GraspWrenchSpace,
        W: FloatArray,
        limits: ForceLimits | None = None,
        *,
        all_facets: bool = True,
        cap: float | None = None,
    ) -> RayProblem:
        """The block template and the rays; ``data`` is ``(template, directions, all_facets)``.

        Raises
        ------
        ProblemTooLarge
            ``all_facets`` on more than :data:`MAX_EXACT_FACETS` facets (the screened default has no such bound).
        """
        F, k = len(W), len(space.contacts)
        if all_facets and F > MAX_EXACT_FACETS:
            raise ProblemTooLarge(
                f"exact cone forces of all {F} facets would take about {F * 1e-4:.0f} s (egws solves every facet "
                f"up to {MAX_EXACT_FACETS}); leave all_facets=False (Q and the weakest facet stay exact) or use "
                "method='hull' for a heat map"
            )
        limits = space.limits() if limits is None else limits
        cap = default_cap(space) if cap is None else cap
        mu = np.array([c.friction for c in space.contacts])
        template = ray_template(space.frame_wrenches, mu, limits, cap)
        rows = F if all_facets else min(F, BATCH)
        blocks = template.sizes
        return RayProblem(
            self.name,
            space,
            W,
            limits,
            socp_variables(rows, k),
            rows * sum(blocks),
            (template, facet_rays(W), all_facets),
        )

    def solve(self, problem: RayProblem) -> FloatArray:
        """The scales [N]; ``nan`` for facets screened out (see :meth:`shoot`)."""
        return self.shoot(problem).scales

    def shoot(self, problem: RayProblem) -> RayOutcome:
        """Solve every ray, or screen: exact scales where the minimum can be, closure from the axis rays.

        The exact closure test (one small SOCP) runs first: a grasp that is not force closure solves no ray. A
        closed grasp is screened from any positive axis rays, however small; one with an axis ray of exactly zero
        (closed by the test's margin, yet holding nothing along an axis) has every ray solved, up to
        :data:`MAX_EXACT_FACETS` facets.

        Raises
        ------
        SolverFailed
            Clarabel did not solve a batch (status, backend and size carried).
        """
        template, D, all_facets = problem.data
        outcome = self._shoot(template, D, all_facets, problem.space)
        scales = np.array(outcome.scales)
        floor = resolution(problem.space)
        scales[scales < floor] = 0.0
        axes = None if outcome.axes is None else np.where(outcome.axes < floor, 0.0, outcome.axes)
        return RayOutcome(frozen(scales), outcome.verdict, outcome.notes, None if axes is None else frozen(axes))

    def _shoot(self, template: RayTemplate, D: FloatArray, all_facets: bool, space: GraspWrenchSpace) -> RayOutcome:
        """:meth:`shoot` before the scales below :func:`resolution` are set to 0."""
        if all_facets:
            return RayOutcome(ray_scales(template, D))
        verdict = CLOSURE_TESTS[self.closure](space)  # one small SOCP: most candidates end here
        if not verdict.force_closure:
            note = "facet forces not computed: not force closure (all_facets=True solves every facet)"
            return RayOutcome(np.full(len(D), np.nan), verdict, (note,))
        screening = screen_weakest(template, D, floor=0.0)  # closure is established: any positive axis bounds
        if screening.certified:
            note = f"exact cone forces of {screening.solved - 12} of {len(D)} facets (the others proven stronger)"
            return RayOutcome(screening.scales, verdict, (note,), unit_axis_scales(screening, template.cap))
        if len(D) > MAX_EXACT_FACETS:  # closed by the test, yet an axis ray is zero: only every facet can tell
            raise ProblemTooLarge(
                f"this grasp is only just force closure (an axis ray holds nothing) and its {len(D)} facets would all "
                f"have to be solved (egws solves at most {MAX_EXACT_FACETS}); use method='hull' or a coarser mesh"
            )
        return RayOutcome(ray_scales(template, D), verdict)

    def worst_force(
        self, space: GraspWrenchSpace, limits: ForceLimits | None = None
    ) -> tuple[float, FloatArray | None]:
        r"""The weakest pure-force direction of the exact-cone set: sampled over the sphere, then refined.

        :math:`s(\hat g) = \max\{s : -s [\hat g; 0] \in K\}` is evaluated exactly on
        :data:`WORST_SAMPLES` evenly spread directions (screened, so only the candidates for the minimum are
        solved) and minimised from the best of them by Nelder-Mead on the tangent plane, each step one exact ray.
        The samples are about :math:`\sqrt{4\pi / N}` rad apart; a minimum narrower than that could be missed.
        """
        from scipy.optimize import minimize

        from ..sphere import fibonacci_sphere

        mu = np.array([c.friction for c in space.contacts])
        template = ray_template(
            space.frame_wrenches, mu, space.limits() if limits is None else limits, default_cap(space)
        )
        directions = fibonacci_sphere(WORST_SAMPLES)

        def rays(g: FloatArray) -> FloatArray:
            return -space.scale(np.hstack([g, np.zeros((len(g), 3))]))

        screening = screen_weakest(template, rays(directions))
        if not screening.certified:
            return 0.0, None
        best = directions[int(np.nanargmin(screening.scales))]
        e1, e2 = _tangents(best)

        def scale_at(ab: FloatArray) -> float:
            g = best + ab[0] * e1 + ab[1] * e2
            return float(ray_scales(template, rays((g / np.linalg.norm(g))[None, :]))[0])

        step = 2.0 * np.sqrt(4.0 * np.pi / WORST_SAMPLES)
        found = minimize(
            scale_at,
            np.zeros(2),
            method="Nelder-Mead",
            options={"initial_simplex": [[0.0, 0.0], [step, 0.0], [0.0, step]], "xatol": 1e-5, "fatol": 1e-9},
        )
        g = best + found.x[0] * e1 + found.x[1] * e2
        value = min(float(found.fun), float(np.nanmin(screening.scales)))
        return value, frozen(g / np.linalg.norm(g)) if value == float(found.fun) else frozen(best)


def _tangents(u: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors spanning the plane normal to the unit vector ``u``."""
    e1 = np.cross(u, np.eye(3)[int(np.argmin(np.abs(u)))])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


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
    return CONIC.solve(CONIC.build(gws, W, limits, cap=cap))
