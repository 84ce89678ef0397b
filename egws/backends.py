r"""Ray-shooting backends: the largest scale :math:`s_f` with :math:`-s_f w_f` in the grasp wrench space.

Every backend returns, for task wrenches :math:`w_f` (rows of ``W``, torque-scaled like the GWS), the scales

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\},

``inf`` where the ray never leaves the set. ``"hull"`` and ``"lp"`` work on the linearised (pyramid) set and agree
to solver precision; ``"conic"`` uses the exact Coulomb cones.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from .arrays import FloatArray
from .contacts import contact_wrench_maps
from .gws import ForceLimits, GraspWrenchSpace, torque_scaling
from .solvers import solve

METHODS: tuple[str, ...] = ("hull", "lp", "conic")

#: Below this optimum of the ray LP (z = 1/s) the scale is reported as unbounded.
LP_ZERO = 1e-12


def scales_hull(gws: GraspWrenchSpace, W: FloatArray) -> FloatArray:
    r"""All scales in one vectorised pass over the Qhull facets: :math:`s_f = 1/\max_k (A_k \cdot (-w_f)/b_k)`.

    Parameters
    ----------
    gws
        The grasp wrench space (its Qhull polytope is computed and cached on first use).
    W
        Torque-scaled task wrenches, shape (F, 6).
    """
    return gws.polytope.scales(-W)


def scales_lp(gws: GraspWrenchSpace, W: FloatArray) -> FloatArray:
    r"""The paper's eq. (5), one linear program per ray, compiled once and re-solved.

    .. math::

        z^* = \max_x\ T^T x \quad \text{s.t.}\quad G_j^T x \le 1 \ \ \forall j, \qquad s = 1 / z^*,

    with :math:`T = -w_f` and :math:`G_j` the vertices of the set. :math:`z^*` is the gauge of the set at
    :math:`T`: an unbounded LP means the ray leaves the set at once (:math:`s = 0`), :math:`z^* = 0` an unbounded
    ray (:math:`s = \infty`). For ``"l1"`` the :math:`G_j` are the edge wrenches. For ``"linf"`` the vertices are
    the sums :math:`\sum_i v_i` with :math:`v_i \in \{0\} \cup \text{edges}_i`, and the constraints on all of
    them are written without enumerating them: :math:`\sum_i \max(0, \max_k e_{ik}^T x) \le 1`, i.e.
    :math:`E_i x \le u_i,\ u \ge 0,\ \sum_i u_i \le 1`.

    Raises
    ------
    SolverFailed
        Clarabel raised or returned anything but optimal or unbounded.
    """
    ray = cp.Parameter(6)
    x = cp.Variable(6)
    if gws.aggregation == "l1":
        constraints = [gws.edges.reshape(-1, 6) @ x <= 1.0]
    else:
        # Minkowski vertices v = sum_i v_i, v_i in {0} u edges_i: v^T x <= 1 for all of them is
        # sum_i max(0, max_k e_ik^T x) <= 1, written with one epigraph variable per contact.
        u = cp.Variable(len(gws.contacts), nonneg=True)
        constraints = [e @ x <= u[i] for i, e in enumerate(gws.edges)] + [cp.sum(u) <= 1.0]
    problem = cp.Problem(cp.Maximize(ray @ x), constraints)
    out = np.empty(len(W))
    for f, w in enumerate(W):
        ray.value = -w
        status = solve(problem, name=f"ray LP (facet {f})", accept=("optimal", "unbounded"))
        if status == "unbounded":
            out[f] = 0.0
            continue
        z = float(problem.value)
        out[f] = np.inf if z <= LP_ZERO else 1.0 / z
    return out


def scales_conic(
    gws: GraspWrenchSpace, W: FloatArray, *, limits: ForceLimits | None = None, cap: float | None = None
) -> FloatArray:
    r"""Exact Coulomb cones, every facet in one separable second-order cone program.

    .. math::

        \max \sum_f s_f \quad\text{s.t.}\quad \sum_i G_i f_{f,i} = -s_f w_f,\quad
        \|f_{f,i,t}\| \le \mu_i f_{f,i,n},\quad \ell \le L(f_{f,\cdot}) \le u,\quad 0 \le s_f \le \bar s,

    where the linear force limits :math:`L` are :math:`\sum_i f_{f,i,n} / f_{c,\max,i} \le 1` for ``"l1"``,
    :math:`f_{f,i,n} \le f_{c,\max,i}` for ``"linf"``, or any :class:`~egws.gws.ForceLimits` (joint torques of
    a coupled hand). The blocks share no variable, so maximising the sum maximises every :math:`s_f`. The cap
    :math:`\bar s` keeps the problem bounded when some push is carried by the structure at no cost (a force in
    the null space of the finger Jacobians); a scale that reaches it is reported as ``inf``.

    Parameters
    ----------
    gws
        The grasp wrench space whose contacts, aggregation and torque scaling are used (not its pyramid).
    W
        Torque-scaled task wrenches, shape (F, 6).
    limits
        Linear force limits; default those of ``gws.aggregation``.
    cap
        Upper bound :math:`\bar s` [N]; default 100 times the largest force the contacts' bounds sum to.

    Raises
    ------
    SolverFailed
        Clarabel raised or did not reach an optimum.
    """
    contacts = gws.contacts
    F, k = len(W), len(contacts)
    limits = ForceLimits.of(gws.aggregation, contacts) if limits is None else limits
    if cap is None:
        cap = 100.0 * sum(c.max_force * np.sqrt(1.0 + c.friction**2) for c in contacts)
    Gn, Gt1, Gt2 = _frame_wrenches(gws)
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
    solve(problem, name="conic ray SOCP")
    values = np.clip(np.asarray(s.value, dtype=float), 0.0, None)
    values[values >= cap * (1.0 - 1e-6)] = np.inf
    return values


def _frame_wrenches(gws: GraspWrenchSpace) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Torque-scaled wrenches of a unit force along each contact's normal, t1 and t2, each of shape (k, 6)."""
    maps = contact_wrench_maps(gws.contacts, gws.reference) * torque_scaling(gws.torque_length)[None, :, None]
    frames = [c.frame() for c in gws.contacts]
    Gn = np.stack([maps[i] @ c.normal for i, c in enumerate(gws.contacts)])
    Gt1 = np.stack([maps[i] @ frames[i][0] for i in range(len(frames))])
    Gt2 = np.stack([maps[i] @ frames[i][1] for i in range(len(frames))])
    return Gn, Gt1, Gt2


def conic_force_closure(gws: GraspWrenchSpace) -> bool:
    r"""Force closure with exact cones: the contacts' cone images span :math:`\mathbb{R}^6` around the origin.

    The image :math:`G(C)` of the product cone is the whole space iff :math:`G` restricted to the span of the cones
    has rank 6 and some internal force lies in the relative interior of every cone. The second test is the program

    .. math::

        \max t \quad\text{s.t.}\quad \sum_i G_i f_i = 0,\ \|f_{i,t}\| \le \mu_i (f_{i,n} - t),\
        t \le f_{i,n} \le 1,

    with force closure iff :math:`t^* > 0` (for :math:`\mu_i = 0` the cone is the normal ray and only
    :math:`f_{i,n} > 0` is asked).
    """
    Gn, Gt1, Gt2 = _frame_wrenches(gws)
    mu = np.array([c.friction for c in gws.contacts])
    rubbing = mu > 0.0
    span = np.vstack([Gn, Gt1[rubbing], Gt2[rubbing]])
    sing = np.linalg.svd(span, compute_uv=False)
    if len(sing) < 6 or sing[5] <= 1e-9 * sing[0]:
        return False
    k = len(gws.contacts)
    fn, f1, f2, t = cp.Variable(k), cp.Variable(k), cp.Variable(k), cp.Variable()
    constraints = [
        Gn.T @ fn + Gt1.T @ f1 + Gt2.T @ f2 == 0,
        cp.SOC(cp.multiply(mu, fn - t), cp.vstack([f1, f2]), axis=0),
        fn >= t,
        fn <= 1.0,
    ]
    problem = cp.Problem(cp.Maximize(t), constraints)
    solve(problem, name="force-closure SOCP")
    return t.value is not None and float(np.asarray(t.value)) > 1e-7
