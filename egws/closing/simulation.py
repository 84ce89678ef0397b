r"""The closing simulation: fingers stepped and bisected onto the object, the contacts found, the approach slide.

One step of a finger with free closing joints :math:`F` (rates :math:`r_j`) advances its motor angle by

.. math::

    \Delta t = \min\bigl(\Delta t_{\lim},\ \max(\Delta t_{\mathrm{CA}},\ \Delta t_{\mathrm{near}})\bigr),
    \qquad \Delta t_{\mathrm{CA}} = \min_g \frac{\beta_g - \tau / 2}{\sum_{j \in F} |r_j| L_{gj}},

a conservative-advancement step that cannot reach the object, and near it (where
:math:`\Delta t_{\mathrm{CA}}` is below the nominal step :math:`h / \max_{j \in F} |r_j|`) the step
:math:`\Delta t_{\mathrm{near}}` that brings the nearest geometry to :math:`\tau / 2` to first order, at most
the nominal step (:mod:`egws.closing.steps`; see :meth:`egws.closing.ClosingScene.close`). :math:`\beta_g` is
the bound of geometry :math:`g`'s distance :math:`d_g` from the object's convex hull where that bound alone
allows more than the nominal step, and :math:`d_g` itself otherwise: far from the object no BVH query is needed.
A step that lands inside the object is bisected. Each step is then swept for collisions with the rest of the
hand (:class:`~egws.closing.sweep.HandPairs`): the step is cut where a link first comes within the tolerance of
another finger or of the palm, and left as it is otherwise, so that a closing that meets no part of the hand is
the same as without the sweep, bit for bit. The approach slide is :mod:`egws.closing.approach`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ..tolerances import TOL
from . import steps
from .collision import HandCollision
from .engagement import TARGET_FRACTION
from .plan import ClosingPlan, FingerPlan
from .roots import finger_distances, refine
from .steps import AIM_FRACTION
from .sweep import HandPairs

__all__ = ["ClosingRun", "check_start", "close_fingers"]


@dataclass(frozen=True)
class ClosingRun:
    r"""The fixed inputs of one closing: the collision queries, where the hand is, and the stepping settings.

    Attributes
    ----------
    collision
        The hand's geometry against the object.
    T_OB
        Pose of the hand's root frame in the object frame, shape (4, 4).
    place
        The object's placement in the hand's root frame, :math:`T_{BO} = T_{OB}^{-1}`.
    step
        Nominal step :math:`h` [rad] of the fastest free joint near the object.
    tolerance
        Contact tolerance :math:`\tau` [m].
    max_steps
        Largest number of distance evaluations per finger.
    lazy
        Evaluate only the distances that can change a decision (:func:`_close_finger`); ``False`` evaluates every
        moving geometry at every step, the reference the lazy closing is tested against (same result).
    self_collision
        Also stop a finger at the other fingers and the palm (the pairs of :func:`~egws.closing.plan.hand_pairs`,
        swept by :class:`_HandPairs` in both modes).
    exact_stop
        Stop each link where its gap reaches the target :math:`\tau / 2` exactly (a converged root-find,
        :func:`egws.closing.roots.refine`: the final joint values are a function of the pose), as the engaged
        contacts of the physical model need; ``False`` (the paper model's closing) accepts any state with the gap
        in :math:`(0, \tau]` and bisects a step that lands inside the object.
    """

    collision: HandCollision
    T_OB: FloatArray
    place: pin.SE3
    step: float
    tolerance: float
    max_steps: int
    lazy: bool = True
    self_collision: bool = True
    exact_stop: bool = False

    @classmethod
    def at(
        cls,
        collision: HandCollision,
        T_OB: FloatArray,
        step: float,
        tolerance: float,
        max_steps: int,
        lazy: bool = True,
        self_collision: bool = True,
        exact_stop: bool = False,
    ) -> ClosingRun:
        """The run of a hand placed at ``T_OB`` (4, 4) in the object frame."""
        place = pin.SE3(np.asarray(T_OB, dtype=float)).inverse()
        return cls(collision, T_OB, place, step, tolerance, max_steps, lazy, self_collision, exact_stop)

    @property
    def stop_gap(self) -> float:
        """Gap [m] at or below which a link stops its joints: the target (to the root-find's accuracy) or tolerance."""
        return TARGET_FRACTION * self.tolerance + TOL.gap_root if self.exact_stop else self.tolerance

    @property
    def refine_gap(self) -> float:
        """Gap [m] at or below which a step is refined: the target (root-find) or 0 (inside the object: bisection)."""
        return TARGET_FRACTION * self.tolerance if self.exact_stop else 0.0

    @property
    def aim(self) -> float:
        """Gap [m] the first-order step aims the nearest geometry at: past the target, or half the tolerance."""
        return (AIM_FRACTION if self.exact_stop else 0.5) * self.tolerance

    def distances(self, geoms: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Distances [m] of geometries ``geoms`` (G,) to the object at ``q``, shape (G,)."""
        return self.collision.distances(geoms, q, self.place)

    def screened(self, geoms: np.ndarray, q: np.ndarray, above: float) -> tuple[np.ndarray, np.ndarray]:
        """Distances [m] (G,) of geometries ``geoms`` (G,) at ``q`` where they may be ``<= above``, and which.

        A geometry whose bound to the object's convex hull (:meth:`HandCollision.hull_bounds`) exceeds ``above``
        keeps that bound, and is not queried.
        """
        return self.collision.screened_distances(geoms, q, self.place, above)


def check_start(run: ClosingRun, q: np.ndarray, cleared: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K,) of every collision geometry at the start and which are exact; InvalidInput if one intersects.

    A geometry intersects when its distance is below ``-tolerance``, or when it lies entirely inside the object:
    its bounding-sphere centre inside the object's bounding box and of winding number above 1/2. With
    ``run.lazy`` a geometry whose bounding sphere keeps it farther than the tolerance from the object's bounding
    box (:meth:`~egws.closing.collision.HandCollision.box_bounds`) is not queried: it keeps that lower bound,
    which can neither touch nor intersect, and is marked inexact; otherwise every distance is exact.

    ``cleared`` (K,) holds lower bounds of the distances at this start found by :func:`slide_to_clearance`,
    which slid the hand here from beyond the object without any geometry reaching its surface: none can be
    inside it, and only those whose bound is within the tolerance are queried (``run.lazy`` only).
    """
    collision, T_OB, tol = run.collision, run.T_OB, run.tolerance
    centres = collision.centres(q) @ T_OB[:3, :3].T + T_OB[:3, 3]
    if not run.lazy:
        d = np.full(collision.count, -np.inf)
    elif cleared is None:
        d = collision.box_bounds(centres)
    else:
        d = np.maximum(collision.box_bounds(centres), cleared)
    exact = d <= tol
    d[exact] = run.distances(collision.every[exact], q)
    deep = [(collision.link[k], float(d[k])) for k in collision.every if d[k] < -tol]
    where = f"deeper than the tolerance {tol:g} m"
    if not deep:
        if cleared is not None and run.lazy:
            return d, exact
        deep = [(collision.link[int(k)], float(d[int(k)])) for k in np.flatnonzero(collision.target.inside(centres))]
        if not deep:
            return d, exact
        where = "inside the object"
    links = ", ".join(f"{link} (distance {dist:.4g} m)" for link, dist in deep)
    raise InvalidInput(
        f"the hand intersects the object at the start pose: {links} {where}; move the palm back along the "
        "approach (ClosingScene.approach_pose finds a clear pose)"
    )


def close_fingers(
    run: ClosingRun, plan: ClosingPlan, q: np.ndarray, dist: np.ndarray, exact: np.ndarray
) -> tuple[dict[str, str], int]:
    """Close every finger of the plan in turn, in place in ``q``, ``dist`` and ``exact``; why each stopped, evaluations.

    ``dist`` (K,) holds every geometry's distance, exact where ``exact`` (K,) says so and a lower bound above the
    tolerance elsewhere (:func:`check_start`); so it does when the fingers are closed.
    """
    stops = dict.fromkeys(plan.idle, "idle")
    evaluations = 0
    moved = np.zeros(run.collision.count, dtype=bool)  # geometries moved by the fingers closed so far
    for finger in plan.fingers:
        stops[finger.name], used = _close_finger(run, finger, q, dist, exact, moved)
        evaluations += used
        moved[finger.geoms] = True
    return {f.name: stops[f.name] for f in run.collision.hand.fingers if f.name in stops}, evaluations


def _close_finger(
    run: ClosingRun, f: FingerPlan, q: np.ndarray, dist: np.ndarray, known: np.ndarray, moved: np.ndarray
) -> tuple[str, int]:
    r"""Close one finger in place in ``q`` (its distances in ``dist``, which are exact in ``known``); why it stopped.

    Returns the cause and the evaluations used.

    Distances are evaluated lazily, with the same decisions as evaluating every moving geometry at every step.
    A step of :math:`\Delta t` moves geometry :math:`g` by at most :math:`\Delta t\, v_g`,
    :math:`v_g = \sum_{j \in F} |r_j| L_{gj}`, so :math:`\ell_g = d_g - \Delta t\, v_g` is a lower bound of its
    distance after the step (and at every state of the step); a geometry with :math:`\ell_g > \tau` can neither
    touch nor intersect there, and keeps the bound until the advancement step needs it
    (:func:`~egws.closing.steps.advancement`).
    ``dist`` holds exact distances for the geometries within the tolerance and lower bounds above it; ``moved``
    (K,) marks the geometries that fingers closed before moved. With ``run.self_collision`` every step is swept
    against the rest of the hand (:class:`~egws.closing.sweep.HandPairs`): a link coming within the tolerance of
    another finger or of the palm cuts the step there and freezes its joints (stop ``"hand"``).
    """
    theta = q[f.q_index].copy()
    free = np.where(f.rates > 0.0, theta < f.target, theta > f.target)
    d = dist[f.geoms]
    exact = known[f.geoms]  # d[g] is the distance at theta, else a lower bound above tol
    hand = HandPairs(run, f, q, moved)
    evaluations = 0
    touching_hand = hand.touching() & free
    free &= ~f.moves[d <= run.stop_gap].any(axis=0) & ~touching_hand
    cause = "hand" if touching_hand.any() and not free.any() else "joint limits"
    motion: _Motion | None = None  # the free joints' quantities: they change only with them
    hulled = np.zeros(len(d), dtype=bool)  # d[g] is already the hull's bound at theta
    while free.any():
        if evaluations >= run.max_steps:
            cause = "max_steps"
            break
        if motion is None or free.tobytes() != motion.key:
            motion = _motion(f, free, run.step)
        step = _step(run, f, motion, theta, q, d, exact, hulled, hand)
        evaluations += step.evaluations
        theta = step.new
        d[motion.moving], exact[motion.moving] = step.lower, False
        d[step.probe], exact[step.probe] = step.d_probe, step.probed
        hulled[:] = False
        hulled[step.probe] = ~step.probed
        touching, by_hand = _stops(run, f, motion, step, q, d, exact, hand)
        free &= ~touching & ~by_hand & ~step.at_limit
        cause = _cause(touching, by_hand, step.at_limit, cause)
    q[f.q_index] = theta
    dist[f.geoms], known[f.geoms] = d, exact
    return cause, evaluations


class _Motion(NamedTuple):
    """What a finger's free joints :math:`F` set for its steps (it changes only with them)."""

    key: bytes  # the free joints' mask, as bytes
    free: np.ndarray  # (n,) the free joints
    moving: np.ndarray  # the geometries some free joint moves
    r: np.ndarray  # (n,) the rates r_j of the free joints, 0 elsewhere
    speed: np.ndarray  # (n,) |r_j|
    rate: np.ndarray  # v_g of each moving geometry [m/rad]
    nominal: float  # the nominal step h / max |r_j| [rad]
    r_free: np.ndarray  # (n,) r_j, 1 where not free (a divisor)


def _motion(f: FingerPlan, free: np.ndarray, h: float) -> _Motion:
    """The :class:`_Motion` of finger ``f`` with free joints ``free`` (n,) and nominal step ``h`` [rad]."""
    moving = np.flatnonzero(f.moves[:, free].any(axis=1))
    r = np.where(free, f.rates, 0.0)
    speed = np.abs(r)
    return _Motion(
        free.tobytes(),
        free.copy(),
        moving,
        r,
        speed,
        f.lever[moving] @ speed,
        h / float(speed.max()),
        np.where(free, r, 1.0),
    )


class _Step(NamedTuple):
    """One step of a closing finger: where it ended and what it found there."""

    new: np.ndarray  # (n,) the joint values at its end
    at_limit: np.ndarray  # (n,) the joints that reached their limit
    crossed: bool  # a probed distance reached the refinement gap (the step was refined)
    hit: bool  # a link met the rest of the hand (the step was cut there)
    lower: np.ndarray  # lower bounds of the moving geometries' distances at the end
    probe: np.ndarray  # the geometries queried at the end
    d_probe: np.ndarray  # their distances (exact where probed, the hull's bound elsewhere)
    probed: np.ndarray  # which of them are exact
    evaluations: int


def _step(
    run: ClosingRun,
    f: FingerPlan,
    m: _Motion,
    theta: np.ndarray,
    q: np.ndarray,
    d: np.ndarray,
    exact: np.ndarray,
    hulled: np.ndarray,
    hand: HandPairs,
) -> _Step:
    """Advance finger ``f`` from ``theta`` by one step of the module docstring, refined and swept (``q`` in place)."""
    to_limit = np.where(m.free, (f.target - theta) / m.r_free, np.inf)
    dt_ca, nearest = steps.advancement(run, f, m.moving, m.rate, m.nominal, theta, q, d, exact, hulled)
    reach = m.nominal if nearest < 0 else steps.first_order_step(run, f, int(m.moving[nearest]), m.r, m.nominal, q)
    dt = min(float(to_limit.min()), max(dt_ca, reach))
    at_limit = m.free & (to_limit <= dt)
    new = theta + m.r * dt
    new[at_limit] = f.target[at_limit]
    lower = d[m.moving] - dt * m.rate
    probe = m.moving[lower <= run.tolerance] if run.lazy else m.moving  # the geometries that may touch or intersect
    q[f.q_index] = new
    if run.lazy:  # those the hull keeps beyond the tolerance hold their bound, as if not probed
        d_probe, probed = run.screened(f.geoms[probe], q, run.tolerance)
    else:
        d_probe, probed = run.distances(f.geoms[probe], q), np.ones(len(probe), dtype=bool)
    evaluations = 1
    crossed = probe.size > 0 and float(d_probe.min()) <= run.refine_gap
    if crossed:
        new, d_probe, probed, used = refine(run, f, probe, theta, new, d_probe, float(d[m.moving].min()), q)
        evaluations += used
        at_limit[:] = False
    hit, used = hand.sweep(theta, new, m.speed * dt, q)
    evaluations += used
    if hit is not None:  # a link meets the hand first: the step ends there, distances exact at that state
        new = theta + hit * (new - theta)
        at_limit[:] = False
        d_probe, probe = finger_distances(run, f, m.moving, new, q), m.moving
        probed = np.ones(len(probe), dtype=bool)
    return _Step(new, at_limit, crossed, hit is not None, lower, probe, d_probe, probed, evaluations)


def _stops(
    run: ClosingRun,
    f: FingerPlan,
    m: _Motion,
    step: _Step,
    q: np.ndarray,
    d: np.ndarray,
    exact: np.ndarray,
    hand: HandPairs,
) -> tuple[np.ndarray, np.ndarray]:
    """The free joints (n,) a step stopped: at the object (touching), and at the rest of the hand."""
    none = np.zeros(len(m.free), dtype=bool)  # no joint
    # only a probed geometry can have reached the target gap; the others that are there froze their joints
    near = step.probe[step.d_probe <= run.stop_gap]
    touching = f.moves[near].any(axis=0) & m.free if near.size else none
    if step.crossed and not step.hit and not touching.any():  # the distance jumped over the target: stop there
        d[m.moving], exact[m.moving] = finger_distances(run, f, m.moving, step.new, q), True
        touching = f.moves[m.moving[int(np.argmin(d[m.moving]))]] & m.free
    # only a hit makes a pair exact within the tolerance (the others were so at the start and froze their joints)
    by_hand = hand.touching() & m.free & ~touching if step.hit else none
    return touching, by_hand


def _cause(touching: np.ndarray, by_hand: np.ndarray, at_limit: np.ndarray, cause: str) -> str:
    """Why a finger's joints stopped after a step: the first of contact, hand and joint limits, else ``cause``."""
    for stopped, why in ((touching, "contact"), (by_hand, "hand"), (at_limit, "joint limits")):
        if stopped.any():
            return why
    return cause
