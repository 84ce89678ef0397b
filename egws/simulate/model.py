r"""The MuJoCo model of a grasp: the hand welded at the grasp's pose, probes or link geometry, the object.

World = the object frame of egws. The hand (:func:`~egws.simulate.hand_spec.hand_spec`: its URDF as loaded,
or its Pinocchio model rebuilt) has its root body fixed in the world at the grasp's base pose :math:`T_{OB}` (a
weld) times the root's own placement in the hand's world, every hand joint gets a position servo whose force is
clamped at the hand's torque limits, and hand-hand collisions are off. The object is a free body with its centre of
mass, mass and inertia (:func:`~egws.simulate.shapes.inertia`) and the convex pieces of
:func:`~egws.simulate.shapes.collision_pieces`.
Contacts are either a sphere of radius :math:`r` per egws contact on its link, centred at
:math:`p_i - r\, n_i` so that its surface touches the object at the contact point :math:`p_i` (``"probe"``), or
the hand's collision geometry (``"geometry"``). Gravity is off: a gravity load is an applied force like a push.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray
from ..mesh import ObjectModel
from ._mujoco import MjData, MjModel, MjsGeom, MjSpec, SimulationError, require_mujoco
from .hand_spec import hand_spec, pose_matrix, quaternion
from .settings import SimSettings
from .shapes import collision_pieces, hull_volume, inertia

if TYPE_CHECKING:
    from ..closing import Grasp
    from ..contacts import Contact
    from ..hand import Hand

#: Name of the object's body in the MuJoCo model.
OBJECT_BODY = "egws_object"

#: Collision bits: the object collides with the hand's contact geoms, the hand's geoms not with each other.
OBJECT_BITS = (1, 1)
HAND_BITS = (2, 1)

#: Hand geoms that touch nothing in probe mode (kept for the distance check; contype 0 and conaffinity 0 would
#: make MuJoCo's ``discardvisual`` drop them as visual geoms).
INERT_BITS = (4, 0)

#: MuJoCo's contact priority of the probes: above the object's (0), so that a probe's own friction is its contact's
#: (:meth:`egws.simulate.servo.Simulator.set_probe_friction`); with equal friction the contact is the same.
PROBE_PRIORITY = 1


@dataclass(frozen=True)
class SimModel:
    """A compiled grasp model and the indices the simulation needs.

    Attributes
    ----------
    model
        The ``mujoco.MjModel``.
    object_body
        Body id of the object.
    qpos, dofs
        qpos address and dof address of each hand joint, in the hand's joint order, shape (nv,) each.
    actuators
        Actuator id of each hand joint's servo, shape (nv,).
    q
        The grasp's joint positions [rad], shape (nv,).
    contact_geoms
        Geom ids of the hand that collide with the object (the probes, or the link geometry).
    link_geoms
        Geom id -> link name of every hand collision geom (probes included).
    object_geoms
        Geom ids of the object's pieces.
    probes
        Geom id of each egws contact's probe (probe mode), in the contacts' order; empty otherwise.
    """

    model: MjModel
    object_body: int
    qpos: np.ndarray
    dofs: np.ndarray
    actuators: np.ndarray
    q: FloatArray
    contact_geoms: tuple[int, ...]
    link_geoms: dict[int, str]
    object_geoms: tuple[int, ...]
    probes: tuple[int, ...]


def _contact_geom(geom: MjsGeom, friction: float, settings: SimSettings, bits: tuple[int, int]) -> None:
    geom.contype, geom.conaffinity = bits
    geom.condim = settings.condim
    geom.friction = [friction, 0.0, 0.0]
    geom.solref = list(settings.solref)
    geom.solimp = [*settings.solimp, 0.5, 2.0]


def _spec(hand: Hand, grasp: Grasp, settings: SimSettings, friction: float) -> MjSpec:
    mujoco = require_mujoco()
    spec = hand_spec(hand)
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = (
        mujoco.mjtCone.mjCONE_ELLIPTIC if settings.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    )
    spec.option.noslip_iterations = settings.noslip_iterations
    spec.option.tolerance = settings.solver_tolerance
    spec.option.gravity = [0.0, 0.0, 0.0]
    roots = list(spec.worldbody.bodies)
    if len(roots) != 1:
        raise SimulationError(f"the hand must have one root body, MuJoCo found {[b.name for b in roots]}")
    placed = np.asarray(grasp.base_pose, dtype=float) @ pose_matrix(roots[0].pos, roots[0].quat)
    roots[0].pos, roots[0].quat = placed[:3, 3], quaternion(placed[:3, :3])
    contact_bits = HAND_BITS if settings.contacts == "geometry" else INERT_BITS
    for geom in spec.geoms:
        _contact_geom(geom, friction, settings, contact_bits)
    for joint in spec.joints:
        joint.armature = settings.armature
    for k, name in enumerate(hand.joint_names):
        if spec.joint(name) is None:
            raise SimulationError(f"joint {name!r} of the hand is not in MuJoCo's model of the hand")
        actuator = spec.add_actuator(name=f"servo_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=settings.kp, kv=settings.kv)
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [float(hand.tau_min[k]), float(hand.tau_max[k])]
    return spec


def _add_object(spec: MjSpec, obj: ObjectModel, settings: SimSettings, friction: float, near: FloatArray) -> None:
    body = spec.worldbody.add_body(name=OBJECT_BODY)
    body.add_freejoint()
    body.explicitinertial = True
    body.mass = settings.object_mass
    body.ipos = np.asarray(obj.center_of_mass)
    tensor = inertia(obj, settings.object_mass)
    body.fullinertia = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
    radius = settings.piece_radius if settings.contacts == "probe" else np.inf
    pieces = [p for p in collision_pieces(obj, settings.shell_thickness, near, radius) if hull_volume(p) > 1e-15]
    if not pieces:
        raise SimulationError("the object has no collision piece near the contacts")
    for k, points in enumerate(pieces):
        mesh = spec.add_mesh(name=f"egws_piece{k}")
        mesh.uservert = np.asarray(points, dtype=float).ravel()
        geom = body.add_geom(name=f"egws_piece{k}", meshname=mesh.name)
        geom.type = require_mujoco().mjtGeom.mjGEOM_MESH
        geom.mass = 0.0
        _contact_geom(geom, friction, settings, OBJECT_BITS)


def _set_q(model: MjModel, data: MjData, hand: Hand, q: FloatArray) -> np.ndarray:
    qpos = np.array([model.joint(name).qposadr[0] for name in hand.joint_names], dtype=int)
    data.qpos[qpos] = q
    return qpos


def _add_probes(
    spec: MjSpec,
    hand: Hand,
    q: FloatArray,
    contacts: Sequence[Contact],
    friction: float,
    settings: SimSettings,
) -> None:
    r"""Add a probe per contact: a sphere of radius :math:`r` on its link, centred at :math:`p_i - r\, n_i`.

    The link's frame is MuJoCo's own kinematics at the grasp configuration ``q``. A probe has priority over the
    object (:data:`PROBE_PRIORITY`), so its contact takes the probe's friction.
    """
    mujoco = require_mujoco()
    model = _compile(spec)
    data = mujoco.MjData(model)
    _set_q(model, data, hand, q)
    mujoco.mj_kinematics(model, data)
    for i, contact in enumerate(contacts):
        body = spec.body(contact.link)
        if body is None:
            raise SimulationError(f"contact link {contact.link!r} is not a body of MuJoCo's model")
        centre = np.asarray(contact.position) - settings.probe_radius * np.asarray(contact.normal)
        bid = model.body(contact.link).id
        local = data.xmat[bid].reshape(3, 3).T @ (centre - data.xpos[bid])
        geom = body.add_geom(name=f"egws_probe{i}", pos=local, size=[settings.probe_radius, 0, 0])
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.mass = 0.0
        geom.priority = PROBE_PRIORITY
        _contact_geom(geom, friction, settings, HAND_BITS)


def _sim_model(model: MjModel, hand: Hand, q: FloatArray, n_probes: int) -> SimModel:
    """The compiled model with the indices of the hand's joints, servos, geoms and ``n_probes`` probes."""
    object_body = model.body(OBJECT_BODY).id
    link_geoms = {
        g: model.body(model.geom_bodyid[g]).name
        for g in range(model.ngeom)
        if model.geom_bodyid[g] not in (object_body, 0)
    }
    probes = tuple(model.geom(f"egws_probe{i}").id for i in range(n_probes))
    contact_geoms = probes if probes else tuple(g for g in link_geoms if model.geom_contype[g] == HAND_BITS[0])
    return SimModel(
        model=model,
        object_body=object_body,
        qpos=_set_q(model, require_mujoco().MjData(model), hand, q),
        dofs=np.array([model.joint(name).dofadr[0] for name in hand.joint_names], dtype=int),
        actuators=np.array([model.actuator(f"servo_{name}").id for name in hand.joint_names], dtype=int),
        q=q,
        contact_geoms=contact_geoms,
        link_geoms=link_geoms,
        object_geoms=tuple(g for g in range(model.ngeom) if model.geom_bodyid[g] == object_body),
        probes=probes,
    )


def build_model(
    hand: Hand,
    grasp: Grasp,
    obj: ObjectModel,
    contacts: Sequence[Contact],
    friction: float,
    settings: SimSettings,
) -> SimModel:
    """Compile the MuJoCo model of a closed grasp (see the module docstring).

    Parameters
    ----------
    hand, grasp
        The :class:`egws.Hand` and the closed :class:`egws.Grasp`.
    obj
        The object, in its own frame (= MuJoCo's world at the start).
    contacts
        The egws contacts (link, position [m], inward normal), where the probes go.
    friction
        Coulomb coefficient of every contact.
    settings
        The simulation settings.

    Raises
    ------
    SimulationError
        The hand does not compile, a joint or contact link is missing from MuJoCo's model.
    """
    spec = _spec(hand, grasp, settings, friction)
    positions = np.array([c.position for c in contacts], dtype=float).reshape(-1, 3)
    _add_object(spec, obj, settings, friction, positions)
    q = np.asarray(grasp.q, dtype=float)
    probe = settings.contacts == "probe"
    if probe:
        _add_probes(spec, hand, q, contacts, friction, settings)
    return _sim_model(_compile(spec), hand, q, len(contacts) if probe else 0)


def _compile(spec: MjSpec) -> MjModel:
    try:
        return spec.compile()
    except ValueError as exn:
        raise SimulationError(f"MuJoCo rejected the grasp model: {exn}") from exn
