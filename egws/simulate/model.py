r"""The MuJoCo model of a grasp: the hand's URDF welded at the grasp's pose, probes or link geometry, the object.

World = the object frame of egws. The hand's root body is fixed in the world at the grasp's base pose
:math:`T_{OB}` (a weld), every URDF joint gets a position servo whose force is clamped at the hand's torque
limits, and hand-hand collisions are off. The object is a free body with its centre of mass, mass and inertia
(:func:`~egws.simulate.shapes.inertia`) and the convex pieces of :func:`~egws.simulate.shapes.collision_pieces`.
Contacts are either a sphere of radius :math:`r` per egws contact on its link, centred at
:math:`p_i - r\, n_i` so that its surface touches the object at the contact point :math:`p_i` (``"probe"``), or
the URDF's collision geometry (``"geometry"``). Gravity is off: a gravity load is an applied force like a push.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray
from ..hand.urdf import package_dirs
from ..mesh import ObjectModel
from ._mujoco import MjData, MjModel, MjsGeom, MjSpec, SimulationError, require_mujoco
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

_COMPILER = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="true"/></mujoco>'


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


def _package_roots(urdf: Path) -> list[Path]:
    """Where ``package://`` URIs may resolve: the URDF's parent directories, then egws's default package dirs."""
    return [*urdf.parents, *(Path(d) for d in package_dirs(None))]


def _resolve_mesh(filename: str, urdf: Path) -> str:
    """Absolute path of a URDF mesh file (relative to the URDF, or ``package://name/...`` in a package root)."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        package, _, inner = rest.partition("/")
        for root in _package_roots(urdf):
            for candidate in (root / package / inner, root / inner):
                if candidate.is_file():
                    return str(candidate)
        raise SimulationError(f"cannot find the mesh {filename} of the hand's URDF {urdf}")
    path = Path(filename)
    return str(path if path.is_absolute() else urdf.parent / path)


def hand_urdf(path: Path) -> str:
    """The hand's URDF text made ready for MuJoCo's compiler.

    Adds the ``<mujoco><compiler/></mujoco>`` element (drop visuals, keep every link a body, balance inertias),
    makes collision names unique (URDFs repeat them across links and MuJoCo would drop the repeats) and resolves
    mesh paths.
    """
    try:
        root = ET.fromstring(Path(path).read_text())
    except (OSError, ET.ParseError) as exn:
        raise SimulationError(f"cannot read the hand's URDF {path}: {exn}") from exn
    for link in root.iter("link"):
        for i, collision in enumerate(link.iter("collision")):
            collision.set("name", f"{link.get('name')}__collision{i}")
    for mesh in root.iter("mesh"):
        if mesh.get("filename"):
            mesh.set("filename", _resolve_mesh(str(mesh.get("filename")), Path(path)))
    for old in root.findall("mujoco"):
        root.remove(old)
    root.insert(0, ET.fromstring(_COMPILER))
    return re.sub(r"<\?xml[^>]*\?>", "", ET.tostring(root, encoding="unicode"))


def _quat(rotation: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    mujoco = require_mujoco()
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).ravel())
    return quat


def _contact_geom(geom: MjsGeom, friction: float, settings: SimSettings, bits: tuple[int, int]) -> None:
    geom.contype, geom.conaffinity = bits
    geom.condim = settings.condim
    geom.friction = [friction, 0.0, 0.0]
    geom.solref = list(settings.solref)
    geom.solimp = [*settings.solimp, 0.5, 2.0]


def _spec(hand: Hand, grasp: Grasp, settings: SimSettings, friction: float) -> MjSpec:
    mujoco = require_mujoco()
    if hand.urdf_path is None:
        raise SimulationError("egws simulate needs a hand loaded from a URDF file (hand.urdf_path is None)")
    try:
        spec = mujoco.MjSpec.from_string(hand_urdf(Path(hand.urdf_path)))
    except ValueError as exn:
        raise SimulationError(f"MuJoCo cannot compile the hand's URDF: {exn}") from exn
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
        raise SimulationError(f"the hand's URDF must have one root link, MuJoCo found {[b.name for b in roots]}")
    base = np.asarray(grasp.base_pose, dtype=float)
    roots[0].pos, roots[0].quat = base[:3, 3], _quat(base[:3, :3])
    contact_bits = HAND_BITS if settings.contacts == "geometry" else INERT_BITS
    for geom in spec.geoms:
        _contact_geom(geom, friction, settings, contact_bits)
    for joint in spec.joints:
        joint.armature = settings.armature
    for k, name in enumerate(hand.joint_names):
        if spec.joint(name) is None:
            raise SimulationError(f"joint {name!r} of the hand is not in MuJoCo's model of its URDF")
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
        The URDF does not compile, a joint or contact link is missing from MuJoCo's model.
    """
    mujoco = require_mujoco()
    spec = _spec(hand, grasp, settings, friction)
    positions = np.array([c.position for c in contacts], dtype=float).reshape(-1, 3)
    _add_object(spec, obj, settings, friction, positions)
    q = np.asarray(grasp.q, dtype=float)
    if settings.contacts == "probe":  # place the probes with MuJoCo's own kinematics of the grasp configuration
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
            _contact_geom(geom, friction, settings, HAND_BITS)
    model = _compile(spec)
    data = mujoco.MjData(model)
    qpos = _set_q(model, data, hand, q)
    link_geoms = {
        g: model.body(model.geom_bodyid[g]).name
        for g in range(model.ngeom)
        if model.geom_bodyid[g] != model.body(OBJECT_BODY).id and model.geom_bodyid[g] != 0
    }
    object_body = model.body(OBJECT_BODY).id
    probes = (
        tuple(model.geom(f"egws_probe{i}").id for i in range(len(contacts))) if settings.contacts == "probe" else ()
    )
    contact_geoms = probes if probes else tuple(g for g in link_geoms if model.geom_contype[g] == HAND_BITS[0])
    return SimModel(
        model=model,
        object_body=object_body,
        qpos=qpos,
        dofs=np.array([model.joint(name).dofadr[0] for name in hand.joint_names], dtype=int),
        actuators=np.array([model.actuator(f"servo_{name}").id for name in hand.joint_names], dtype=int),
        q=q,
        contact_geoms=contact_geoms,
        link_geoms=link_geoms,
        object_geoms=tuple(g for g in range(model.ngeom) if model.geom_bodyid[g] == object_body),
        probes=probes,
    )


def _compile(spec: MjSpec) -> MjModel:
    try:
        return spec.compile()
    except ValueError as exn:
        raise SimulationError(f"MuJoCo rejected the grasp model: {exn}") from exn
