r"""The facade: a hand and an object in, closed grasps and their torque-limited quality out.

Pipeline of :meth:`GraspAnalyzer.evaluate`: the closed grasp's contacts -> each contact's Jacobian at its point ->
its force bound :math:`f_{c,\max}` from the joint torque limits (eq. 4, or the coupled finger limits) -> the
extended GWS -> the object's TWS -> ray shooting -> Q [N], the weakest facet and the direction.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .arrays import FloatArray, frozen
from .bounds import PALM_MAX_FORCE, ContactKinematics, ForceBoundLP, contact_kinematics, coupled_limits
from .closing import ClosingScene, Grasp, Preshape
from .contacts import Contact, check_friction
from .exceptions import InvalidInput
from .gravity import GravityResult, gravity_load, gravity_load_nothing
from .gws import ForceLimits, GraspWrenchSpace, check_aggregation
from .hand import Hand, TorqueLimits
from .mesh import MeshLike, ObjectModel, load_object
from .quality import QualityResult, check_cone_edges, check_method, grasp_quality

ForceModel = Literal["paper", "coupled"]
FORCE_MODELS: tuple[str, ...] = ("paper", "coupled")

#: A contact whose force bound is below this [N] cannot push along its normal and is left out of the GWS.
MIN_FORCE = 1e-9


@dataclass(frozen=True)
class EvaluatedContact:
    """A contact of a closed grasp with its force bound, in the object frame.

    Attributes
    ----------
    link
        URDF link name touching the object.
    position
        Contact point on the object surface [m], shape (3,).
    normal
        Inward unit normal, shape (3,).
    max_force
        Largest normal force the joint torque limits allow there [N] (:data:`~egws.bounds.PALM_MAX_FORCE` or the
        analyzer's palm bound for the palm).
    finger
        Name of the finger owning the link, or ``None`` for the palm.
    friction
        Its Coulomb coefficient.
    """

    link: str
    position: FloatArray
    normal: FloatArray
    max_force: float
    finger: str | None
    friction: float = 0.5

    def to_contact(self) -> Contact:
        """The contact as the quality pipeline takes it."""
        return Contact(self.position, self.normal, self.friction, self.max_force, link=self.link)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "link": self.link,
            "position": self.position.tolist(),
            "normal": self.normal.tolist(),
            "max_force": self.max_force,
            "finger": self.finger,
        }


@dataclass(frozen=True)
class GraspQuality:
    """Quality of one closed grasp.

    Attributes
    ----------
    grasp
        The closed grasp (joint positions, palm pose, raw contacts).
    contacts
        The contacts that entered the GWS, with their force bounds.
    quality
        The ray-shooting result (Q, weakest facet, facet forces, epsilon...).
    left_out
        Contacts left out, with why (a link that cannot push along the normal).
    timings
        Seconds per stage: ``jacobians``, ``bounds``, ``quality``, ``total`` (and ``closing`` when known).
    limits
        The shared joint-torque limits of the coupled model (``None`` for the paper's per-contact bounds).
    """

    grasp: Grasp
    contacts: tuple[EvaluatedContact, ...]
    quality: QualityResult
    left_out: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
    limits: ForceLimits | None = None

    @property
    def q(self) -> float:
        """Q [N]."""
        return self.quality.q

    @property
    def force_closure(self) -> bool:
        """Whether the contacts make a force-closure grasp."""
        return self.quality.force_closure

    @property
    def reason(self) -> str | None:
        """Why Q is zero, if it is."""
        return self.grasp.reason if self.grasp.reason and not self.contacts else self.quality.reason


class GraspAnalyzer:
    r"""Close a hand on an object and evaluate the torque-limited quality of the grasp.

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
    gws, cone_edges, method
        As in :func:`~egws.quality.grasp_quality`.
    force_model
        ``"paper"``: one bound :math:`f_{c,\max}` per contact from eq. (4); ``"coupled"``: the contacts of a
        finger share its joint torques (:func:`~egws.bounds.coupled_limits`), solved with exact cones
        (``method`` must then be ``"conic"``).
    palm_max_force
        Structural normal-force bound of palm contacts [N].
    """

    def __init__(
        self,
        hand: Hand,
        mesh: MeshLike,
        friction: float = 0.5,
        torque_limits: TorqueLimits = None,
        gws: str = "l1",
        cone_edges: int = 8,
        method: str = "hull",
        force_model: str = "paper",
        palm_max_force: float = PALM_MAX_FORCE,
    ) -> None:
        if force_model not in FORCE_MODELS:
            raise InvalidInput(f"force_model must be one of {', '.join(FORCE_MODELS)}, got {force_model!r}")
        if force_model == "coupled" and method != "conic":
            raise InvalidInput(f"force_model='coupled' needs method='conic', got method={method!r}")
        if not np.isfinite(palm_max_force) or palm_max_force <= 0:
            raise InvalidInput(f"palm_max_force must be finite and > 0 [N], got {palm_max_force!r}")
        self.hand = hand if torque_limits is None else hand.with_torque_limits(torque_limits)
        self.object: ObjectModel = load_object(mesh)
        self.friction = check_friction(friction)
        self.gws = check_aggregation(gws)
        self.cone_edges = check_cone_edges(cone_edges)
        self.method = check_method(method)
        self.force_model = force_model
        self.palm_max_force = float(palm_max_force)
        self._scene = ClosingScene(self.hand, self.object)
        self._bounds = ForceBoundLP()

    @property
    def scene(self) -> ClosingScene:
        """The closing scene (hand, object and its collision model), built once."""
        return self._scene

    def close(self, preshape: str | Preshape, pose: FloatArray) -> Grasp:
        """Close the hand from ``preshape`` at ``pose``, the palm frame's (4, 4) pose in the object frame."""
        return self._scene.close(preshape, pose)

    def gravity(
        self, evaluation: GraspQuality, mass: float | None = None, direction: FloatArray | None = None
    ) -> GravityResult:
        """Allowable mass of the evaluated grasp under gravity (default direction: -z of the object frame).

        The objects stand upright in their frame (z up), so the world's gravity is :math:`-z` there unless the
        caller says otherwise; see :func:`egws.gravity.gravity_load`. The allowable mass along the direction uses
        the analyzer's model: the pyramid hull, or with ``method="conic"`` the exact cones (and the coupled torque
        limits of a coupled analyzer); the worst direction always comes from the pyramid hull. A grasp without
        usable contacts holds nothing: allowable masses are zero.
        """
        g_hat = np.array([0.0, 0.0, -1.0]) if direction is None else direction
        if not evaluation.contacts:
            return gravity_load_nothing(g_hat, mass)
        method = "conic" if self.method == "conic" else "hull"
        space = grasp_wrench_space(self, evaluation)
        return gravity_load(space, g_hat, mass, method=method, limits=evaluation.limits)

    def evaluate(self, grasp: Grasp) -> GraspQuality:
        """Force bounds of the grasp's contacts, then Q by ray shooting (see the module docstring)."""
        start = time.perf_counter()
        rotation = np.asarray(grasp.base_pose)[:3, :3]
        kinematics: list[ContactKinematics] = []
        evaluated: list[EvaluatedContact] = []
        left_out: list[str] = []
        jacobian_time = bound_time = 0.0
        for raw in grasp.contacts:
            contact = Contact(raw.position, raw.normal, self.friction, 1.0, link=raw.link)
            tick = time.perf_counter()
            # raises InvalidHand for a link that joints of no finger move: the hand model lacks its tip frame
            J = self.hand.contact_jacobian(grasp.q, raw.link, grasp.hand_point(raw))
            finger = self.hand.finger_of(raw.link)
            columns = () if finger is None else finger.v_indices
            kin = contact_kinematics(J, contact, rotation, columns)
            tock = time.perf_counter()
            if finger is None:  # the palm, or a link rigidly attached to it
                bound = self.palm_max_force
            else:
                idx = list(columns)
                bound = self._bounds.max_normal_force(J, kin.normal, self.hand.tau_min[idx], self.hand.tau_max[idx])
            bound_time += time.perf_counter() - tock
            jacobian_time += tock - tick
            if bound <= MIN_FORCE:
                left_out.append(
                    f"{raw.link}: its joints cannot push along the contact normal (f_c,max = {bound:.3g} N)"
                )
                continue
            kinematics.append(kin)
            owner = None if finger is None else finger.name
            evaluated.append(
                EvaluatedContact(
                    raw.link, frozen(contact.position), frozen(contact.normal), bound, owner, self.friction
                )
            )
        tick = time.perf_counter()
        limits = None
        if evaluated:
            if self.force_model == "coupled":
                limits = coupled_limits(kinematics, self.hand.tau_min, self.hand.tau_max, self.palm_max_force)
            quality = grasp_quality(
                self.object,
                [c.to_contact() for c in evaluated],
                gws=self.gws,
                cone_edges=self.cone_edges,
                method=self.method,
                limits=limits,
            )
        else:
            quality = _no_contact_result(self.object, grasp.reason or "no contact that can push", self)
        end = time.perf_counter()
        timings = {"jacobians": jacobian_time, "bounds": bound_time, "quality": end - tick, "total": end - start}
        return GraspQuality(grasp, tuple(evaluated), quality, tuple(left_out), timings, limits)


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


def _no_contact_result(obj: ObjectModel, reason: str, analyzer: GraspAnalyzer) -> QualityResult:
    """Q = 0 for a grasp without usable contacts, with the reason and NaN facet forces."""
    return QualityResult(
        q=0.0,
        force_closure=False,
        reason=f"not force closure: {reason}",
        weakest_facet=None,
        weakest_facets=(),
        weakest_point=None,
        direction=None,
        facet_forces=frozen(np.full(obj.facet_count, np.nan)),
        method=analyzer.method,
        gws=analyzer.gws,
        cone_edges=analyzer.cone_edges,
        epsilon=0.0,
        volume=0.0,
        torque_length=obj.default_torque_length(),
        reference=obj.center_of_mass,
        skipped_facets=obj.skipped_facets,
        timings={"total": 0.0},
    )
