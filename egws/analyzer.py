r"""The facade: a hand and an object in, closed grasps and their torque-limited quality out.

Pipeline of :meth:`GraspAnalyzer.grasp`: a palm pose (given, or found along an approach direction) -> the
closing (:class:`~egws.closing.ClosingScene`) -> each contact's Jacobian at its point -> its force bound
:math:`f_{c,\max}` from the joint torque limits (eq. 4 in closed form, the LP reference, or the coupled finger
limits) -> the extended GWS -> the object's TWS -> ray shooting -> Q [N], the weakest facet and the direction.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from .arrays import FloatArray
from .bounds import PALM_MAX_FORCE
from .closing import ClosingScene, Grasp, Preshape
from .closing.poses import check_pose, shifted
from .contacts import check_friction
from .evaluation import FORCE_BOUNDS, EvaluatedContact, GraspQuality, bound_contacts, no_contact_result
from .exceptions import InvalidInput
from .gravity import GravityResult, gravity_load, gravity_load_nothing
from .gws import GraspWrenchSpace, check_aggregation
from .hand import Hand, TorqueLimits
from .hand.transmission import TORQUE_MODELS
from .mesh import MeshLike, ObjectModel, load_object
from .quality import check_cone_edges, check_method, grasp_quality
from .tolerances import TOL
from .validation import check_choice, positive_scalar

__all__ = [
    "DEFAULT_METHOD",
    "FORCE_MODELS",
    "MIN_FORCE",
    "EvaluatedContact",
    "GraspAnalyzer",
    "GraspQuality",
    "grasp_wrench_space",
]

#: The backend each force model is solved with unless ``method`` says otherwise: the coupled joint-torque limits
#: need the exact cones (the only backend that takes :class:`~egws.limits.ForceLimits`).
DEFAULT_METHOD: dict[str, str] = {"paper": "hull", "coupled": "conic"}

#: The force models (the keys of :data:`DEFAULT_METHOD`).
FORCE_MODELS: tuple[str, ...] = tuple(DEFAULT_METHOD)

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
    friction
        Coulomb coefficient of every contact.
    torque_limits
        Override of the hand's joint torque limits [N*m]: a scalar (every joint in :math:`[-x, x]`; the paper
        uses 1), a mapping per joint, or an array; ``None`` keeps the hand's.
    gws, cone_edges
        As in :func:`~egws.quality.grasp_quality` (the pyramid of the paper's model and of epsilon and volume).
    method
        The backend (:func:`~egws.quality.grasp_quality`); default :data:`DEFAULT_METHOD` of the force model.
    force_model
        ``"coupled"`` (default): the contacts of a finger share its joint torques
        (:func:`~egws.limits.coupled_limits`), with exact friction cones: the force a real hand resists (a MuJoCo
        check agrees within +-25 % on about 90 % of loads, docs/physics.md). ``"paper"``: one bound
        :math:`f_{c,\max}` per contact from eq. (4) (the paper's model; ``method`` ``"hull"`` by default).
    palm_max_force
        Structural normal-force bound of palm contacts [N].
    bounds
        How eq. (4) is solved (a key of :data:`egws.evaluation.FORCE_BOUNDS`): ``"closed_form"``
        :math:`\sum_j \max(c_j \tau_{\min,j}, c_j \tau_{\max,j})` (default) or ``"lp"``, the cvxpy reference.
    patches
        Evaluate the grasp's patch contacts (:attr:`~egws.closing.Grasp.patches`: the corners or ends of each
        link's touching region) instead of one closest point per link. Default: ``True`` for ``"coupled"``,
        where a link's patch contacts share its finger's joint torques, and ``False`` for ``"paper"``, whose
        per-contact bounds of eq. (4) would let every corner of a patch use the full torques at once.
    torque_model
        Where the coupled model's torque limits sit (a key of :data:`egws.hand.transmission.TORQUE_MODELS`):
        ``"joints"`` (default, the paper's +-1 N*m per joint) or ``"motors"`` (the hand's motors through its
        transmission, e.g. the BH8's four motors; docs/motors.md).
    """

    def __init__(
        self,
        hand: Hand,
        mesh: MeshLike,
        friction: float = 0.5,
        torque_limits: TorqueLimits = None,
        gws: str = "l1",
        cone_edges: int = 8,
        method: str | None = None,
        force_model: str = "coupled",
        palm_max_force: float = PALM_MAX_FORCE,
        bounds: str = "closed_form",
        patches: bool | None = None,
        torque_model: str = "joints",
    ) -> None:
        check_choice(force_model, "force_model", FORCE_MODELS)
        method = DEFAULT_METHOD[force_model] if method is None else method
        if force_model == "coupled" and method != "conic":
            raise InvalidInput(f"force_model='coupled' needs method='conic', got method={method!r}")
        self.torque_model = check_choice(torque_model, "torque_model", TORQUE_MODELS)
        if torque_model != "joints" and force_model != "coupled":
            raise InvalidInput(f"torque_model={torque_model!r} needs force_model='coupled', got {force_model!r}")
        self.palm_max_force = positive_scalar(palm_max_force, "palm_max_force", unit="N")
        self.hand = hand if torque_limits is None else hand.with_torque_limits(torque_limits)
        self.object: ObjectModel = load_object(mesh)
        self.friction = check_friction(friction)
        self.gws = check_aggregation(gws)
        self.cone_edges = check_cone_edges(cone_edges)
        self.method = check_method(method)
        self.force_model = force_model
        self.patches = force_model == "coupled" if patches is None else bool(patches)
        self.bounds = check_choice(bounds, "bounds", FORCE_BOUNDS)
        self._scene = ClosingScene(self.hand, self.object)
        self._bound = FORCE_BOUNDS[self.bounds]()
        self._state = self.hand.state()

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
        bounded = bound_contacts(self._state, evaluated, self.friction, self.palm_max_force, self._bound)
        tick = time.perf_counter()
        limits = None
        if bounded.contacts:
            if self.force_model == "coupled":
                limits = TORQUE_MODELS[self.torque_model](self.hand, bounded.kinematics, self.palm_max_force)
            quality = grasp_quality(
                self.object,
                [c.to_contact() for c in bounded.contacts],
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

    def _check_object(self, grasp: Grasp) -> None:
        """Refuse a grasp closed on another object than this analyzer's (a grasp without a key passes)."""
        theirs, ours = grasp.object_key, self._scene.object_key
        if theirs is None or theirs == ours:
            return
        same_words = str(theirs) == str(ours)
        a = f"{theirs} [{theirs.digest}]" if same_words else str(theirs)
        b = f"{ours} [{ours.digest}]" if same_words else str(ours)
        raise InvalidInput(f"grasp was closed on {a} but this analyzer evaluates {b}")


def grasp_wrench_space(analyzer: GraspAnalyzer, evaluation: GraspQuality) -> GraspWrenchSpace:
    """The linearised GWS of an evaluated grasp (its pyramids, aggregation, torque scaling) about the centre of mass.

    It is the one its quality was computed on, with the hull already built; the analyzer's settings rebuild it
    only for a result that does not carry it.
    """
    if evaluation.quality.space is not None:
        return evaluation.quality.space
    contacts = tuple(c.to_contact() for c in evaluation.contacts)
    if not contacts:
        raise InvalidInput("the grasp has no contact that can push: there is no grasp wrench space")
    return GraspWrenchSpace.build(
        contacts, analyzer.object.center_of_mass, analyzer.gws, analyzer.cone_edges, evaluation.quality.torque_length
    )
