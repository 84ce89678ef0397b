r"""Exact Q with few exact-cone solves: inner bounds on every facet, exact solves only where the minimum can be.

Let :math:`K` be the exact-cone wrench set and :math:`s_f = \max\{s : s\, d_f \in K\}` with :math:`d_f = -w_f`.
Any points :math:`x_j \in K` give the inner set :math:`P = \mathrm{conv}\{x_j\} \subseteq K`, hence the lower bound

.. math:: \underline{s}_f = \max\{s : s\, d_f \in P\} \le s_f

for every facet in one matrix product, and any solved facet gives the upper bound :math:`U = \min_{\text{solved}}
s_g \ge Q`. A facet with :math:`\underline{s}_f > U` cannot be the weakest, so only the facets with
:math:`\underline{s}_f \le U (1 + \epsilon)` are solved exactly, the most promising first, and every solve adds its
boundary point :math:`s_f d_f` to :math:`P`. The search ends when no unsolved facet can still be the minimum, so
:math:`Q`, the weakest facet and every facet tied with it (relative :math:`\epsilon`) are those of the full solve.

The first points are the twelve axis rays :math:`\pm a\, e_i`; their hull is a cross-polytope whose ray scale has
the closed form :math:`1 / \sum_i \max(d_i / a^+_i, -d_i / a^-_i)`, so the first round needs no hull. When every
axis scale is positive, :math:`K` contains a neighbourhood of the origin: that certifies force closure.

Every round drops the facets whose bound already exceeds :math:`U (1 + \epsilon)` *before* the hull bounds are
computed, so the hull's matrix product runs over the facets that can still be the minimum only (on a 200k-facet
scan, after the first round, typically a few per cent of them): the bounds that decide anything, hence the facets
solved and the result, are those of bounding every facet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arrays import FloatArray, frozen
from ..caching import IdentityCache
from ..polytope import DegenerateHull, compute_polytope
from ..tolerances import TOL
from .socp import RayTemplate, solve_scales

#: Rays solved in the first round (chosen by the cross-polytope bound), and in each later round. Small rounds pay:
#: the weakest facet is usually among the first few by bound, and the hull of a few more boundary points prunes
#: most of the others (the cup's reproduce grasp: 40 exact rays in 29 ms, against 66 in 41 ms with rounds of 24).
FIRST_ROUND = 8
ROUND = 8

#: When at most this many facets can still be the weakest, they are solved together and the search ends.
DIRECT = 32

#: An axis scale below this fraction of the cap does not certify force closure.
AXIS_FLOOR = 1e-9

#: How many read-only arrays keep what is derived from them (:func:`facet_rays`, the rays' lengths and magnitudes).
CACHE_SIZE = 8


@dataclass(frozen=True)
class Screening:
    r"""Outcome of :func:`screen_weakest`.

    Attributes
    ----------
    scales
        Exact :math:`s_f` [N] of the facets solved, ``nan`` for the others, shape (F,).
    solved
        Exact rays solved (the twelve axis rays included).
    rounds
        Rounds of the search.
    certified
        Whether the axis rays certified force closure (all twelve scales positive).
    axis_scales
        Scales [N] of the twelve axis rays :math:`+e_1 \dots +e_6, -e_1 \dots -e_6` (capped), shape (12,).
    axis_length
        Length :math:`a` of those rays (:func:`axis_rays`).
    """

    scales: FloatArray
    solved: int
    rounds: int
    certified: bool
    axis_scales: FloatArray
    axis_length: float


#: What :func:`facet_rays`, :func:`axis_rays` and :func:`cross_polytope_scales` derive from read-only rays: a plan
#: shoots the same rays (cached on the object) at every candidate, and deriving their negation, magnitudes and median
#: length again costs milliseconds a candidate on a 200k-facet mesh.
_DERIVED = IdentityCache(CACHE_SIZE)


def facet_rays(wrenches: FloatArray) -> FloatArray:
    r"""The rays :math:`d_f = -w_f`, shape (F, 6), read-only; the same array again for the same read-only wrenches."""
    W = np.asarray(wrenches, dtype=float)
    return _DERIVED.get(W, "negated", lambda: frozen(-W))


def axis_rays(directions: FloatArray) -> FloatArray:
    r"""The twelve rays :math:`\pm a e_i`, shape (12, 6), with :math:`a` the median length of ``directions``."""
    D = np.asarray(directions, dtype=float)
    length = _DERIVED.get(D, "median length", lambda: median_length(D)) if len(D) else 1.0
    return np.vstack([np.eye(6), -np.eye(6)]) * (length if length > 0.0 else 1.0)


def median_length(directions: FloatArray) -> float:
    """The median of the rows' lengths (shape (F, 6), F > 0), from a partial partition of the squared lengths."""
    squared = np.einsum("ij,ij->i", directions, directions)
    half = len(squared) // 2
    middle = [half] if len(squared) % 2 else [half - 1, half]
    return float(np.sqrt(np.partition(squared, middle)[middle]).mean())


def cross_polytope_scales(directions: FloatArray, plus: FloatArray, minus: FloatArray) -> FloatArray:
    r"""Ray scales in :math:`\mathrm{conv}\{a^+_i e_i, -a^-_i e_i\}`: :math:`1 / \sum_i \max(d_i/a^+_i, -d_i/a^-_i)`.

    The gauge is evaluated as two matrix-vector products,
    :math:`\max(x/a^+, -x/a^-) = x\,(1/a^+ - 1/a^-)/2 + |x|\,(1/a^+ + 1/a^-)/2`.

    Parameters
    ----------
    directions
        Rays, shape (F, 6).
    plus, minus
        Extents :math:`a^\pm_i > 0` of the set along :math:`\pm e_i`, shape (6,) each (``inf`` allowed).
    """
    D = np.asarray(directions, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        up, down = 1.0 / np.asarray(plus, dtype=float), 1.0 / np.asarray(minus, dtype=float)
        gauge = D @ (0.5 * (up - down)) + _DERIVED.get(D, "magnitudes", lambda: np.abs(D)) @ (0.5 * (up + down))
        return np.where(gauge > 0.0, 1.0 / gauge, np.inf)


def smallest(values: FloatArray, take: int) -> np.ndarray:
    """Positions of the ``take`` smallest ``values``, ties by position: a stable argsort's first ``take``, shape (k,).

    A partial partition finds the ``take``-th value, so only the values up to it are sorted.
    """
    if take >= len(values):
        return np.argsort(values, kind="stable")
    kth = values[np.argpartition(values, take - 1)[:take]].max()
    upto = np.flatnonzero(values <= kth)
    return upto[np.argsort(values[upto], kind="stable")[:take]]


def unit_axis_scales(screening: Screening, cap: float) -> FloatArray | None:
    r"""The scales [N] of the twelve unit axis rays :math:`\pm e_i` from a certified screening's axis rays, or None.

    The screening solved the rays :math:`\pm a e_i` (:func:`axis_rays`); the unit ray's scale is :math:`a s_i`,
    ``inf`` where it reaches the cap :math:`\bar s` (as :func:`~egws.backends.socp.solve_rays` reports it). None
    when the screening did not certify closure or an axis ray was cut at the cap (its unit scale is then unknown).
    """
    axis = np.asarray(screening.axis_scales, dtype=float)
    if not screening.certified or bool(np.any(axis >= cap)):
        return None
    unit: FloatArray = axis * screening.axis_length
    unit[unit >= cap * (1.0 - TOL.cap)] = np.inf
    return unit


def screen_weakest(
    template: RayTemplate, directions: FloatArray, *, tie: float = TOL.tie, floor: float = AXIS_FLOOR
) -> Screening:
    """Exact scales of every facet that can be the weakest (see the module docstring).

    Parameters
    ----------
    template
        The ray-block template of the grasp (:func:`~egws.backends.socp.ray_template`).
    directions
        The rays :math:`d_f = -w_f`, shape (F, 6).
    tie
        Relative tolerance within which facets tie with the weakest one; all of them are solved exactly.
    floor
        Axis scales at or below this fraction of the cap do not certify force closure (0 when the caller has
        established closure and only the bounds are wanted).

    Returns
    -------
    Screening
        ``scales`` hold ``nan`` for facets proven stronger than the weakest (and for every facet when the axis
        rays do not certify force closure: then nothing is solved beyond them).

    Raises
    ------
    SolverFailed
        Clarabel did not solve a batch.
    """
    D = np.asarray(directions, dtype=float)
    scales = np.full(len(D), np.nan)
    axes = axis_rays(D)
    length = float(np.linalg.norm(axes[0]))
    axis = np.minimum(solve_scales(template, axes), template.cap)
    if len(D) == 0 or float(axis.min()) <= floor * template.cap or float(axis.min()) <= 0.0:
        return Screening(scales, 12, 0, False, axis, length)
    points = [axes * axis[:, None]]
    extent = axis * length
    lower = cross_polytope_scales(D, extent[:6], extent[6:])
    alive = np.arange(len(D))
    best, solved, rounds, take = np.inf, 12, 0, FIRST_ROUND
    while True:
        alive, lower = _open(alive, lower, scales, best * (1.0 + tie))
        if alive.size == 0:
            break
        rounds += 1
        final = alive.size <= DIRECT
        chosen = alive if final else alive[smallest(lower, take)]
        values = solve_scales(template, D[chosen])
        scales[chosen] = values
        solved += len(chosen)
        best = min(best, float(values.min()))
        if final:
            break
        points.append(D[chosen] * np.minimum(values, template.cap)[:, None])
        take = ROUND
        alive, lower = _open(alive, lower, scales, best * (1.0 + tie))  # the hull bounds only where they can tell
        if alive.size:
            lower = _hull_bounds(points, D[alive], lower)
    return Screening(scales, solved, rounds, True, axis, length)


def _open(alive: np.ndarray, lower: FloatArray, scales: FloatArray, bound: float) -> tuple[np.ndarray, FloatArray]:
    """The facets of ``alive`` not yet solved whose lower bound does not exceed ``bound`` [N], and their bounds."""
    keep = (lower <= bound) & np.isnan(scales[alive])
    return alive[keep], lower[keep]


def _hull_bounds(points: list[FloatArray], D: FloatArray, lower: FloatArray) -> FloatArray:
    """``lower`` raised to the ray scales of ``D`` (shape (n, 6)) in the hull of ``points`` (and the origin)."""
    try:
        return np.maximum(lower, compute_polytope(np.vstack(points)).scales(D))
    except DegenerateHull:
        return lower  # keep the previous bounds; every round still solves new facets, so the search ends
