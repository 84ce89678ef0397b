r"""The facade: a hand and an object in, closed grasps and their torque-limited quality out.

Pipeline of :meth:`GraspAnalyzer.grasp`: a palm pose (given, or found along an approach direction) -> the
closing (:class:`~egws.closing.ClosingScene`) -> each contact's Jacobian at its point -> its force bound
:math:`f_{c,\max}` from the joint torque limits (eq. 4 in closed form, the LP reference, or the coupled finger
limits) -> the extended GWS -> the object's TWS -> ray shooting -> Q [N], the weakest facet and the direction.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .arrays import FloatArray
from .closing import ClosingScene, Grasp, Preshape
from .closing.poses import check_pose, shifted
from .creases import crease_friction, creases, normal_uncertainty
from .evaluation import FORCE_BOUNDS, GraspQuality, bound_contacts, no_contact_result
from .exceptions import EgwsWarning, InvalidInput
from .gravity import GravityResult, gravity_load, gravity_load_nothing
from .gws import GraspWrenchSpace
from .hand import Hand, TorqueLimits
from .limits import engaged_limits
from .mesh import MeshLike, ObjectModel
from .quality import grasp_quality
from .settings import Settings
from .tolerances import TOL

__all__ = [
    "MIN_FORCE",
    "GraspAnalyzer",
    "GraspQuality",
    "grasp_wrench_space",
]

#: A contact whose force bound is below this [N] cannot push along its normal and is left out of the GWS.
MIN_FORCE = TOL.min_force

Vector = FloatArray | Sequence[float]


class GraspAnalyzer:
    r"""Close a hand on an object and evaluate the torque-limited quality of the grasp.

    :meth:`grasp` does both in one call; :meth:`close` and :meth:`evaluate` are its two halves. The analyzer
    builds its closing scene (the object's BVH and :class:`~egws.closing.ObjectKey`) once and owns one hand state
    and one collision request: it is not thread-safe (use one per thread or process; results pickle).

    Parameters
    ----------
    hand
        The hand (:func:`egws.hand.barrett_hand`, :func:`egws.hand.allegro_right_hand` or
        :meth:`egws.hand.Hand.from_urdf`).
    mesh
        The object (path, trimesh or :class:`~egws.mesh.ObjectModel`), in its own frame [m].
    settings
        The contact model and how Q is solved (:class:`~egws.settings.Settings`: friction, force and torque
        model, backend, pyramid, patches...); default ``Settings()``, the physical (coupled) model. A numeric
        ``settings.torque_limit`` sets every joint of ``hand`` to :math:`[-x, x]` [N*m]; the other hand fields
        only say how :meth:`~egws.settings.Settings.load_hand` loads a hand by name.
    torque_limits
        Override of the hand's joint torque limits [N*m]: a scalar (every joint in :math:`[-x, x]`; the paper
        uses 1), a mapping per joint, or an array; ``None`` keeps the hand's.
    **options
        Fields of :class:`~egws.settings.Settings` that replace those of ``settings`` (``friction=0.3``,
        ``force_model="paper"``...): ``GraspAnalyzer(hand, mesh, force_model="paper")`` is
        ``GraspAnalyzer(hand, mesh, Settings(force_model="paper"))``.
    """

    def __init__(
        self,
        hand: Hand,
        mesh: MeshLike,
        settings: Settings | None = None,
        *,
        torque_limits: TorqueLimits = None,
        **options: Any,
    ) -> None:
        base = Settings(hand=hand.name) if settings is None else settings
        self.settings: Settings = base.replace(**options) if options else base
        if torque_limits is None and isinstance(self.settings.torque_limit, float):
            torque_limits = self.settings.torque_limit
        self.hand = hand if torque_limits is None else hand.with_torque_limits(torque_limits)
        self.object: ObjectModel = self.settings.load_object(mesh)
        #: The size check's one-line warning, or None (:func:`~egws.object_report.size_warning`).
        self.size_note: str | None = _size_note(self.object, self.hand)
        if self.size_note is not None:
            warnings.warn(self.size_note, EgwsWarning, stacklevel=2)
        self.engagement_band = self.settings.engagement_band
        self._scene = ClosingScene(
            self.hand, self.object, engagement_band=self.engagement_band, engagement_law=self.settings.engagement_law
        )
        self._bound = FORCE_BOUNDS[self.settings.bounds]()
        self._state = self.hand.state()

    @property
    def friction(self) -> float:
        """Coulomb coefficient of every contact (:attr:`settings`)."""
        return self.settings.friction

    @property
    def force_model(self) -> str:
        """The force model's name (:attr:`settings`)."""
        return self.settings.force_model

    @property
    def torque_model(self) -> str:
        """Where the coupled model's torque limits sit (:attr:`settings`)."""
        return self.settings.torque_model

    @property
    def method(self) -> str:
        """The ray-shooting backend (:attr:`settings`, resolved)."""
        return str(self.settings.method)

    @property
    def gws(self) -> str:
        """The aggregation of the linearised pyramids (:attr:`settings`)."""
        return self.settings.gws

    @property
    def cone_edges(self) -> int:
        """Edges of the linearised friction pyramids (:attr:`settings`)."""
        return self.settings.cone_edges

    @property
    def patches(self) -> bool:
        """Whether closed links enter as their patch contacts (:attr:`settings`, resolved)."""
        return bool(self.settings.patches)

    @property
    def palm_max_force(self) -> float:
        """Structural normal-force bound of palm contacts [N] (:attr:`settings`)."""
        return self.settings.palm_max_force

    @property
    def scene(self) -> ClosingScene:
        """The closing scene (hand, object and its collision model), built once."""
        return self._scene

    def close(self, preshape: str | Preshape, pose: FloatArray) -> Grasp:
        """Close the hand from ``preshape`` at ``pose``, the palm frame's (4, 4) pose in the object frame."""
        return self._scene.close(preshape, pose, patches=self.patches)

    def grasp(
        self,
        preshape: str | Preshape,
        pose: FloatArray | Sequence[Sequence[float]] | None = None,
        *,
        approach: Vector | None = None,
        roll: float = 0.0,
        offset: Vector | None = None,
        all_facets: bool = False,
        metrics: bool = True,
    ) -> GraspQuality:
        r"""Close the hand and evaluate the grasp in one call: :meth:`close` then :meth:`evaluate`.

        The palm pose :math:`T_{OP}` is either ``pose`` or, from ``approach``, the pose where the preshaped hand
        just clears the object on the line through its centre of mass
        (:meth:`~egws.closing.ClosingScene.approach_pose`, rolled by ``roll``); ``offset`` then translates the
        palm by :math:`\delta`: :math:`p \leftarrow p + \delta`.

        Parameters
        ----------
        preshape
            A :class:`~egws.closing.Preshape` or a name of the hand's (``hand.preshape_names``).
        pose
            Palm pose in the object frame, shape (4, 4); give it or ``approach``, not both.
        approach
            Approach direction in the object frame, shape (3,) (``(0, 0, -1)``: from above).
        roll
            Roll about the approach direction [rad]; only with ``approach``.
        offset
            Translation :math:`\delta` [m] of the palm in the object frame, shape (3,).
        all_facets, metrics
            As in :meth:`evaluate`.

        Returns
        -------
        GraspQuality
            The closed grasp, its contacts with their force bounds and Q; ``timings`` holds ``closing`` (pose
            search and closing), ``jacobians``, ``bounds``, ``quality`` and ``total`` [s].

        Raises
        ------
        InvalidInput
            Neither or both of ``pose`` and ``approach``, a roll with a pose, a bad pose, approach, roll or
            offset, or a preshape that does not fit the hand.
        """
        start = time.perf_counter()
        palm = self.palm_pose(preshape, pose, approach=approach, roll=roll, offset=offset)
        grasp = self.close(preshape, palm)
        closing = time.perf_counter() - start
        result = self.evaluate(grasp, all_facets=all_facets, metrics=metrics)
        timings = {"closing": closing, **result.timings, "total": time.perf_counter() - start}
        return dataclasses.replace(result, timings=timings)

    def palm_pose(
        self,
        preshape: str | Preshape,
        pose: FloatArray | Sequence[Sequence[float]] | None = None,
        *,
        approach: Vector | None = None,
        roll: float = 0.0,
        offset: Vector | None = None,
    ) -> FloatArray:
        """The palm pose :meth:`grasp` closes at, from exactly one of ``pose`` and ``approach`` (see there).

        Raises
        ------
        InvalidInput
            Neither or both of ``pose`` and ``approach``, a roll with a pose, or a bad pose, approach or offset.
        """
        if pose is not None and approach is not None:
            raise InvalidInput("grasp() needs exactly one of pose and approach, got both")
        if approach is not None:
            return self._scene.approach_pose(preshape, approach, roll, offset)
        if pose is None:
            raise InvalidInput("grasp() needs exactly one of pose and approach, got neither")
        if roll != 0.0:
            raise InvalidInput(f"roll applies to an approach direction, not to a given pose (got roll={roll!r})")
        return shifted(check_pose(pose), offset)

    def gravity(
        self,
        evaluation: GraspQuality,
        mass: float | None = None,
        direction: FloatArray | None = None,
        *,
        worst: bool = True,
    ) -> GravityResult:
        """Allowable mass of the evaluated grasp under gravity (default direction: -z of the object frame).

        The objects stand upright in their frame (z up), so the world's gravity is :math:`-z` there unless the
        caller says otherwise; see :func:`egws.gravity.gravity_load`. The allowable mass along the direction and
        the worst direction use the same model as Q: the analyzer's backend with the evaluation's force limits
        (the coupled joint torques by default). A grasp without usable contacts holds nothing: allowable masses
        are zero. ``worst=False`` skips the worst direction (a search over the sphere for the exact cones, several
        milliseconds): its fields are then ``nan`` and ``None``.
        """
        g_hat = np.array([0.0, 0.0, -1.0]) if direction is None else direction
        if not evaluation.contacts:
            return gravity_load_nothing(g_hat, mass)
        space = grasp_wrench_space(self, evaluation)
        return gravity_load(space, g_hat, mass, method=self.method, worst=worst, limits=evaluation.limits)

    def evaluate(self, grasp: Grasp, *, all_facets: bool = False, metrics: bool = True) -> GraspQuality:
        """Force bounds of the grasp's contacts, then Q by ray shooting (see the module docstring).

        ``all_facets=True`` solves every facet exactly with the conic backend (for a heat map); by default only
        the facets that can be the weakest are (Q, the weakest facet and its ties are the same).
        ``metrics=False`` skips Ferrari-Canny epsilon and the GWS volume (``nan``): with the exact cones they need
        the linearised hull, which nothing else does (about 10 ms for six contacts in 6-D).

        Raises
        ------
        InvalidInput
            The grasp was closed on another object (its :attr:`~egws.closing.Grasp.object_key` differs).
        InvalidHand
            A contact on a link that joints of no finger move.
        """
        start = time.perf_counter()
        self._check_object(grasp)
        if self.patches and grasp.contacts and not grasp.patches:
            raise InvalidInput(
                "the grasp was closed without patch contacts (ClosingScene.close(patches=False), or a paper-model "
                "analyzer); close it with this analyzer, or evaluate it with GraspAnalyzer(patches=False)"
            )
        evaluated = grasp.with_patch_contacts() if self.patches else grasp
        bounded = bound_contacts(
            self._state, evaluated, self.contact_friction(evaluated), self.palm_max_force, self._bound
        )
        tick = time.perf_counter()
        limits = None
        if bounded.contacts:
            limits = self.settings.model.limits(self.hand, bounded.kinematics, self.palm_max_force, self.torque_model)
            if limits is not None:
                weights = np.array([c.engagement for c in bounded.contacts])
                limits = engaged_limits(limits, weights, self.palm_max_force)
            quality = grasp_quality(
                self.object,
                bounded.contacts,
                gws=self.gws,
                cone_edges=self.cone_edges,
                method=self.method,
                limits=limits,
                all_facets=all_facets,
                metrics=metrics,
                facets=[c.facet for c in bounded.contacts],
            )
        else:
            reason = grasp.reason or "no contact that can push"
            quality = no_contact_result(self.object, reason, self.method, self.gws, self.cone_edges)
        end = time.perf_counter()
        timings = {
            "jacobians": bounded.jacobians,
            "bounds": bounded.bounds,
            "quality": end - tick,
            "total": end - start,
        }
        return GraspQuality(grasp, tuple(bounded.contacts), quality, tuple(bounded.left_out), timings, limits)

    def contact_friction(self, grasp: Grasp) -> FloatArray:
        """The friction of each contact of ``grasp``, shape (k,): the crease margin's for the coupled model."""
        radius = self.settings.crease_radius
        if self.force_model != "coupled" or radius == 0.0 or not grasp.contacts:
            return np.full(len(grasp.contacts), self.friction)
        positions = np.array([c.position for c in grasp.contacts])
        normals = np.array([c.normal for c in grasp.contacts])
        return crease_friction(self.friction, normal_uncertainty(creases(self.object), positions, normals, radius))

    def _check_object(self, grasp: Grasp) -> None:
        """Refuse a grasp closed on another object than this analyzer's (a grasp without a key passes)."""
        theirs, ours = grasp.object_key, self._scene.object_key
        if theirs is None or theirs == ours:
            return
        same_words = str(theirs) == str(ours)
        a = f"{theirs} [{theirs.digest}]" if same_words else str(theirs)
        b = f"{ours} [{ours.digest}]" if same_words else str(ours)
        raise InvalidInput(f"grasp was closed on {a} but this analyzer evaluates {b}")


def _size_note(obj: ObjectModel, hand: Hand) -> str | None:
    """The warning when the object is far larger than the hand or far smaller than its fingertips, or None.

    :func:`~egws.object_report.size_warning` of the object's extents against the hand's span and fingertip: a
    file in other units, or a scale not applied.
    """
    from .object_report import hand_scale, size_warning

    return size_warning(np.ptp(obj.vertices, axis=0), *hand_scale(hand))


def grasp_wrench_space(analyzer: GraspAnalyzer, evaluation: GraspQuality) -> GraspWrenchSpace:
    """The linearised GWS of an evaluated grasp (its pyramids, aggregation, torque scaling) about the centre of mass.

    It is the one its quality was computed on, with the hull already built; the analyzer's settings rebuild it
    only for a result that does not carry it.
    """
    if evaluation.quality.space is not None:
        return evaluation.quality.space
    contacts = tuple(evaluation.contacts)
    if not contacts:
        raise InvalidInput("the grasp has no contact that can push: there is no grasp wrench space")
    return GraspWrenchSpace.build(
        contacts, analyzer.object.center_of_mass, analyzer.gws, analyzer.cone_edges, evaluation.quality.torque_length
    )
