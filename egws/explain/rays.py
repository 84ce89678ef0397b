r"""One facet's ray problem re-solved with its optimal contact forces and every multiplier, exact cones or hull.

For facet :math:`f` with torque-scaled task wrench :math:`w_f` and :math:`d_f = -w_f`, the exact-cone ray problem
(:mod:`egws.backends.socp`) in Clarabel's form :math:`\min q^T x` s.t. :math:`A x + z = b`, :math:`z \in K` has
optimal value :math:`p^\star = -s_f`. By the envelope theorem, with :math:`z^\star` its dual,

.. math:: \frac{\partial p^\star}{\partial b} = -z^\star, \qquad \frac{\partial p^\star}{\partial A} = z^\star
    x^{\star T},

so for a limit row :math:`u_r` (an upper bound in :math:`b`) :math:`\partial s_f / \partial u_r = z_r`, for a
lower bound :math:`\partial s_f / \partial \ell_r = -z_r`, for friction (the entry :math:`-\mu_i` of the cone row)
:math:`\partial s_f / \partial \mu_i = z_{\mathrm{cone},i,0}\, f_{n,i}`, and for anything that moves the wrench
rows :math:`\sum_i G_i f_i` at fixed forces, :math:`\delta s_f = y \cdot \delta(\sum_i G_i f_i)` with
:math:`y = -z_{\mathrm{eq}}`. Those are valid where :math:`s_f` is differentiable (a unique multiplier); they are
checked against central finite differences in the tests.

The hull backend's facet (the l1 set, :math:`P = \{w : a_k \cdot w \le b_k\}` at the active facet :math:`k`) gives
:math:`s_f = b_k / (a_k \cdot d_f)` and, for the vertices :math:`v_j` of that facet with barycentric weights
:math:`\lambda_j` of the hit point, :math:`\delta s_f = \sum_j \lambda_j\, y \cdot \delta v_j` with
:math:`y = a_k / (a_k \cdot d_f)`: the same :math:`y` form, with the contact forces
:math:`F_i = \sum_m \lambda_{i,m} e_{i,m}` made of the pyramid edges. No Pinocchio in this module.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray, frozen
from ..backends.conic import default_cap
from ..backends.socp import RayTemplate, build_rays, ray_template, solve_rays
from ..exceptions import InvalidInput, SolverFailed
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..mesh import ObjectModel
from ..tws import task_wrench_space

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..evaluation import GraspQuality

__all__ = [
    "explained_facet",
    "PYRAMID_METHODS",
    "FacetSolution",
    "NoWeakestFacet",
    "facet_weights",
    "motor_rows",
    "solve_facets",
    "solve_hull_facet",
    "task_wrenches",
]


def explained_facet(
    analyzer: GraspAnalyzer, evaluation: GraspQuality, facet: int | None, what: str
) -> tuple[int, FacetSolution]:
    """The facet to explain (default the weakest) and its force solution, or why there is nothing to explain.

    The solution is the hull facet's for the paper's l1 pyramids (:func:`solve_hull_facet`), else the facet's
    conic problem with the evaluation's limits (:func:`solve_facets`). ``what`` names the caller in the errors.

    Raises
    ------
    NoWeakestFacet
        The grasp is not force closure (and no facet was given), or has no contact.
    InvalidInput
        The limits are motor rows (``torque_model="motors"``), which are not joint-torque rows.
    """
    quality = evaluation.quality
    chosen = quality.weakest_facet if facet is None else int(facet)
    if chosen is None or quality.space is None or not evaluation.contacts:
        raise NoWeakestFacet(f"{what}: nothing binds: {evaluation.reason or quality.reason or 'no weakest facet'}")
    if motor_rows(analyzer, evaluation):
        raise InvalidInput(
            f"{what} reads the coupled limits as joint-torque rows; torque_model={analyzer.torque_model!r} has "
            "motor rows, which it does not name yet (use torque_model='joints')"
        )
    space = quality.space
    if quality.method in PYRAMID_METHODS and space.aggregation == "l1":
        return chosen, solve_hull_facet(analyzer.object, space, chosen)
    (solution,) = solve_facets(analyzer.object, space, [chosen], evaluation.limits)
    return chosen, solution


def motor_rows(analyzer: GraspAnalyzer, evaluation: GraspQuality) -> bool:
    """Whether the evaluation's coupled limits are motor rows (``torque_model="motors"``), not joint-torque rows.

    The explanations and the hand gradients read joint-torque rows only.
    """
    return evaluation.limits is not None and analyzer.torque_model != "joints"


class NoWeakestFacet(InvalidInput):
    """The grasp is not force closure (Q = 0): no facet binds, there is nothing to explain or differentiate."""


#: Backends that shoot at the linearised (pyramid) set: their facets are re-solved on the l1 hull's active facet.
PYRAMID_METHODS = ("hull", "lp")

#: Facets per exact-cone program when many are re-solved (bounded memory, as the backend's batches).
BATCH = 256


@dataclass(frozen=True, eq=False)
class FacetSolution:
    r"""A facet's ray problem at its optimum: forces and the multipliers that price each datum.

    Attributes
    ----------
    facet
        Facet index in the mesh.
    scale
        :math:`s_f` [N] (``inf`` when the cap was reached).
    components
        Contact forces in each contact's frame :math:`(f_n, f_1, f_2)` [N], shape (k, 3).
    forces
        The same forces in the object frame, :math:`F_i = f_n n_i + f_1 t_{1,i} + f_2 t_{2,i}` [N], shape (k, 3).
    wrench_dual
        :math:`y`, shape (6,), torque-scaled coordinates: :math:`\delta s_f = y \cdot \delta(\sum_i G_i f_i)`
        at fixed forces [1 per N of scaled wrench].
    upper, lower
        :math:`\partial s_f / \partial u_r` and :math:`\partial s_f / \partial \ell_r` of the limit rows, shape
        (r,) each (zero where a row is absent; units N per unit of the row, N/(N*m) for torque rows).
    friction
        :math:`\partial s_f / \partial \mu_i` [N], shape (k,).
    max_force
        :math:`\partial s_f / \partial f_{c,\max,i}` through the aggregation's limits (the paper's model), shape
        (k,), or ``None`` when the limits are not the aggregation's (the coupled model).
    method
        ``"conic"`` or ``"hull"``.
    """

    facet: int
    scale: float
    components: FloatArray
    forces: FloatArray
    wrench_dual: FloatArray
    upper: FloatArray
    lower: FloatArray
    friction: FloatArray
    max_force: FloatArray | None
    method: str = "conic"

    @property
    def limit_dual(self) -> FloatArray:
        r"""The limit rows' dual :math:`\eta = \partial s_f / \partial u + \partial s_f / \partial \ell`, shape (r,).

        :math:`\delta s_f = -\eta \cdot \delta(L f)` for a change of the rows' coefficients at fixed forces.
        """
        return np.asarray(self.upper + self.lower)


def task_wrenches(obj: ObjectModel, space: GraspWrenchSpace) -> FloatArray:
    """Torque-scaled task wrenches :math:`D_L w_f` of every facet about the space's reference, shape (F, 6)."""
    return np.asarray(space.scale(task_wrench_space(obj, space.reference).wrenches))


def _max_force_l1(space: GraspWrenchSpace, components: FloatArray, eta: FloatArray) -> FloatArray:
    r"""l1: :math:`N_{i,0} = 1 / f_{c,\max,i}`, so :math:`\partial s / \partial f_{c,\max,i} = \eta_0 f_{n,i} / f^2`.

    Here :math:`f = f_{c,\max,i}`.
    """
    fmax = np.array([c.max_force for c in space.contacts])
    return np.asarray(eta[0] * components[:, 0] / fmax**2)


def _max_force_linf(space: GraspWrenchSpace, components: FloatArray, eta: FloatArray) -> FloatArray:
    r"""linf: :math:`u_i = f_{c,\max,i}`, so :math:`\partial s / \partial f_{c,\max,i} = \partial s / \partial u_i`.

    That is the row's dual :math:`\eta_i` (the lower bounds are absent).
    """
    return np.asarray(eta, dtype=float).copy()


#: :math:`\partial s / \partial f_{c,\max}` of each aggregation's limits, from the forces and the limit duals.
MAX_FORCE_DERIVATIVES = {"l1": _max_force_l1, "linf": _max_force_linf}


def solve_facets(
    obj: ObjectModel,
    space: GraspWrenchSpace,
    facets: Sequence[int] | np.ndarray,
    limits: ForceLimits | None = None,
    *,
    cap: float | None = None,
) -> tuple[FacetSolution, ...]:
    """Re-solve the exact-cone ray problem of each facet (in batches) and read its forces and multipliers.

    Parameters
    ----------
    obj
        The object (its task wrenches).
    space
        The grasp wrench space of the contacts (``QualityResult.space``).
    facets
        Facet indices, shape (B,).
    limits
        The force limits the quality used (the coupled joint torques); ``None``: the aggregation's, and then
        :attr:`FacetSolution.max_force` is filled in.
    cap
        The cap of the scales [N]; default :func:`~egws.backends.conic.default_cap`.

    Raises
    ------
    SolverFailed
        Clarabel did not solve a batch.
    """
    rows = np.asarray(facets, dtype=int).reshape(-1)
    W = task_wrenches(obj, space)
    aggregation = limits is None
    used = space.limits() if limits is None else limits
    mu = np.array([c.friction for c in space.contacts])
    template = ray_template(space.frame_wrenches, mu, used, default_cap(space) if cap is None else cap)
    out: list[FacetSolution] = []
    for start in range(0, len(rows), BATCH):
        chunk = rows[start : start + BATCH]
        out.extend(_solve_chunk(space, template, -W[chunk], chunk, aggregation))
    return tuple(out)


def _solve_chunk(
    space: GraspWrenchSpace, t: RayTemplate, D: FloatArray, facets: np.ndarray, aggregation: bool
) -> list[FacetSolution]:
    """Solve one batch of blocks and read each block's forces and multipliers."""
    solution = solve_rays(build_rays(t, D), backend="explain")
    normals = np.array([c.normal for c in space.contacts])
    frames = [c.frame() for c in space.contacts]
    t1 = np.array([f[0] for f in frames])
    t2 = np.array([f[1] for f in frames])
    up, lo = solution.limit_duals
    out = []
    for b in range(len(D)):
        comp = solution.forces[b]
        du, dl = up[b], -lo[b]
        forces = comp[:, :1] * normals + comp[:, 1:2] * t1 + comp[:, 2:3] * t2
        fmax = MAX_FORCE_DERIVATIVES[space.aggregation](space, comp, du + dl) if aggregation else None
        out.append(
            FacetSolution(
                facet=int(facets[b]),
                scale=float(solution.scales[b]),
                components=frozen(comp),
                forces=frozen(forces),
                wrench_dual=frozen(-solution.wrench_duals[b]),
                upper=frozen(du),
                lower=frozen(dl),
                friction=frozen(solution.cone_duals[b, :, 0] * comp[:, 0]),
                max_force=None if fmax is None else frozen(fmax),
            )
        )
    return out


#: Distances of edge wrenches from the active facet's plane tried in turn, as fractions of the hull's scale.
ON_FACET = (1e-9, 1e-7, 1e-5)


def facet_weights(E: FloatArray, a: FloatArray, b: float, point: FloatArray, scale: float) -> FloatArray:
    r"""Convex weights :math:`\lambda \ge 0`, :math:`\sum \lambda = 1`, of the points on a hull facet giving ``point``.

    The points :math:`E` (N, 6) within a distance of the plane :math:`a \cdot w = b` (:data:`ON_FACET` times
    ``scale``) are combined by non-negative least squares; the weights of the others are zero.

    Raises
    ------
    SolverFailed
        No tolerance represents the point to within :math:`10^{-7}` of ``scale``.
    """
    from scipy.optimize import nnls  # imported here: scipy.optimize costs about 0.5 s of every `egws evaluate`

    residual = np.inf
    for tol in ON_FACET:
        on = np.flatnonzero(np.abs(E @ a - b) <= tol * max(scale, 1.0))
        if on.size == 0:
            continue
        system = np.vstack([E[on].T, np.ones((1, len(on)))])
        weights, residual = nnls(system, np.concatenate([point, [1.0]]))
        if residual <= 1e-7 * max(scale, 1.0):
            flat = np.zeros(len(E))
            flat[on] = weights
            return flat
    raise SolverFailed("hull facet weights", "inaccurate", f"the hit point is {residual:.3g} off the facet's points")


def solve_hull_facet(obj: ObjectModel, space: GraspWrenchSpace, facet: int) -> FacetSolution:
    r"""The hull backend's ray of one facet (l1 set): active hull facet, barycentric weights, forces and :math:`y`.

    With the active facet :math:`k` (largest :math:`a_k \cdot d / b_k`), the hit point :math:`s\, d` is written as
    a convex combination of the edge wrenches on that facet (non-negative least squares), giving each contact's
    force :math:`F_i = \sum_m \lambda_{i,m} e_{i,m}` and its frame components. Then
    :math:`\partial s / \partial f_{c,\max,i} = h_i \cdot F_i / f_{c,\max,i}` and
    :math:`\partial s / \partial \mu_i = h_i \cdot F_{t,i} / \mu_i` with :math:`h_i` the wrench dual carried to
    contact :math:`i` (:func:`egws.explain.gradients.force_prices`).

    Raises
    ------
    InvalidInput
        ``gws="linf"`` (its hull is a Minkowski sum; use the conic backend).
    NoWeakestFacet
        The origin is not interior to the hull.
    """
    from .gradients import force_prices

    if space.aggregation != "l1":
        raise InvalidInput(f"hull gradients need gws='l1', got {space.aggregation!r}; use method='conic'")
    poly = space.polytope
    if not poly.contains_origin_strictly():
        raise NoWeakestFacet("the hull does not contain the origin: no active facet")
    d = -task_wrenches(obj, space)[facet]
    gauge = poly.A @ d / poly.b
    active = int(np.argmax(gauge))
    a, b_k = poly.A[active], float(poly.b[active])
    s = 1.0 / float(gauge[active])
    E = space.edges.reshape(-1, 6)
    flat = facet_weights(E, a, b_k, s * d, poly.scale)
    lam = flat.reshape(space.edges.shape[:2])  # (k, M)
    M = space.edges.shape[1]
    theta = 2.0 * np.pi * np.arange(M) / M
    contacts = space.contacts
    fmax = np.array([c.max_force for c in contacts])
    mu = np.array([c.friction for c in contacts])
    fn = lam.sum(axis=1) * fmax
    comp = np.stack(
        [fn, (lam * np.cos(theta)).sum(axis=1) * fmax * mu, (lam * np.sin(theta)).sum(axis=1) * fmax * mu], 1
    )
    frames = [c.frame() for c in contacts]
    normals = np.array([c.normal for c in contacts])
    forces = comp[:, :1] * normals + np.array([comp[i, 1] * f[0] + comp[i, 2] * f[1] for i, f in enumerate(frames)])
    y = a / float(a @ d)
    h = force_prices(space, y)
    tangential = forces - comp[:, :1] * normals
    dmu = np.where(mu > 0, np.einsum("kj,kj->k", h, tangential) / np.where(mu > 0, mu, 1.0), 0.0)
    empty = np.zeros(1)
    return FacetSolution(
        facet=int(facet),
        scale=s,
        components=frozen(comp),
        forces=frozen(forces),
        wrench_dual=frozen(y),
        upper=frozen(empty),
        lower=frozen(empty),
        friction=frozen(dmu),
        max_force=frozen(np.einsum("kj,kj->k", h, forces) / fmax),
        method="hull",
    )
