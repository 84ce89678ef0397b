r"""Where a closing step that reached the object ends: a converged root-find of the target gap, or bisection.

A step of a closing finger (:mod:`egws.closing.simulation`) that brings a link to or past its refinement gap is
refined: with an engagement band (an exact stop) by :func:`_root`, the regula-falsi root of the gap's target
:math:`\tau / 2`, so that the final joint values are a function of the pose; without one by :func:`_bisect`,
halving the step until the closest link lies in :math:`(0, \tau]`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..tolerances import TOL
from .engagement import TARGET_FRACTION
from .plan import FingerPlan

if TYPE_CHECKING:
    from .simulation import ClosingRun

__all__ = ["finger_distances", "refine"]

#: Largest number of root-finding evaluations of one contact (regula falsi converges in a few; the bisections that
#: start it inside the object take at most about 50 to reach the bracket width :data:`_ROOT_SPAN`).
_MAX_ROOT_ITERATIONS = 80

_MAX_BISECTIONS = 60

#: Width of the step fraction under which the root's bracket is closed (a distance that jumps has no root).
_ROOT_SPAN = 1e-15


def refine(
    run: ClosingRun,
    f: FingerPlan,
    moving: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    d_hi: np.ndarray,
    d_lo: float,
    q: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The state a step ``lo -> hi`` that crossed ``run.refine_gap`` ends at: :func:`_root` or :func:`_bisect`."""
    if run.exact_stop:
        return _root(run, f, moving, lo, hi, d_hi, d_lo, q)
    return _bisect(run, f, moving, lo, hi, q)


def _target(run: ClosingRun) -> float:
    """The gap [m] at which a closing link stops: :data:`~egws.closing.engagement.TARGET_FRACTION` of the tolerance."""
    return TARGET_FRACTION * run.tolerance


def _root(
    run: ClosingRun,
    f: FingerPlan,
    moving: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    d_hi: np.ndarray,
    d_lo: float,
    q: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    r"""The state of the step ``lo -> hi`` where the closest moving geometry's gap reaches the target, converged.

    On the segment :math:`\theta(s) = \theta_{lo} + s (\theta_{hi} - \theta_{lo})`, :math:`\phi(s) = \min_g
    d_g(\theta(s)) - d^*` (:math:`d^*` = :func:`_target`) is positive at :math:`s = 0` (a lower bound ``d_lo`` of
    the gaps there is known) and not at :math:`s = 1` (``d_hi``, the gaps of ``moving`` at ``hi``). The root is
    bracketed and found by regula falsi with the Illinois modification (halving a stale end's value), with a
    bisection where the closer end is inside the object (a penetration depth is no gap to interpolate), until
    :math:`|\phi| \le` :attr:`~egws.tolerances.Tolerances.gap_root`: the final joint values are a continuous
    function of the pose, whatever steps led there. Returns the joint values, the distances of ``moving`` there,
    which are exact (those the hull keeps beyond the tolerance hold their bound, :meth:`ClosingRun.screened`) and
    the evaluations used. When the bracket closes without a root (a distance that jumps, which a continuous
    distance cannot do), the last clear state ``lo`` is returned; the caller then freezes the closest geometry.
    """
    target, every = _target(run), np.ones(len(moving), dtype=bool)
    a, fa, b, fb, side = 0.0, d_lo - target, 1.0, float(d_hi.min()) - target, 0
    deep = fb <= -target  # the end b is inside the object
    for used in range(1, _MAX_ROOT_ITERATIONS + 1):
        s = 0.5 * (a + b) if deep else (a * fb - b * fa) / (fb - fa)
        if not a < s < b:
            s = 0.5 * (a + b)
        mid = lo + s * (hi - lo)
        q[f.q_index] = mid
        if run.lazy:
            d_mid, exact = run.screened(f.geoms[moving], q, run.tolerance)
        else:
            d_mid, exact = run.distances(f.geoms[moving], q), every
        phi = float(np.min(d_mid)) - target
        if abs(phi) <= TOL.gap_root:
            return mid, d_mid, exact, used
        if phi > 0.0:
            a, fa = s, phi
            fb = 0.5 * fb if side > 0 else fb
            side = 1
        else:
            b, fb, deep = s, phi, phi <= -target
            fa = 0.5 * fa if side < 0 else fa
            side = -1
        if b - a <= _ROOT_SPAN:
            break
    at = lo + a * (hi - lo)
    return at, finger_distances(run, f, moving, at, q), every, _MAX_ROOT_ITERATIONS + 1


def _bisect(
    run: ClosingRun, f: FingerPlan, moving: np.ndarray, lo: np.ndarray, hi: np.ndarray, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Halve the step ``lo -> hi`` (clear at ``lo``, intersecting at ``hi``) until the closest link is in (0, tol].

    Returns the joint values, the distances of the moving geometries there, which of them are exact, and the
    evaluations used. With ``run.lazy`` a geometry the convex hull keeps beyond the tolerance holds that bound
    (:meth:`ClosingRun.screened`): the closest distance is then either exact or above the tolerance, with the
    same halvings as querying every geometry. When the distance jumps over the band (which a continuous
    distance cannot do), the last clear state ``lo`` is returned; the caller then freezes the closest geometry
    there as if it touched.
    """
    every = np.ones(len(moving), dtype=bool)
    for used in range(1, _MAX_BISECTIONS + 1):
        mid = 0.5 * (lo + hi)
        q[f.q_index] = mid
        if run.lazy:
            d_mid, exact = run.screened(f.geoms[moving], q, run.tolerance)
        else:
            d_mid, exact = run.distances(f.geoms[moving], q), every
        closest = float(np.min(d_mid))
        if 0.0 < closest <= run.tolerance:
            return mid, d_mid, exact, used
        if closest > run.tolerance:
            lo = mid
        else:
            hi = mid
    return lo, finger_distances(run, f, moving, lo, q), every, _MAX_BISECTIONS + 1


def finger_distances(
    run: ClosingRun, f: FingerPlan, moving: np.ndarray, values: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Set the finger's closing joints to ``values`` in ``q``; distances of its moving geometries."""
    q[f.q_index] = values
    return run.distances(f.geoms[moving], q)
