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

from .arrays import FloatArray
from .gws import GraspWrenchSpace
from .polytope import DegenerateHull, Polytope
from .tolerances import TOL

#: The twelve axis directions :math:`+e_0 \dots +e_5, -e_0 \dots -e_5` of the wrench space, shape (12, 6).
AXES = np.vstack([np.eye(6), -np.eye(6)])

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
    and only :math:`f_{i,n} > 0` is asked).
    """
    if _cone_span_dimension(gws) < 6:
        return False
    Gn, Gt1, Gt2 = gws.frame_wrenches
    if np.any(np.all(cone_reach(gws, resultant_directions(Gn)) <= 0.0, axis=1)):
        return False  # a half-space holds every cone wrench: t* = 0, without the program
    mu = np.array([c.friction for c in gws.contacts])
    return _interior_margin(Gn, Gt1, Gt2, mu) > CLOSURE_MARGIN


def cone_reach(space: GraspWrenchSpace, directions: FloatArray) -> FloatArray:
    r"""Largest :math:`y \cdot w` of a unit normal force in each contact's exact cone, per direction :math:`y`.

    A force :math:`f` of contact :math:`i` with :math:`f_n = 1` in its cone has the wrench :math:`G_i f`, and
    :math:`\max_{f \in C_i,\, f_n = 1} y \cdot G_i f = a_n + \mu_i \|a_t\|` with :math:`a_n = y \cdot G^n_i` and
    :math:`a_t = (y \cdot G^1_i, y \cdot G^2_i)`. When it is :math:`\le 0` for every contact, every wrench of the
    set (exact cones, the pyramids inscribed in them, and any force limits within them) has :math:`y \cdot w \le 0`.

    Parameters
    ----------
    space
        The grasp wrench space.
    directions
        Directions :math:`y`, shape (D, 6).

    Returns
    -------
    numpy.ndarray
        Shape (D, k).
    """
    Gn, G1, G2 = space.frame_wrenches  # (k, 6) each
    mu = np.array([c.friction for c in space.contacts])
    Y = np.asarray(directions, dtype=float)
    return Y @ Gn.T + mu * np.hypot(Y @ G1.T, Y @ G2.T)


def resultant_directions(Gn: FloatArray) -> FloatArray:
    r"""Directions that often separate a grasp that does not close, from its unit normal wrenches ``Gn`` (k, 6).

    Minus the resultant :math:`\sum_i G^n_i`, minus its force part and its torque part alone, and minus each
    contact's normal wrench; the zero ones left out, shape (D, 6). On sampled Barrett grasps of the cup, one of them
    separates (:func:`cone_reach`) more than half of the grasps that do not close, in a few microseconds where the
    closure program takes a few hundred.
    """
    candidates = np.empty((3 + len(Gn), 6))
    candidates[0] = candidates[1] = candidates[2] = -Gn.sum(axis=0)
    candidates[1, 3:] = candidates[2, :3] = 0.0
    candidates[3:] = -Gn
    return candidates[np.any(candidates != 0.0, axis=1)]


def holds_nothing_along(space: GraspWrenchSpace, direction: FloatArray) -> bool:
    r"""Whether an axis or resultant direction proves that the set holds no positive multiple of ``direction`` (6,).

    A direction :math:`y` (:data:`AXES`, :func:`resultant_directions`) with every :func:`cone_reach` :math:`\le 0`
    and :math:`y \cdot d > 0` keeps :math:`s\, d` out of the set for every :math:`s > 0`: the ray's scale is 0,
    whatever the force limits (a cheap certificate; ``False`` proves nothing).
    """
    Y = np.vstack([AXES, resultant_directions(space.frame_wrenches[0])])
    separating = np.all(cone_reach(space, Y) <= 0.0, axis=1)
    return bool(np.any(separating & (Y @ np.asarray(direction, dtype=float) > 0.0)))


def _interior_margin(Gn: FloatArray, Gt1: FloatArray, Gt2: FloatArray, mu: FloatArray) -> float:
    r""":math:`t^*` of the closure program, solved in Clarabel's standard form.

    With :math:`x = (t, f_n, f_1, f_2)`: :math:`\min -t` subject to the six equalities
    :math:`G^n f_n + G^1 f_1 + G^2 f_2 = 0`, the inequalities :math:`t - f_{n,i} \le 0` and :math:`f_{n,i} \le 1`,
    and one cone :math:`(\mu_i (f_{n,i} - t), f_{1,i}, f_{2,i}) \in \mathcal{L}^3` per contact. The program is
    always feasible (:math:`x = 0`) and bounded (:math:`t \le 1`).
    """
    import scipy.sparse as sp

    from .solvers import solve_standard_form

    k = len(mu)
    n = 1 + 3 * k
    i = np.arange(k)
    eq = np.hstack([np.zeros((6, 1)), Gn.T, Gt1.T, Gt2.T])
    ineq = np.zeros((2 * k, n))
    ineq[i, 0], ineq[i, 1 + i] = 1.0, -1.0
    ineq[k + i, 1 + i] = 1.0
    cone = np.zeros((3 * k, n))
    cone[3 * i, 0], cone[3 * i, 1 + i] = mu, -mu
    cone[3 * i + 1, 1 + k + i] = -1.0
    cone[3 * i + 2, 1 + 2 * k + i] = -1.0
    A = sp.csc_matrix(np.vstack([eq, ineq, cone]))
    b = np.concatenate([np.zeros(6 + k), np.ones(k), np.zeros(3 * k)])
    q = np.zeros(n)
    q[0] = -1.0
    cones = [("zero", 6), ("nonneg", 2 * k)] + [("soc", 3)] * k
    x, _ = solve_standard_form(
        q, A, b, cones, name="force-closure SOCP", backend="conic", certify=lambda _x, gap: gap <= CLOSURE_MARGIN
    )
    return float(x[0])


def exact_cone_closure(space: GraspWrenchSpace) -> ClosureVerdict:
    """Force closure of the exact-cone set (:func:`conic_force_closure`).

    When the test fails the reason says how many independent directions the cones' wrenches span (a singular value
    decomposition, no hull).
    """
    if conic_force_closure(space):
        return ClosureVerdict(True, None)
    reason = (
        "not force closure: the exact friction cones do not span every wrench "
        "(no internal force strictly inside every cone, or fewer than 6 independent wrench directions)"
    )
    dim = _cone_span_dimension(space)
    if dim < 6:
        reason += f"; the contact wrenches span only a {dim}-dimensional subspace"
    return ClosureVerdict(False, reason)


def _cone_span_dimension(space: GraspWrenchSpace) -> int:
    """Dimension of the span of the contacts' cone wrenches (normals, and tangents where there is friction)."""
    Gn, Gt1, Gt2 = space.frame_wrenches
    rubbing = np.array([c.friction > 0.0 for c in space.contacts])
    sing = np.linalg.svd(np.vstack([Gn, Gt1[rubbing], Gt2[rubbing]]), compute_uv=False)
    return int(np.sum(sing > TOL.rank * sing[0])) if sing.size and sing[0] > 0 else 0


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

    When every contact's :func:`cone_reach` along :math:`y` is :math:`\le 0` (to
    :attr:`~egws.tolerances.Tolerances.rank` of the largest), every wrench of the set has :math:`y \cdot w \le 0`:
    the origin is on the boundary and the grasp is not force closure. Microseconds, so it runs before any hull or
    cone program.

    Returns
    -------
    numpy.ndarray
        Indices (0 to 11, as in :func:`blocked_verdict`) of the separating axes; empty when none separates.
    """
    reach = cone_reach(space, AXES)  # (12, k)
    scale = float(np.max(np.abs(reach))) if reach.size else 1.0
    return np.flatnonzero(np.all(reach <= TOL.rank * scale, axis=1))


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
