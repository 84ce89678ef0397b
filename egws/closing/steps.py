r"""The step of a closing finger: conservative advancement far from the object, a first-order step near it.

:func:`advancement` gives the safe step :math:`\Delta t_{\mathrm{CA}}` of
:func:`egws.closing.simulation.close_fingers` (the convex hull's bound where that bound alone proves more than the
nominal step, the exact distance elsewhere); below the nominal step, :func:`nearest` names the nearest geometry
and :func:`first_order_step` aims it at half the tolerance. Both read and update the finger's distances in place:
exact ones, the hull's bounds and lower bounds, with the same values as querying every geometry.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .plan import FingerPlan

if TYPE_CHECKING:
    from .simulation import ClosingRun

__all__ = ["AIM_FRACTION", "advancement", "first_order_step", "nearest"]

#: The first-order step aims the nearest geometry at this fraction of the tolerance, half the target gap
#: (:data:`~egws.closing.engagement.TARGET_FRACTION`), so that it lands past the target and brackets it.
AIM_FRACTION = 0.25


def advancement(
    run: ClosingRun,
    f: FingerPlan,
    moving: np.ndarray,
    rate: np.ndarray,
    nominal: float,
    theta: np.ndarray,
    q: np.ndarray,
    d: np.ndarray,
    exact: np.ndarray,
    hulled: np.ndarray,
) -> tuple[float, int]:
    r"""The conservative-advancement step :math:`\Delta t_{\mathrm{CA}} = \min_g \rho_g` [rad] at ``theta``.

    With the convex hull's bound :math:`b_g \le d_g` (:meth:`~egws.closing.collision.HandCollision.hull_bounds`)
    and :math:`a_g = (b_g - \tau / 2) / v_g`,

    .. math::

        \rho_g = a_g \ \text{if}\ a_g \ge \Delta t_{\mathrm{nom}}, \qquad
        \rho_g = \frac{d_g - \tau / 2}{v_g} \ \text{otherwise},

    never above the exact ratio, so the step cannot reach the object; far from the object the bound decides and
    no BVH query is needed. ``d`` holds, for the geometries ``moving``, exact distances where ``exact`` says so,
    the hull's bound where ``hulled`` says so, and lower bounds elsewhere; the hull's bounds and the exact
    distances this needs are written into ``d`` and ``exact`` (a bound only where it is the better one). Exact
    distances are queried in the order of their lower bounds, only while one can still be the minimum: the
    value returned is the same as with every distance known. Once a ratio is below ``nominal``
    (:math:`\Delta t_{\mathrm{nom}}`), near the object, the least exact ratio is returned with the position in
    ``moving`` of its geometry (:func:`nearest`), the one :func:`first_order_step` aims; the position is -1
    otherwise.
    """
    half = 0.5 * run.tolerance
    rows, rates = moving.tolist(), rate.tolist()  # a few geometries: plain floats cost less than array calls
    ds, known = d[moving].tolist(), exact[moving].tolist()
    if not rows:  # the free joints move no geometry: nothing can touch before their limits
        return np.inf, -1
    least = min([(ds[i] - half) / rates[i] for i in range(len(rows)) if known[i]], default=np.inf)
    q[f.q_index] = theta
    if least < nominal:  # near the object: its hull ratio is lower still, rho_g is the exact ratio
        return nearest(run, f, moving, rate, q, d, exact)
    hull = _hull_ratios(run, f, moving, rate, q, d, exact, hulled)
    least = min([a for a in hull if a >= nominal], default=np.inf)
    ds = d[moving].tolist()
    # lower bounds of the other rho_g
    bound = [np.inf if a >= nominal else max(a, (ds[i] - half) / rates[i]) for i, a in enumerate(hull)]
    while True:
        i = min(range(len(rows)), key=bound.__getitem__)
        if bound[i] >= least:
            return least, -1
        g = rows[i]
        if not exact[g]:
            d[g], exact[g] = run.collision.distance(int(f.geoms[g]), q, run.place), True
        ratio = (float(d[g]) - half) / rates[i]
        if ratio < nominal:
            return nearest(run, f, moving, rate, q, d, exact)
        least = min(least, ratio)
        bound[i] = np.inf


def _hull_ratios(
    run: ClosingRun,
    f: FingerPlan,
    moving: np.ndarray,
    rate: np.ndarray,
    q: np.ndarray,
    d: np.ndarray,
    exact: np.ndarray,
    hulled: np.ndarray,
) -> list[float]:
    r"""The hull's ratios :math:`a_g = (b_g - \tau / 2) / v_g` of the geometries ``moving`` at ``q``, a list.

    See :func:`advancement`; ``d`` holds the bound :math:`b_g` where ``hulled`` says so, and a bound above the
    lower bound in ``d`` (where not ``exact``) is written there.
    """
    half = 0.5 * run.tolerance
    hull = []
    for g, v in zip(moving.tolist(), rate.tolist(), strict=True):
        b = float(d[g])  # the hull's bound where hulled says so
        if not hulled[g]:
            b = run.collision.hull_bound(int(f.geoms[g]), q, run.place)
            if not exact[g] and b > d[g]:
                d[g] = b
        hull.append((b - half) / v)
    return hull


def nearest(
    run: ClosingRun,
    f: FingerPlan,
    moving: np.ndarray,
    rate: np.ndarray,
    q: np.ndarray,
    d: np.ndarray,
    exact: np.ndarray,
) -> tuple[float, int]:
    r"""The least exact ratio :math:`(d_g - \tau / 2) / v_g` of the geometries ``moving`` at ``q``, and its position.

    Of equal ratios the first in ``moving`` is taken. Distances are queried in the order of their lower bounds
    (``d`` where not ``exact``), only while one can still be the least, and written into ``d`` and ``exact``: the
    same ratio and position as with every distance known.
    """
    half = 0.5 * run.tolerance
    rows, rates = moving.tolist(), rate.tolist()
    ratios = [(float(d[g]) - half) / rates[i] for i, g in enumerate(rows)]
    while True:
        i = min(range(len(rows)), key=ratios.__getitem__)
        g = rows[i]
        if exact[g]:
            return ratios[i], i
        d[g], exact[g] = run.collision.distance(int(f.geoms[g]), q, run.place), True
        ratios[i] = (float(d[g]) - half) / rates[i]


def first_order_step(run: ClosingRun, f: FingerPlan, g: int, r: np.ndarray, nominal: float, q: np.ndarray) -> float:
    r"""The step [rad] that brings the nearest geometry ``g`` to ``run.aim`` to first order, at most ``nominal``.

    With coal's witness at ``q`` (distance :math:`d_g`, the geometry's nearest point :math:`p` and the unit normal
    :math:`n` toward it from the object) and the point's velocity :math:`J_p r` for the closing rates ``r`` (n,),
    the distance changes at :math:`\dot d = n \cdot J_p r` per unit of the motion, and the step is
    :math:`(d_g - a) / (-\dot d)`, :math:`a` = ``run.aim``; ``nominal`` when the geometry does not approach. With
    ``run.exact_stop`` the aim is :math:`\tau / 4`, below the target gap :math:`\tau / 2`: the step nearly always
    brackets it, and the root-find of the closing then stops the link there
    (:func:`egws.closing.simulation.close_fingers`); otherwise :math:`\tau / 2`, in the middle of the band.
    """
    k = int(f.geoms[g])
    dist, point, normal = run.collision.witness(k, q, run.place)
    rates = np.where(f.moves[g], r, 0.0)  # the closing joints that move the geometry
    approach = float(normal @ run.collision.point_velocity(k, q, point, f.columns, rates))
    if approach >= 0.0:
        return nominal
    return min(nominal, (dist - run.aim) / -approach)
