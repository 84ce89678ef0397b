r"""The hand sweep of a closing step: a closing finger's geometries against the rest of the hand.

Each step of :func:`egws.closing.simulation.close_fingers` is swept for the first state where a link of the
closing finger comes within the contact tolerance of another finger or of the palm (:class:`HandPairs`); the step
is cut there and the link's joints freeze (stop ``"hand"``). Distances are advanced conservatively from the same
speed bounds as the closing's (:mod:`egws.closing.plan`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .plan import FingerPlan

if TYPE_CHECKING:
    from .simulation import ClosingRun

__all__ = ["HandPairs"]


class HandPairs:
    r"""The pairs of a closing finger's geometries with the rest of the hand, and their distances [m].

    Each pair :math:`p = (g, h)` holds its distance :math:`d_p` at the finger's current state, exact or a lower
    bound: at the start its distance in the preshape (:attr:`~egws.closing.plan.FingerPlan.pair_start`) unless a
    finger closed before moved :math:`h` (then the bounding spheres' :math:`|c_g - c_h| - \rho_g - \rho_h`), then
    the last exact value less the motion since, :math:`d_p - \Delta t\, v_p` with
    :math:`v_p = \sum_{j \in F} |r_j| (L_{gj} + L_{hj})`; exact when within the tolerance. The same in the lazy and
    the reference closing: pairs are always evaluated lazily. A pair whose floor
    (:attr:`~egws.closing.plan.FingerPlan.pair_floor`, certified over every configuration of the preshape's
    closings) exceeds the tolerance can never cut a step and is not swept.
    """

    def __init__(self, run: ClosingRun, f: FingerPlan, q: np.ndarray, moved: np.ndarray) -> None:
        self.run, self.f = run, f
        swept = f.pair_floor <= run.tolerance if run.self_collision else np.zeros(len(f.pairs), dtype=bool)
        self.pairs, self.moves, self.lever = f.pairs[swept], f.pair_moves[swept], f.pair_lever[swept]
        self.d = f.pair_start[swept]
        self.exact = ~moved[self.pairs[:, 1]]
        stale = np.flatnonzero(~self.exact)
        self.d[stale] = run.collision.pair_bounds(self.pairs[stale], q)
        near = stale[self.d[stale] <= run.tolerance]
        self.d[near], self.exact[near] = run.collision.pair_distances(self.pairs[near], q), True

    def touching(self) -> np.ndarray:
        """Closing joints (n,) that move a pair known to lie within the tolerance."""
        return np.asarray(self.moves[self.exact & (self.d <= self.run.tolerance)].any(axis=0), dtype=bool)

    def sweep(self, theta: np.ndarray, new: np.ndarray, travel: np.ndarray, q: np.ndarray) -> tuple[float | None, int]:
        r"""Sweep the step ``theta -> new`` for the first state where a pair comes within the tolerance.

        ``travel`` (n,) bounds each closing joint's motion over the step, :math:`\Delta t |r_j|` [rad] (zero for
        a frozen joint). Along the step :math:`\theta + s (\theta' - \theta)`, :math:`s \in [0, 1]`, a pair's
        distance changes by at most :math:`r_p = \sum_j \Delta t |r_j| (L_{gj} + L_{hj})` per unit :math:`s`. A
        pair known at :math:`s` to be :math:`d_p(s)` away cannot come within :math:`\tau / 2` before
        :math:`s_p = s + (d_p(s) - \tau / 2) / r_p`: it is done once :math:`s_p \ge 1`; the others are all
        evaluated at the smallest :math:`s_p` (conservative advancement), until one lies within :math:`\tau`.
        Returns the :math:`s` where the step is cut (``None`` if no pair comes within :math:`\tau`) and the
        evaluations used; the closing joints in ``q`` are left at the last state evaluated. A sweep that runs out
        of evaluations (``run.max_steps``) with pairs still open is unresolved: the step is cut at the last state
        evaluated, which is known clear, never accepted whole (the closing then stops with ``"max_steps"``).
        """
        if len(self.pairs) == 0:
            return None, 0
        f, tol = self.f, self.run.tolerance
        rate = self.lever @ travel  # bound on the change of each pair's distance per unit s [m]
        start = self.d
        self.d = start - rate  # bounds at the end of the step
        still = rate == 0.0
        if float(self.d.min()) > tol or np.all((self.d > tol) | still):
            self.exact &= still
            return None, 0
        known = self.exact & ~still
        self.exact &= still
        open_ = np.flatnonzero((self.d <= tol) & ~still)  # pairs that may come within tol
        s, used, d = 0.0, 0, start[open_]
        unknown = open_[~known[open_]]
        if len(unknown):
            q[f.q_index] = theta
            d[~known[open_]] = self.run.collision.pair_distances(self.pairs[unknown], q)
            used += 1
        while len(open_):
            if np.any(d <= tol):
                return self._cut(start, rate, s, open_, d), used
            reach = s + (d - 0.5 * tol) / rate[open_]
            self.d[open_] = d - (1.0 - s) * rate[open_]
            keep = reach < 1.0
            open_, d, reach = open_[keep], d[keep], reach[keep]
            if not len(open_):
                break
            if used >= self.run.max_steps:  # unresolved: cut at s, the last state evaluated (clear), not at 1
                return self._cut(start, rate, s, open_, d), used
            s = float(np.min(reach))
            q[f.q_index] = theta + s * (new - theta)
            d = self.run.collision.pair_distances(self.pairs[open_], q)
            used += 1
        return None, used

    def _cut(self, start: np.ndarray, rate: np.ndarray, s: float, open_: np.ndarray, d: np.ndarray) -> float:
        """End the step at ``s``: every pair's bound there, exact for the pairs ``open_`` evaluated there (``d``)."""
        self.d = start - s * rate
        self.d[open_], self.exact[open_] = d, True
        return s
