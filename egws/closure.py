r"""Force closure: whether the origin is an interior point of the grasp wrench space, one test per kind of set.

``"pyramid"``
    The linearised (pyramid) sets of both aggregations are truncations of the image of the same friction pyramids,
    so the origin is interior to one iff it is interior to the other: the small l1 hull decides, through
    :meth:`~egws.polytope.Polytope.contains_origin_strictly`.
``"exact"``
    The image :math:`G(C)` of the product of the exact Coulomb cones is the whole space iff :math:`G` restricted to
    the cones' span has rank 6 and some internal force lies in the relative interior of every cone (see
    :func:`conic_force_closure`).

Each backend names its test (:attr:`egws.backends.base.Backend.closure`); :data:`CLOSURE_TESTS` maps the names to
the tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .gws import GraspWrenchSpace
from .polytope import DegenerateHull, Polytope
from .tolerances import TOL

#: Smallest interior margin :math:`t^*` of the exact-cone test that counts as force closure (unit normal forces).
CLOSURE_MARGIN = 1e-7


@dataclass(frozen=True)
class ClosureVerdict:
    """Outcome of a force-closure test.

    Attributes
    ----------
    force_closure
        Whether the origin is an interior point of the set.
    reason
        Why not (``None`` when it is force closure).
    polytope
        The l1 pyramid hull, when the test built it (reused by the metrics), else ``None``.
    """

    force_closure: bool
    reason: str | None
    polytope: Polytope | None = None


def _pyramid_hull(space: GraspWrenchSpace) -> tuple[Polytope | None, str | None]:
    try:
        return space.closure_polytope, None
    except DegenerateHull as exn:
        return None, str(exn)


def _pyramid_reason(polytope: Polytope | None, problem: str | None) -> str:
    if polytope is None:
        return f"not force closure: degenerate grasp wrench space ({problem})"
    if polytope.dim < 6:
        return (
            f"not force closure: the contact wrenches span only a {polytope.dim}-dimensional subspace "
            "of the 6-D wrench space"
        )
    return "not force closure: the origin lies on the boundary of the grasp wrench space"


def pyramid_closure(space: GraspWrenchSpace) -> ClosureVerdict:
    """Force closure of the linearised set: the origin strictly inside the l1 hull of every edge wrench."""
    polytope, problem = _pyramid_hull(space)
    if polytope is not None and polytope.contains_origin_strictly():
        return ClosureVerdict(True, None, polytope)
    return ClosureVerdict(False, _pyramid_reason(polytope, problem), polytope)


def conic_force_closure(gws: GraspWrenchSpace) -> bool:
    r"""Force closure with exact cones: the contacts' cone images span :math:`\mathbb{R}^6` around the origin.

    The image :math:`G(C)` of the product cone is the whole space iff :math:`G` restricted to the span of the cones
    has rank 6 and some internal force lies in the relative interior of every cone. The second test is the program

    .. math::

        \max t \quad\text{s.t.}\quad \sum_i G_i f_i = 0,\ \|f_{i,t}\| \le \mu_i (f_{i,n} - t),\
        t \le f_{i,n} \le 1,

    with force closure iff :math:`t^* >` :data:`CLOSURE_MARGIN` (for :math:`\mu_i = 0` the cone is the normal ray
    and only :math:`f_{i,n} > 0` is asked). cvxpy is imported here, on first use.
    """
    Gn, Gt1, Gt2 = gws.frame_wrenches
    mu = np.array([c.friction for c in gws.contacts])
    rubbing = mu > 0.0
    span = np.vstack([Gn, Gt1[rubbing], Gt2[rubbing]])
    sing = np.linalg.svd(span, compute_uv=False)
    if len(sing) < 6 or sing[5] <= TOL.rank * sing[0]:
        return False
    import cvxpy as cp

    from .solvers import solve

    k = len(gws.contacts)
    fn, f1, f2, t = cp.Variable(k), cp.Variable(k), cp.Variable(k), cp.Variable()
    constraints = [
        Gn.T @ fn + Gt1.T @ f1 + Gt2.T @ f2 == 0,
        cp.SOC(cp.multiply(mu, fn - t), cp.vstack([f1, f2]), axis=0),
        fn >= t,
        fn <= 1.0,
    ]
    problem = cp.Problem(cp.Maximize(t), constraints)
    solve(problem, name="force-closure SOCP", backend="conic")
    return t.value is not None and float(np.asarray(t.value)) > CLOSURE_MARGIN


def exact_cone_closure(space: GraspWrenchSpace) -> ClosureVerdict:
    """Force closure of the exact-cone set (:func:`conic_force_closure`).

    The l1 pyramid hull is built only when the test fails, to say why: the pyramids are inscribed in the cones, so
    a set the cones do not close is not closed by the pyramids either.
    """
    if conic_force_closure(space):
        return ClosureVerdict(True, None)
    polytope, problem = _pyramid_hull(space)
    reason = (
        "not force closure: the exact friction cones do not span every wrench "
        "(no internal force strictly inside every cone, or fewer than 6 independent wrench directions)"
    )
    if polytope is not None and polytope.dim < 6:
        reason += f"; the contact wrenches span only a {polytope.dim}-dimensional subspace"
    return ClosureVerdict(False, reason, polytope)


def blocked_verdict(blocked: np.ndarray, why: str = "") -> ClosureVerdict:
    r"""Not force closure: the contacts produce nothing along the axis directions ``blocked`` (indices 0 to 11).

    Index :math:`k < 6` is :math:`+e_k`, :math:`k \ge 6` is :math:`-e_{k-6}`; components 0 to 2 are forces,
    3 to 5 torques, in the object frame. ``why`` opens the reason when given.
    """
    names = []
    for k in np.asarray(blocked).tolist():
        sign, axis = ("+", "-")[k // 6], "xyz"[k % 3]
        names.append(f"no force along {sign}{axis}" if k % 6 < 3 else f"no torque about {sign}{axis}")
    return ClosureVerdict(False, f"not force closure: {why}the contacts can produce " + ", ".join(names))


def separating_axes(space: GraspWrenchSpace) -> np.ndarray:
    r"""The axis directions :math:`y = \pm e_k` that no contact force has a positive component along.

    A unit force in contact :math:`i`'s cone has the wrench :math:`G_i f` with
    :math:`\max_{f \in C_i,\, f_n = 1} y \cdot G_i f = a_n + \mu_i \|a_t\|`,
    :math:`a_n = y \cdot G^n_i`, :math:`a_t = (y \cdot G^1_i, y \cdot G^2_i)`. When that is :math:`\le 0` for every
    contact, every wrench of the set (exact cones, and the pyramids inscribed in them) has
    :math:`y \cdot w \le 0`: the origin is on the boundary and the grasp is not force closure. Microseconds, so it
    runs before any hull or cone program.

    Returns
    -------
    numpy.ndarray
        Indices (0 to 11, as in :func:`blocked_verdict`) of the separating axes; empty when none separates.
    """
    Gn, G1, G2 = space.frame_wrenches  # (k, 6) each
    mu = np.array([c.friction for c in space.contacts])
    reach = np.concatenate([Gn, -Gn], axis=1) + mu[:, None] * np.hypot(
        np.concatenate([G1, -G1], axis=1), np.concatenate([G2, -G2], axis=1)
    )  # (k, 12): largest y . w of a unit normal force of each contact, per axis direction y
    scale = float(np.max(np.abs(reach))) if reach.size else 1.0
    return np.flatnonzero(np.all(reach <= TOL.rank * scale, axis=0))


def quick_closure(space: GraspWrenchSpace) -> ClosureVerdict | None:
    """A non-closure verdict when an axis separates the contact cones (:func:`separating_axes`), else ``None``.

    The reason also says whether the pyramid edge wrenches span fewer than six dimensions (as the hull test would).
    """
    blocked = separating_axes(space)
    if not blocked.size:
        return None
    edges = np.asarray(space.edges, dtype=float).reshape(-1, 6)
    sing = np.linalg.svd(edges, compute_uv=False)
    rank = int(np.sum(sing > TOL.hull * float(np.linalg.norm(edges, axis=1).max()) * np.sqrt(len(edges))))
    if rank < 6:
        why = f"the contact wrenches span only a {rank}-dimensional subspace of the 6-D wrench space; "
    else:
        why = "the origin lies on the boundary of the grasp wrench space; "
    return blocked_verdict(blocked, why)


#: Force-closure test of each kind of set, by the name a backend gives in :attr:`~egws.backends.base.Backend.closure`.
CLOSURE_TESTS: dict[str, Callable[[GraspWrenchSpace], ClosureVerdict]] = {
    "pyramid": pyramid_closure,
    "exact": exact_cone_closure,
}
