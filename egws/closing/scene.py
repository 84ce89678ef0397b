"""The closing facade: :class:`ClosingScene` (a hand and an object, built once) and :func:`close_grasp`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen
from ..exceptions import InvalidInput
from ..hand import Hand
from ..mesh import MeshLike, ObjectModel, load_object
from ..validation import as_vector, check_choice, check_count, finite_scalar, positive_scalar, unit_vector
from .approach import slide_to_clearance
from .collision import PRECISE_GJK_TOLERANCE, HandCollision
from .engagement import DEFAULT_ENGAGEMENT_LAW, ENGAGEMENT_LAWS, check_band
from .grasp import Grasp, ObjectKey, closing_reason, object_key
from .plan import ClosingPlan, prepare
from .poses import check_pose, shifted
from .preshapes import Preshape, resolve_preshape
from .simulation import ClosingRun, check_start, close_fingers
from .target import ObjectCollision
from .touch import exact_within, find_contacts, near_links

__all__ = [
    "DEFAULT_CLEARANCE",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_NEAR",
    "DEFAULT_STEP",
    "DEFAULT_TOLERANCE",
    "ClosingScene",
    "close_grasp",
]

#: Nominal closing step: the increment [rad] of the fastest closing joint of a finger near the object.
DEFAULT_STEP = math.radians(0.5)

#: Contact tolerance [m]: a link touches when its distance to the object lies in (0, tolerance]; no link of a
#: closing finger ever ends closer than 0, and a link placed at the start pose may touch down to -tolerance.
DEFAULT_TOLERANCE = 1e-4

#: Largest number of distance evaluations (steps and bisection halvings) per finger.
DEFAULT_MAX_STEPS = 2000

#: Default gap [m] between the nearest hand geometry and the object in :meth:`ClosingScene.approach_pose`.
DEFAULT_CLEARANCE = 1e-3

#: Links within this gap [m] of the object that are not contacts are listed in :attr:`Grasp.near_links`: the
#: distance the object may move in ``egws simulate`` before the grasp counts as broken (its default
#: ``break_distance``), within which such a link can take load in the simulation.
DEFAULT_NEAR = 2e-3

Pose = FloatArray | Sequence[Sequence[float]]


class ClosingScene:
    r"""A hand and an object ready for closing simulations: the object's coal BVH and the hand's geometry.

    Build one per (hand, object) pair and reuse it across poses and preshapes: the BVH (a few ms for the
    paper's meshes), the object's :class:`~egws.closing.ObjectKey` and each prepared preshape are built once.
    The object frame is the world frame; for a palm pose :math:`T_{OP}` the hand's root frame is placed at
    :math:`T_{OB} = T_{OP} T_{BP}^{-1}`, with :math:`T_{BP}` the palm frame in the root frame at the start
    configuration, turned to the hand's palm axis (:meth:`~egws.hand.Hand.approach_frame_pose`). A closing
    finger also stops at the other fingers and the palm (:attr:`self_collision`). Not thread-safe (it owns one
    :class:`~egws.hand.HandState` and one coal request).

    Parameters
    ----------
    hand
        The hand; its collision geometry (``hand.geometry``) is read, never modified.
    obj
        The object: a path, a trimesh or an :class:`~egws.mesh.ObjectModel`. Zero-area facets are left out
        of the BVH.
    lazy_distances
        Evaluate only the distances that can change a closing decision (the default, about half the queries);
        ``False`` evaluates every moving geometry at every step, the reference (same grasps, bit for bit). An
        attribute, which can be changed between closings.
    self_collision
        Stop a closing finger when it comes within the tolerance of another finger or of the palm, as on the
        object (the default); pairs of adjacent links, which touch at their joint by construction, and pairs that
        intersect in the preshape are left out (:func:`~egws.closing.plan.hand_pairs`). ``False`` lets fingers
        pass through each other, as in egws 0.1.0. An attribute, which can be changed between closings.
    engagement_band
        The engagement band :math:`b` [m] (:mod:`egws.closing.engagement`): every link closer than :math:`b` to the
        object is a contact, weighted by :math:`w(d)` of its gap :math:`d` (1 within the tolerance, 0 at :math:`b`,
        smooth between; :attr:`GraspContact.engagement`), so that the contacts, and Q, change continuously with the
        pose. ``None`` (the default here; the physical analyzer passes
        :data:`~egws.closing.engagement.DEFAULT_ENGAGEMENT_BAND`, 0.5 mm): the links within the tolerance, of weight 1.
        It must exceed the closing's tolerance.
    engagement_law
        The law :math:`w(d)` (a name of :data:`~egws.closing.engagement.ENGAGEMENT_LAWS`): ``"smoothstep"`` (the
        default) or ``"exponential"``, whose :math:`|d \ln w / dd|` is bounded (use it with its 2 mm band,
        :data:`~egws.closing.engagement.EXPONENTIAL_BAND`).
    """

    def __init__(
        self,
        hand: Hand,
        obj: MeshLike,
        *,
        lazy_distances: bool = True,
        self_collision: bool = True,
        engagement_band: float | None = None,
        engagement_law: str = DEFAULT_ENGAGEMENT_LAW,
    ) -> None:
        self.lazy_distances = bool(lazy_distances)
        self.self_collision = bool(self_collision)
        self._band = check_band(engagement_band, DEFAULT_TOLERANCE)
        self._law = check_choice(engagement_law, "engagement_law", ENGAGEMENT_LAWS)
        self._hand = hand
        self._obj = load_object(obj)
        self._key = object_key(self._obj)
        self._collision = HandCollision(hand, ObjectCollision(self._obj))
        if self._band is not None:  # an exact stop needs exact distances
            self._collision.use_gjk_tolerance(PRECISE_GJK_TOLERANCE)
        self._plans: dict[tuple[object, ...], ClosingPlan] = {}
        self._keys: dict[str, tuple[object, ...]] = {}  # preshape name -> key of its plan
        # the last approach pose found: (plan, palm pose bytes, lower bounds of the distances there)
        self._cleared: tuple[ClosingPlan, bytes, np.ndarray] | None = None

    @property
    def hand(self) -> Hand:
        """The hand."""
        return self._hand

    @property
    def engagement_band(self) -> float | None:
        """The engagement band [m], or None (contacts within the tolerance, of weight 1; the paper's closing)."""
        return self._band

    @property
    def engagement_law(self) -> str:
        """The engagement law's name (:data:`~egws.closing.engagement.ENGAGEMENT_LAWS`)."""
        return self._law

    @property
    def obj(self) -> ObjectModel:
        """The object model."""
        return self._obj

    @property
    def object_key(self) -> ObjectKey:
        """Identity of the object (name, facet count, digest of its geometry), carried by every grasp."""
        return self._key

    @property
    def collision(self) -> HandCollision:
        """The collision queries between the hand's geometry and the object."""
        return self._collision

    def start_configuration(self, preshape: str | Preshape) -> FloatArray:
        """Start configuration of a preshape, shape (nq,) [rad].

        Raises
        ------
        InvalidInput
            Unknown preshape, or one that does not fit the hand (unknown joint or finger, value out of limits).
        """
        return self._plan(preshape).q0.copy()

    def closing_plan(self, preshape: str | Preshape) -> ClosingPlan:
        """The prepared closing of a preshape (start configuration, fingers, joint rates), cached; errors as above."""
        return self._plan(preshape)

    def prepared_plans(self) -> tuple[ClosingPlan, ...]:
        """The preshape closings prepared so far (:meth:`closing_plan`); they depend on the hand alone."""
        return tuple(self._plans.values())

    def adopt_plans(self, plans: Sequence[ClosingPlan]) -> None:
        """Use closings prepared by a scene of a hand built as this one (:meth:`prepared_plans`), not prepare them."""
        for plan in plans:
            self._plans.setdefault(plan.preshape.key(), plan)

    def base_pose(self, pose: Pose, q: FloatArray | None = None) -> FloatArray:
        r"""Pose :math:`T_{OB} = T_{OP} T_{BP}(q)^{-1}` of the hand's root frame for a palm pose, shape (4, 4).

        Parameters
        ----------
        pose
            Palm pose :math:`T_{OP}` in the object frame, shape (4, 4).
        q
            Configuration (nq,) at which the palm frame is read; default :meth:`Hand.neutral`.
        """
        T = check_pose(pose)
        q = self._hand.neutral() if q is None else q
        return frozen(T @ np.linalg.inv(self._hand.approach_frame_pose(q)))

    def link_distances(self, q: FloatArray | Sequence[float], pose: Pose) -> dict[str, float]:
        """Smallest distance [m] from each link with collision geometry to the object (negative: intersecting).

        ``q`` is the configuration, shape (nq,), and ``pose`` the palm pose in the object frame, shape (4, 4).
        The result is ``{link: distance}`` in geometry order; a link entirely inside the object has a positive
        distance (to the surface): the BVH is a surface.
        """
        q = np.asarray(q, dtype=float)
        place = pin.SE3(np.asarray(self.base_pose(pose, q))).inverse()
        d = self._collision.distances(self._collision.every, q, place)
        out: dict[str, float] = {}
        for k, link in enumerate(self._collision.link):
            out[link] = min(out.get(link, math.inf), float(d[k]))
        return out

    def approach_pose(
        self,
        preshape: str | Preshape,
        approach: FloatArray | Sequence[float],
        roll: float = 0.0,
        offset: FloatArray | Sequence[float] | None = None,
        *,
        clearance: float = DEFAULT_CLEARANCE,
        line_offset: FloatArray | Sequence[float] | None = None,
    ) -> FloatArray:
        r"""Palm pose on the line through the centre of mass where the hand, preshaped, just clears the object.

        The hand, in the preshape's start configuration and oriented by :func:`~egws.closing.hand_pose`,
        starts far out on the line :math:`p(s) = c - s\,a` and slides toward the object by conservative
        advancement: with :math:`m(s)` the smallest distance from any collision geometry to the object, a
        translation by :math:`\delta` along :math:`a` shortens every distance by at most :math:`\delta`, so
        :math:`s \leftarrow s - (m(s) - \epsilon)` never overshoots and converges to the first pose with
        :math:`m = \epsilon` = ``clearance``. The pose is then translated by ``offset``. The scene keeps the lower
        bounds of the distances found there, so that a :meth:`close` at exactly this pose (and preshape, with no
        offset) queries only the geometries within the tolerance and needs no inside-the-object test: the slide
        brought every geometry from beyond the object without reaching its surface.

        Parameters
        ----------
        preshape
            Preshape (its start configuration is used).
        approach
            Approach direction in the object frame, shape (3,).
        roll
            Roll about the approach direction [rad].
        offset
            Translation :math:`\delta` [m] of the palm in the object frame after the slide, shape (3,), or None.
        clearance
            Gap :math:`\epsilon \ge 0` [m] left between the nearest hand geometry and the object. A value
            below the closing tolerance makes the nearest links touch from the start.
        line_offset
            Shift :math:`\delta_l` [m] of the line, shape (3,), or None: the hand slides along
            :math:`p(s) = c + \delta_l - s\,a` (off-centre, yet never starting inside the object).

        Returns
        -------
        numpy.ndarray
            Palm pose in the object frame, shape (4, 4), read-only.

        Raises
        ------
        InvalidInput
            Bad arguments, or the hand slides along the whole line without meeting the object.
        """
        plan = self._plan(preshape)
        a = unit_vector(approach, "approach", error=InvalidInput)
        rho = finite_scalar(roll, "roll", unit="rad")
        eps = positive_scalar(clearance, "clearance", allow_zero=True, unit="m")
        through = None
        if line_offset is not None:
            through = np.asarray(self._obj.center_of_mass) + as_vector(line_offset, "line_offset", error=InvalidInput)
        pose, bounds = slide_to_clearance(self._collision, plan, a, rho, eps, self.lazy_distances, through)
        palm = shifted(pose, offset)
        self._cleared = (plan, palm.tobytes(), bounds) if np.array_equal(palm, pose) else None
        return palm

    def close(
        self,
        preshape: str | Preshape,
        pose: Pose,
        *,
        step: float = DEFAULT_STEP,
        tolerance: float = DEFAULT_TOLERANCE,
        max_steps: int = DEFAULT_MAX_STEPS,
        patches: bool = True,
    ) -> Grasp:
        r"""Close the hand from a preshape at a palm pose until its links touch the object.

        ``patches=False`` skips the patch contacts (:attr:`Grasp.patches` is then empty): the paper's force model
        evaluates one closest point per link and need not pay for them.

        Fingers close one after the other, each against the object and (with :attr:`self_collision`) the
        rest of the hand as it stands: the fingers closed before it in their final configuration, the others in
        the preshape. For a finger with closing joints :math:`j` (rates :math:`r_j`, free set :math:`F`), one step
        advances the motor angle by :math:`\Delta t` and each free joint by :math:`r_j \Delta t`, with

        .. math::

            \Delta t = \min\bigl(\Delta t_{\lim},\ \max(\Delta t_{\mathrm{CA}},\ \Delta t_{\mathrm{near}})\bigr),
            \qquad \Delta t_{\mathrm{CA}} = \min_g \frac{\beta_g - \tau / 2}{\sum_{j \in F} |r_j| L_{gj}},

        where :math:`h` = ``step``, :math:`\tau` = ``tolerance``, :math:`\beta_g \le d_g` the distance
        :math:`d_g` of a moving geometry :math:`g` to the object, or its lower bound from the object's convex
        hull where that bound alone allows a step above the nominal one, :math:`L_{gj}` a
        configuration-independent bound on the distance from joint :math:`j`'s axis to any point of :math:`g`
        (so the conservative-advancement step
        :math:`\Delta t_{\mathrm{CA}}` can never reach the object) and :math:`\Delta t_{\lim}` the step that
        brings the first free joint to its limit. Far from the object :math:`\Delta t_{\mathrm{near}}` is the
        nominal step :math:`h / \max_{j \in F} |r_j|`; once :math:`\Delta t_{\mathrm{CA}}` falls below it, it is
        the step after which the nearest geometry lies at :math:`\tau / 2` to first order (its distance's rate
        from coal's witness point and normal and the point's velocity), at most the nominal step. A step after
        which a link lies in :math:`(0, \tau]` is
        accepted; one that brings a link to :math:`\le 0` is bisected until the closest link lies in
        :math:`(0, \tau]`. A touching link freezes every closing joint that moves it; the others carry on
        (Barrett: a blocked proximal link stops the proximal joint and the distal joint keeps closing alone,
        the TorqueSwitch). A link coming within :math:`\tau` of another finger or of the palm freezes its joints
        the same way (the pair's distance, stepped and bisected like the object's: stop ``"hand"``). A joint also
        stops at its limit; the finger stops when no joint is free. A geometry whose lower bound
        :math:`d_g - \Delta t \sum_{j \in F} |r_j| L_{gj}` stays above :math:`\tau` is not queried
        (:attr:`lazy_distances`), which decides every step as the full queries would.

        Parameters
        ----------
        preshape
            A :class:`~egws.closing.Preshape` or a name (:func:`~egws.closing.preshape_names`).
        pose
            Palm pose in the object frame, shape (4, 4) (:func:`~egws.closing.hand_pose`,
            :func:`~egws.closing.standoff_pose`, :meth:`approach_pose`).
        step
            Nominal step :math:`h` [rad] of the fastest free joint near the object, > 0.
        tolerance
            Contact tolerance :math:`\tau` [m], > 0.
        max_steps
            Largest number of distance evaluations per finger.

        Returns
        -------
        Grasp
            The final configuration and contacts; ``reason`` is set when fewer than two bodies touch.

        Raises
        ------
        InvalidInput
            A bad pose, step, tolerance or preshape, or a hand that intersects the object at the start pose
            (a link closer than ``-tolerance`` or a collision geometry inside the object).
        """
        plan = self._plan(preshape)
        T_OP = check_pose(pose)
        h = finite_scalar(step, "step", unit="rad")
        tol = finite_scalar(tolerance, "tolerance", unit="m")
        if h <= 0.0 or tol <= 0.0:
            raise InvalidInput(f"step and tolerance must be > 0, got step={h} [rad], tolerance={tol} [m]")
        steps = check_count(max_steps, "max_steps")
        q = plan.q0.copy()
        T_OB = frozen(T_OP @ plan.base_in_palm)
        band = check_band(self._band, tol)
        run = ClosingRun.at(
            self._collision, T_OB, h, tol, steps, self.lazy_distances, self.self_collision, band is not None
        )
        cleared = self._cleared
        known = cleared[2] if cleared is not None and cleared[0] is plan and cleared[1] == T_OP.tobytes() else None
        dist, exact = check_start(run, q, known)
        stops, evaluations = close_fingers(run, plan, q, dist, exact)
        reach = tol if band is None else band
        if band is not None:
            exact_within(self._collision, q, dist, exact, run.place, band)
        contacts, found = find_contacts(
            self._collision, q, dist, run.place, T_OB, tol, patches=patches, band=band, law=self._law
        )
        near = near_links(self._collision, q, dist, run.place, reach, max(DEFAULT_NEAR, reach))
        return Grasp(
            preshape=plan.preshape.name,
            palm_pose=T_OP,
            q=frozen(q),
            joint_positions=MappingProxyType(self._hand.q_to_dict(q)),
            contacts=contacts,
            reason=closing_reason(contacts, stops),
            base_pose=T_OB,
            finger_stops=MappingProxyType(stops),
            evaluations=evaluations,
            object_key=self._key,
            patches=found,
            near_links=MappingProxyType(near),
        )

    def _plan(self, preshape: str | Preshape) -> ClosingPlan:
        """Validate a preshape against the hand and prepare its closing (cached by preshape)."""
        key = self._keys.get(preshape) if isinstance(preshape, str) else None
        if key is not None and key in self._plans:
            return self._plans[key]
        shape = resolve_preshape(self._hand, preshape)
        key = shape.key()
        if isinstance(preshape, str):
            self._keys[preshape] = key  # a hand's preshape of a name never changes: skip resolving it again
        if key not in self._plans:
            self._plans[key] = prepare(self._collision, shape)
        return self._plans[key]


def close_grasp(
    hand: Hand,
    obj: MeshLike,
    preshape: str | Preshape,
    pose: Pose,
    *,
    step: float = DEFAULT_STEP,
    tolerance: float = DEFAULT_TOLERANCE,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> Grasp:
    """Close ``hand`` on ``obj`` from a preshape at a palm pose (one-shot :meth:`ClosingScene.close`).

    This builds the object's BVH on every call; to close many grasps on one object, build a
    :class:`ClosingScene` once and call its :meth:`~ClosingScene.close`. ``step``, ``tolerance`` and
    ``max_steps`` are those of :meth:`ClosingScene.close`; ``pose`` is the palm pose in the object frame, (4, 4).
    """
    return ClosingScene(hand, obj).close(preshape, pose, step=step, tolerance=tolerance, max_steps=max_steps)
