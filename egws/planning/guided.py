r"""Guided sampling: approaches read off the object, rolls that put the hand's closing axis across the object.

Three kinds of approach, each candidate's from its own generator seeded with ``(seed, p, k)`` (any slice of the
candidates can be made alone, as with the lattice):

- **surface**: a point :math:`x` of the surface drawn by area with its inward normal :math:`n`; the hand
  approaches along :math:`a = n` (toward the object, against the outward normal), shifted by a random fraction
  :math:`u \le` ``surface_offset`` of the lateral offset :math:`(x - c) - ((x - c) \cdot a)\, a` of the point from
  the centre of mass :math:`c`;
- **axis** (power grasps): :math:`a = \pm e_i`, a principal axis of the object's vertex covariance, turned by a
  small random angle;
- **antipodal** (two-finger grippers): a surface point :math:`x` and the point :math:`y` where the inward ray from
  :math:`x` leaves the object; a pair whose normals are within the friction cone of each other
  (:math:`-n_x \cdot n_y \ge \cos\arctan\mu`) and closer than the gripper's opening is gripped across
  :math:`w = (x - y)/\|x - y\|`, approached along a random :math:`a \perp w`, offset to the pair's midpoint.

The roll. The hand's closing axis :math:`e` is the principal direction of its fingertips' motion in the approach
frame's xy plane as the fingers start to close (the jaws' axis of a gripper), at angle :math:`\varphi_e` from that
frame's x axis. :func:`egws.closing.hand_pose` puts the x axis at angle :math:`\rho` from :math:`t_1` in the plane
normal to :math:`a` (and y at :math:`\rho + \pi/2`), so the closing axis lies along :math:`w` at angle
:math:`\varphi_w` when :math:`\rho = \varphi_w - \varphi_e` (or that plus :math:`\pi`, drawn at random). For surface
and axis approaches :math:`w` is read off the object seen along :math:`a` (the axes of the projected vertices'
covariance): for a two-finger gripper its narrowest direction (the jaws close across the local width); for a hand
with more fingers its widest one, so that the fingers wrap the narrow side. The second is a measurement, not a
derivation: on the four shipped objects (Barrett, cylindrical and pinch, 24 guided candidates each, seed 3,
2026-12-23) the closing axis along the narrow direction reached force closure on 21, 25, 23 and 35 % of the box,
cylinder, cup and arbitrary candidates, along the wide one on 35, 29, 71 and 25 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..contacts import tangent_basis
from ..mesh import ObjectModel
from .candidates import DEFAULT_STANDOFF

if TYPE_CHECKING:
    import trimesh

#: Fraction of surface, axis and antipodal candidates for a hand with more than two fingers (no antipodal).
MULTI_FINGER_MIX = (0.7, 0.3, 0.0)

#: For a two-finger gripper: mostly antipodal pairs, a few surface approaches.
TWO_FINGER_MIX = (0.2, 0.0, 0.8)

#: Standard deviation of the random turn of an axis approach and of the roll about the aligned one [rad].
JITTER = math.radians(5.0)

#: Antipodal pairs tried per candidate before it falls back to a surface approach.
ANTIPODAL_TRIES = 8

#: Sides (approach directions normal to an antipodal pair) compared by :meth:`ObjectGuide.shallowest_side`.
SIDES = 8

#: Back-off range of the backed-off candidates of a hand with more than two fingers, as fractions of its opening.
MULTI_FINGER_STANDOFF = (0.05, 0.15)

#: Share of a hand's guided candidates that start backed off (:func:`guided_standoff`), by :attr:`Hand.name`,
#: measured; a hand with more than two fingers not listed here backs off :data:`DEFAULT_BACKOFF_SHARE` of them.
BACKOFF_SHARE: dict[str, float] = {"barrett_bh8": 1.0}

#: Share of the guided candidates of a hand with more than two fingers (not in :data:`BACKOFF_SHARE`) backed off.
DEFAULT_BACKOFF_SHARE = 0.5


@dataclass(frozen=True)
class Guide:
    r"""What the guided sampler needs of one preshape of a hand.

    Attributes
    ----------
    closing_angle
        :math:`\varphi_e`: angle of the closing axis from the palm's x axis, in the palm's xy plane [rad].
    fingers
        Number of fingers.
    opening
        Largest distance between fingertips at the start configuration [m] (bounds an antipodal pair's width).
    backoff
        Share of the candidates that start backed off (:func:`guided_standoff`), in [0, 1]; 0 for a gripper.
    """

    closing_angle: float
    fingers: int
    opening: float
    backoff: float = DEFAULT_BACKOFF_SHARE


def preshape_guide(scene: Any, name: str) -> Guide:
    """The :class:`Guide` of a preshape of the scene's hand: how its fingertips move as the fingers start to close.

    The closing axis is the major principal direction of the fingertips' displacements, in the approach frame's xy
    plane, between the start configuration and a small closing step (0.1 rad or m on the fastest joint). The
    back-off share is the hand's in :data:`BACKOFF_SHARE` (by its name), else :data:`DEFAULT_BACKOFF_SHARE`; 0 for a
    two-finger gripper.
    """
    hand = scene.hand
    plan = scene.closing_plan(name)
    q0 = np.asarray(plan.q0, dtype=float)
    q1 = q0.copy()
    for finger in plan.fingers:
        rates = np.asarray(finger.rates, dtype=float)
        q1[finger.q_index] += 0.1 * rates / max(float(np.max(np.abs(rates))), 1e-12)
    q1 = np.clip(q1, hand.q_lower, hand.q_upper)
    tips = [_tips(hand, q) for q in (q0, q1)]
    motion = (tips[1] - tips[0])[:, :2]
    _, vectors = np.linalg.eigh(motion.T @ motion)
    major = vectors[:, -1]
    opening = max(float(np.linalg.norm(a - b)) for a in tips[0] for b in tips[0])
    fingers = len(tips[0])
    backoff = 0.0 if fingers == 2 else BACKOFF_SHARE.get(hand.name, DEFAULT_BACKOFF_SHARE)
    return Guide(float(math.atan2(major[1], major[0])), fingers, opening, backoff)


def guided_standoff(guide: Guide, rng: np.random.Generator) -> float:
    r"""The start gap :math:`\epsilon` [m] of a guided candidate whose standoff is not given.

    A two-finger gripper starts at :data:`~egws.planning.candidates.DEFAULT_STANDOFF`: its jaws reach across the
    object only when its fingertips start at it. A hand with more fingers starts there for a share
    :math:`1 - s` of its candidates and, for the share :math:`s` = ``guide.backoff``, backed off by
    :math:`\epsilon \sim U[\epsilon_0, \epsilon_1] w` (:data:`MULTI_FINGER_STANDOFF`, :math:`w` the opening, the
    largest fingertip distance at the start configuration). Long fingers that start splayed (the Barrett's) close
    behind the object's middle from 1 mm and only pull it toward a palm that never touches (no force along the
    approach, no force closure); backed off they close around the middle. Fingers that start curled forward (the
    Allegro's) do best at the object. Measurements, not derivations: on the benchmark's eight objects
    (``benchmarks/bench_hold.py``, 10 guided candidates per preshape, seed 1, 2026-12-23) the Barrett (pinch,
    spherical, cylindrical) reached force closure on 38 % of the candidates from 1 mm and 62 % backed off by 0.05
    to 0.15 of its 0.3 m opening; the Allegro (power, tripod, flexion) on 49 % and 20 %; the Panda on 29 % from
    1 mm, 3 % from 1 to 3 cm. Predicted to hold 1 N along the six axes (20 per preshape, seed 5, 2026-12-23), the
    Barrett's candidates passed at 29 % from 1 mm and 51 % backed off, 7.0 and 10.9 passing grasps per CPU second:
    it backs off all its candidates (:data:`BACKOFF_SHARE`); the Allegro's flexion passed at 44 % from 1 mm and
    17 % backed off by 0.1 to 0.2 of its opening (12 per object on the four shipped objects, seed 2): it keeps
    the even share.
    """
    if guide.fingers == 2 or rng.random() < 1.0 - guide.backoff:
        return DEFAULT_STANDOFF
    lo, hi = MULTI_FINGER_STANDOFF
    return (lo + (hi - lo) * rng.random()) * guide.opening


def _tips(hand: Any, q: np.ndarray) -> np.ndarray:
    """Fingertip positions in the hand's approach frame (the palm frame turned to its palm axis) at ``q`` [m].

    Shape (fingers, 3); the approach frame is the frame a palm pose places (:meth:`egws.hand.Hand.approach_frame_pose`).
    """
    frame = np.linalg.inv(hand.approach_frame_pose(q))
    return np.array([(frame @ hand.frame_pose(f.tip_frame, q))[:3, 3] for f in hand.fingers])


class ObjectGuide:
    """The object's surface samples, principal axes and ray caster, built once per sampler call."""

    def __init__(self, obj: ObjectModel) -> None:
        self.obj = obj
        self.centre = np.asarray(obj.center_of_mass, dtype=float)
        self.vertices = np.asarray(obj.vertices, dtype=float)
        areas = np.asarray(obj.areas, dtype=float)
        self.cumulative = np.cumsum(areas) / areas.sum()
        self.faces = np.asarray(obj.faces)
        centred = self.vertices - self.centre
        self._moment = centred.T @ centred  # (3, 3) second moment of the vertices about the centre of mass
        _, vectors = np.linalg.eigh(self._moment)
        self.axes = vectors.T  # rows: principal axes, smallest spread first
        self._mesh: trimesh.Trimesh | None = None

    def surface_point(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A point drawn uniformly by area and the outward normal of its facet."""
        facet = min(int(np.searchsorted(self.cumulative, rng.random())), len(self.cumulative) - 1)
        u, v = rng.random(2)
        if u + v > 1.0:
            u, v = 1.0 - u, 1.0 - v
        a, b, c = self.vertices[self.faces[facet]]
        return a + u * (b - a) + v * (c - a), np.asarray(self.obj.normals[facet], dtype=float)

    def width_direction(self, approach: np.ndarray, narrow: bool) -> np.ndarray:
        r"""The direction normal to ``approach`` across which the object's projection is narrowest (or widest).

        The projection's second moment :math:`B^T M B` (:math:`B = [t_1\ t_2]`, :math:`M` the vertices' second
        moment about the centre of mass), not a pass over the vertices.
        """
        t1, t2 = tangent_basis(approach)
        basis = np.stack([t1, t2])
        _, vectors = np.linalg.eigh(basis @ self._moment @ basis.T)
        chosen = vectors[:, 0 if narrow else 1]
        return np.asarray(chosen[0] * t1 + chosen[1] * t2, dtype=float)

    def shallowest_side(self, middle: np.ndarray, width: np.ndarray, angle: float) -> np.ndarray:
        r"""The approach :math:`a \perp w` from which the object reaches least far toward the hand past ``middle``.

        Of :data:`SIDES` directions :math:`a_j = \cos\theta_j\, t_1 + \sin\theta_j\, t_2` normal to the unit
        ``width`` :math:`w` (:math:`\theta_j` = ``angle`` :math:`+ 2\pi j / J`), the one of least depth
        :math:`\max_v (m - v) \cdot a_j` over the vertices :math:`v` (:math:`m` = ``middle``): the jaws then reach
        the pair from the side where it is nearest the object's outline (the rim of a cup's wall, the edge of a
        plate), not across the whole object.
        """
        t1, t2 = tangent_basis(width)
        angles = angle + 2.0 * math.pi * np.arange(SIDES) / SIDES
        sides = np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * t2
        depth = np.max((middle - self.vertices) @ sides.T, axis=0)
        return np.asarray(sides[int(np.argmin(depth))])

    def exit_point(self, point: np.ndarray, inward: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Where the ray from ``point`` along ``inward`` leaves the object, and the outward normal there."""
        if self._mesh is None:
            self._mesh = self.obj.to_trimesh()
        origin = point + 1e-6 * inward
        hits, _, faces = self._mesh.ray.intersects_location([origin], [inward], multiple_hits=True)
        if len(hits) == 0:
            return None
        distance = (hits - origin) @ inward
        ahead = np.flatnonzero(distance > 1e-6)
        if ahead.size == 0:
            return None
        first = ahead[np.argmin(distance[ahead])]
        return hits[first], np.asarray(self.obj.normals[faces[first]], dtype=float)


def roll_along(approach: np.ndarray, width: np.ndarray, guide: Guide, rng: np.random.Generator) -> float:
    r"""The roll :math:`\rho = \varphi_w - \varphi_e` (+ :math:`\pi` at random, + jitter) of the module docstring."""
    t1, t2 = tangent_basis(approach)
    phi = math.atan2(float(width @ t2), float(width @ t1))
    flip = math.pi if rng.random() < 0.5 else 0.0
    return (phi - guide.closing_angle + flip + JITTER * rng.standard_normal()) % (2.0 * math.pi)


def lateral(vector: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """The part of ``vector`` normal to the unit ``approach``."""
    return np.asarray(vector - float(vector @ approach) * approach, dtype=float)


def guided_pose(
    shape: ObjectGuide, guide: Guide, rng: np.random.Generator, friction: float, surface_offset: float
) -> tuple[np.ndarray, float, np.ndarray, str]:
    """One guided (approach, roll, offset [m], kind) for a preshape (see the module docstring)."""
    mix = TWO_FINGER_MIX if guide.fingers == 2 else MULTI_FINGER_MIX
    draw = rng.random()
    if draw >= mix[0] + mix[1]:
        found = _antipodal(shape, guide, rng, friction)
        if found is not None:
            return found
    if mix[0] <= draw < mix[0] + mix[1]:
        axis = shape.axes[int(rng.integers(3))] * (1.0 if rng.random() < 0.5 else -1.0)
        a = axis + JITTER * rng.standard_normal(3)
        a /= np.linalg.norm(a)
        return a, roll_along(a, shape.width_direction(a, guide.fingers == 2), guide, rng), np.zeros(3), "axis"
    point, normal = shape.surface_point(rng)
    a = -normal
    offset = surface_offset * rng.random() * lateral(point - shape.centre, a)
    return a, roll_along(a, shape.width_direction(a, guide.fingers == 2), guide, rng), offset, "surface"


def _antipodal(
    shape: ObjectGuide, guide: Guide, rng: np.random.Generator, friction: float
) -> tuple[np.ndarray, float, np.ndarray, str] | None:
    """An antipodal pair within the friction cone and the opening, gripped from a random side; None if none."""
    cone = math.cos(math.atan(friction))
    for _ in range(ANTIPODAL_TRIES):
        point, normal = shape.surface_point(rng)
        exit = shape.exit_point(point, -normal)
        if exit is None:
            continue
        other, other_normal = exit
        gap = float(np.linalg.norm(point - other))
        if gap <= 0.0 or gap > 0.9 * guide.opening or float(-normal @ other_normal) < cone:
            continue
        w = (point - other) / gap
        middle = 0.5 * (point + other)
        a = shape.shallowest_side(middle, w, 2.0 * math.pi * rng.random())
        offset = lateral(middle - shape.centre, a)
        return a, roll_along(a, w, guide, rng), offset, "antipodal"
    return None
