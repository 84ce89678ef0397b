r"""Certified clearances of the hand's own geometry pairs over every configuration a preshape's closing can reach.

A closing moves each closing joint :math:`j` of the preshape monotonically from its start value toward its limit
(:mod:`egws.closing.simulation`), so every configuration it reaches lies in the box
:math:`B = \prod_j [\min(q_{0,j}, t_j), \max(q_{0,j}, t_j)]`, all other joints at :math:`q_0`. On :math:`B` the
distance of a pair :math:`(g, h)` is Lipschitz: a change :math:`\Delta\theta` moves no point of :math:`g` or
:math:`h` by more than :math:`\sum_j (L_{gj} + L_{hj}) |\Delta\theta_j|` (the levers of
:mod:`egws.closing.plan`), so on a cell of centre :math:`c` and half-widths :math:`w`

.. math::

    d(\theta) \ \ge\ d(c) - \sum_j (L_{gj} + L_{hj})\, w_j .

A best-first branch and bound over :math:`B` (:func:`pair_floor`) raises that bound by halving the cell of the
lowest bound along its widest lever-weighted side. Its result, the *floor* of the pair, is the least bound of the
open cells: a certified lower bound [m] of the pair's distance anywhere in :math:`B`. A pair whose floor exceeds a
closing's contact tolerance can never stop it, so the closing does not sweep it: fewer queries, and the same
closing wherever no finger meets the hand (one that does stops within the tolerance of the same state, the sweep's
advancement visiting other states on the way).
"""

from __future__ import annotations

import heapq

import numpy as np

from .collision import HandCollision

__all__ = ["FLOOR_GOAL", "FLOOR_BUDGET", "pair_floor"]

#: Clearance [m] at which the branch and bound stops refining a pair: a floor this high exceeds any sensible
#: contact tolerance (the default is 1e-4 m).
FLOOR_GOAL = 1e-3

#: Largest number of distance queries spent on one pair; a pair that needs more keeps the bound reached.
FLOOR_BUDGET = 64


def pair_floor(
    collision: HandCollision,
    pair: tuple[int, int],
    q0: np.ndarray,
    index: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    lever: np.ndarray,
    goal: float = FLOOR_GOAL,
    budget: int = FLOOR_BUDGET,
) -> float:
    r"""A certified lower bound [m] of the pair's distance over the box ``lower <= q[index] <= upper``.

    Parameters
    ----------
    collision
        The hand's collision geometries.
    pair
        Geometry indices :math:`(g, h)`.
    q0
        Configuration of every other joint, shape (nq,).
    index
        Indices in ``q`` of the joints that vary, shape (n,).
    lower, upper
        The box [rad] (or [m] for prismatic joints), shape (n,) each.
    lever
        :math:`L_{gj} + L_{hj}` [m/rad], shape (n,): bound on the change of the pair's distance per unit change
        of joint :math:`j`.
    goal
        Stop once every open cell's bound is at least this [m].
    budget
        Largest number of distance queries.

    Returns
    -------
    float
        The floor: at least ``goal`` when certified, ``-inf`` when a queried configuration intersects (the
        pair can meet), else the least bound reached within the budget.
    """
    pairs = np.array([pair], dtype=int)
    q = np.array(q0, dtype=float)

    def bound(centre: np.ndarray, half: np.ndarray) -> tuple[float, float]:
        q[index] = centre
        d = float(collision.pair_distances(pairs, q)[0])
        return d - float(lever @ half), d

    centre, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    low, d = bound(centre, half)
    if d <= 0.0:
        return -np.inf
    heap = [(low, 0, centre, half)]
    count = 1
    while True:
        low, _, centre, half = heap[0]
        if low >= goal or count >= budget:
            return low
        heapq.heappop(heap)
        axis = int(np.argmax(lever * half))
        half = half.copy()
        half[axis] *= 0.5
        for sign in (-1.0, 1.0):
            child = centre.copy()
            child[axis] += sign * half[axis]
            low, d = bound(child, half)
            count += 1
            heapq.heappush(heap, (low, count, child, half))
            if d <= 0.0:
                return -np.inf
