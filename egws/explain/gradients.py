r"""Gradients of Q and of a soft-min of the facet forces with respect to the contacts and the force limits.

Q is the active facet's scale :math:`s_{f^\star}`; where the minimum is unique and the ray problem has unique
multipliers, :math:`\nabla Q = \nabla s_{f^\star}` (at ties Q is only directionally differentiable: the gradient
of each tied facet is a one-sided slope). The smooth alternative over all facets is

.. math:: S_T = -T \log \sum_f e^{-s_f / T}, \qquad \nabla S_T = \sum_f \frac{e^{-s_f/T}}{\sum_g e^{-s_g/T}}
    \nabla s_f, \qquad Q - T \log F \le S_T \le Q,

with a temperature :math:`T` [N]. Each :math:`\nabla s_f` comes from the envelope theorem
(:mod:`egws.explain.rays`): at fixed optimal forces, with :math:`y` the wrench dual (torque-scaled) and
:math:`a_t = y_{4:6} / L`, a contact force :math:`F_i` at :math:`p_i` (reference :math:`c`) is priced by

.. math:: h_i = y_{1:3} + a_t \times (p_i - c), \qquad \delta s = h_i \cdot \delta F_i + (F_i \times a_t)
    \cdot \delta p_i,

so :math:`\partial s / \partial p_i = F_i \times a_t` [N/m], and a normal moves the force through the contact
frame, :math:`\delta F_i = f_n \delta n + f_1 \delta t_1 + f_2 \delta t_2` with the tangents of
:func:`egws.contacts.tangent_basis` differentiated (the exact cone does not depend on their choice; the pyramid
does). Normals are unit vectors: their gradient lies in the tangent plane. The force limits' rows enter through
:math:`\delta s = -\eta \cdot \delta(L f)` (:attr:`~egws.explain.rays.FacetSolution.limit_dual`). No Pinocchio.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import FloatArray, frozen
from ..contacts import Contact
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..quality import QualityResult
from .rays import PYRAMID_METHODS, FacetSolution, NoWeakestFacet, solve_facets, solve_hull_facet

__all__ = [
    "ContactGradient",
    "contact_gradient",
    "force_prices",
    "quality_gradient",
    "soft_min",
    "soft_min_gradient",
    "tangent_derivatives",
]


@dataclass(frozen=True, eq=False)
class ContactGradient:
    r"""Derivatives of a scale (Q, one facet's :math:`s_f` or the soft-min) [N per unit of each input].

    Attributes
    ----------
    value
        The differentiated value [N].
    position
        :math:`\partial / \partial p_i` [N/m], shape (k, 3), object frame.
    normal
        :math:`\partial / \partial n_i` [N], shape (k, 3), in each normal's tangent plane.
    friction
        :math:`\partial / \partial \mu_i` [N], shape (k,).
    max_force
        :math:`\partial / \partial f_{c,\max,i}` [N/N], shape (k,), under the aggregation's limits (paper
        model); ``None`` with other limits.
    upper, lower
        :math:`\partial / \partial u_r`, :math:`\partial / \partial \ell_r` of the limit rows, shape (r,).
    normal_rows, tangent1_rows, tangent2_rows
        :math:`\partial / \partial N_{i,r}`, :math:`T^1_{i,r}`, :math:`T^2_{i,r}` of the limit matrices, shape
        (k, r) each (conic only; zero for the hull).
    """

    value: float
    position: FloatArray
    normal: FloatArray
    friction: FloatArray
    max_force: FloatArray | None
    upper: FloatArray
    lower: FloatArray
    normal_rows: FloatArray
    tangent1_rows: FloatArray
    tangent2_rows: FloatArray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (lists of floats)."""
        out: dict[str, Any] = {"value": self.value}
        for name in ("position", "normal", "friction", "max_force", "upper", "lower"):
            v = getattr(self, name)
            out[name] = None if v is None else np.asarray(v).tolist()
        return out


def force_prices(space: GraspWrenchSpace, y: FloatArray) -> FloatArray:
    r""":math:`h_i = y_{1:3} + (y_{4:6} / L) \times (p_i - c)`: the price of a force at each contact, shape (k, 3)."""
    r = np.array([c.position for c in space.contacts]) - np.asarray(space.reference)
    a_t = np.asarray(y[3:]) / space.torque_length
    prices: FloatArray = np.asarray(y[:3])[None, :] + np.cross(a_t[None, :], r)
    return prices


def tangent_derivatives(contact: Contact) -> tuple[FloatArray, FloatArray]:
    r"""Jacobians :math:`\partial t_1 / \partial n` and :math:`\partial t_2 / \partial n` (3, 3) of the contact frame.

    With :math:`a` the reference axis (the contact's tangent, or the coordinate axis least aligned with
    :math:`n`, piecewise constant), :math:`u = a - (a \cdot n) n`, :math:`t_1 = u / \|u\|`, :math:`t_2 = n \times
    t_1`:

    .. math:: \frac{\partial t_1}{\partial n} = \frac{I - t_1 t_1^T}{\|u\|}\bigl(-n a^T - (a \cdot n) I\bigr),
        \qquad \frac{\partial t_2}{\partial n} = -[t_1]_\times + [n]_\times \frac{\partial t_1}{\partial n}.
    """
    n = np.asarray(contact.normal)
    if contact.tangent is None:
        a = np.zeros(3)
        a[int(np.argmin(np.abs(n)))] = 1.0
    else:
        a = np.asarray(contact.tangent)
    u = a - float(a @ n) * n
    t1 = u / np.linalg.norm(u)
    dt1 = (np.eye(3) - np.outer(t1, t1)) / np.linalg.norm(u) @ (-np.outer(n, a) - float(a @ n) * np.eye(3))
    dt2 = -_skew(t1) + _skew(n) @ dt1
    return dt1, dt2


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def contact_gradient(space: GraspWrenchSpace, solution: FacetSolution) -> ContactGradient:
    """The gradient of one facet's scale :math:`s_f` from its solution (see the module docstring).

    Raises
    ------
    NoWeakestFacet
        The facet's scale is unbounded (the cap was reached): it has no gradient.
    """
    if not np.isfinite(solution.scale):
        raise NoWeakestFacet(f"facet {solution.facet} resists any push (scale at the cap): no gradient")
    y = np.asarray(solution.wrench_dual)
    a_t = y[3:] / space.torque_length
    h = force_prices(space, y)
    F, comp = np.asarray(solution.forces), np.asarray(solution.components)
    position = np.cross(F, a_t[None, :])
    normal = np.zeros_like(F)
    for i, c in enumerate(space.contacts):
        dt1, dt2 = tangent_derivatives(c)
        g = comp[i, 0] * h[i] + comp[i, 1] * (dt1.T @ h[i]) + comp[i, 2] * (dt2.T @ h[i])
        n = np.asarray(c.normal)
        normal[i] = g - float(g @ n) * n
    eta = solution.limit_dual
    rows = (-np.outer(comp[:, j], eta) for j in range(3)) if solution.method == "conic" else (None,) * 3
    k, r = len(space.contacts), len(eta)
    nr, t1r, t2r = (np.zeros((k, r)) if m is None else m for m in rows)
    return ContactGradient(
        value=float(solution.scale),
        position=frozen(position),
        normal=frozen(normal),
        friction=frozen(np.asarray(solution.friction)),
        max_force=None if solution.max_force is None else frozen(np.asarray(solution.max_force)),
        upper=frozen(np.asarray(solution.upper)),
        lower=frozen(np.asarray(solution.lower)),
        normal_rows=frozen(nr),
        tangent1_rows=frozen(t1r),
        tangent2_rows=frozen(t2r),
    )


def quality_gradient(
    obj: Any, quality: QualityResult, limits: ForceLimits | None = None, *, method: str | None = None
) -> ContactGradient:
    r"""The gradient of Q (the weakest facet's :math:`s_f`) of a :func:`~egws.quality.grasp_quality` result.

    Parameters
    ----------
    obj
        The object the quality was computed on (an :class:`~egws.mesh.ObjectModel`).
    quality
        The result (it carries its :attr:`~egws.quality.QualityResult.space`).
    limits
        The limits passed to ``grasp_quality`` (``None``: the aggregation's).
    method
        ``"conic"`` (exact cones, any limits) or ``"hull"`` (the l1 pyramid hull's active facet); default the
        result's own set: ``"conic"`` for a conic result, ``"hull"`` for a hull or LP one (both shoot at the
        pyramid set).

    Raises
    ------
    NoWeakestFacet
        Q = 0 (not force closure) or Q is unbounded.
    """
    if quality.weakest_facet is None or quality.space is None:
        raise NoWeakestFacet(f"Q = 0 has no gradient: {quality.reason or 'no weakest facet'}")
    chosen = method or ("hull" if quality.method in PYRAMID_METHODS else "conic")
    if chosen == "hull":
        solution = solve_hull_facet(obj, quality.space, quality.weakest_facet)
    else:
        (solution,) = solve_facets(obj, quality.space, [quality.weakest_facet], limits)
    return contact_gradient(quality.space, solution)


def soft_min(scales: FloatArray, temperature: float) -> tuple[float, FloatArray]:
    r""":math:`S_T = -T \log \sum_f e^{-s_f/T}` [N] and its weights :math:`e^{-s_f/T} / \sum_g e^{-s_g/T}`.

    ``inf`` and ``nan`` scales (unbounded or not evaluated facets) get weight zero.
    """
    s = np.asarray(scales, dtype=float)
    if not temperature > 0.0:
        raise NoWeakestFacet(f"temperature must be > 0 [N], got {temperature!r}")
    ok = np.isfinite(s)
    if not ok.any():
        raise NoWeakestFacet("no finite facet force: the soft-min is unbounded")
    shift = float(s[ok].min())
    e = np.where(ok, np.exp(-(np.where(ok, s, shift) - shift) / temperature), 0.0)
    total = float(e.sum())
    return shift - temperature * float(np.log(total)), e / total


def soft_min_gradient(
    obj: Any,
    space: GraspWrenchSpace,
    temperature: float,
    limits: ForceLimits | None = None,
    facets: Sequence[int] | None = None,
) -> ContactGradient:
    r"""The gradient of the soft-min :math:`S_T` of every facet's exact-cone scale (needs every facet solved).

    Parameters
    ----------
    obj, space, limits
        As in :func:`quality_gradient` (``space`` = ``QualityResult.space``).
    temperature
        :math:`T` [N]: small values approach Q (and its kinks), large ones average over facets.
    facets
        The facets to include (default every facet with a task wrench).
    """
    rows = np.flatnonzero(np.asarray(obj.valid)) if facets is None else np.asarray(facets, dtype=int)
    solutions = solve_facets(obj, space, rows, limits)
    scales = np.array([sol.scale for sol in solutions])
    value, weights = soft_min(scales, temperature)
    parts = [(w, contact_gradient(space, sol)) for w, sol in zip(weights, solutions, strict=True) if w > 0.0]
    names = ("position", "normal", "friction", "upper", "lower", "normal_rows", "tangent1_rows", "tangent2_rows")
    summed = {name: frozen(sum(w * np.asarray(getattr(g, name)) for w, g in parts)) for name in names}
    fmax = None if parts[0][1].max_force is None else frozen(sum(w * np.asarray(g.max_force) for w, g in parts))
    return ContactGradient(value=value, max_force=fmax, **summed)
