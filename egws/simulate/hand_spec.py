r"""The hand's MuJoCo model: its URDF read again as the hand was loaded, or its Pinocchio model rebuilt body by body.

A URDF hand (:attr:`egws.hand.Hand.source`) is read with the same package folders and the same ``hand_root`` cut as
its Pinocchio model (:meth:`~egws.hand.files.HandSource.urdf_text`) and given to MuJoCo's URDF compiler: one body per
link. Any other hand (an MJCF file, whose Pinocchio model egws completed: defaults, includes, degrees, free joints;
or a model built in memory) is rebuilt from the :class:`~egws.hand.Hand` itself (:func:`spec_from_model`): one body
per Pinocchio body frame, placed as Pinocchio places it at :math:`q = 0`, the joints' axes, limits and inertias,
and every collision geometry object as a MuJoCo primitive or a mesh of its vertices, so that MuJoCo simulates the
very hand egws analysed.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..hand.files import HandSource, package_roots, resolve_mesh
from ..hand.meshes import shape_mesh
from ._mujoco import MjSpec, SimulationError, require_mujoco

if TYPE_CHECKING:
    from ..hand import Hand

__all__ = ["hand_spec", "mujoco_urdf", "pose_matrix", "quaternion", "spec_from_model"]

_COMPILER = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="true"/></mujoco>'

#: Lower bounds MuJoCo puts on a moving body's mass [kg] and principal inertia [kg*m^2] when Pinocchio gives none.
BOUND_MASS = 1e-5
BOUND_INERTIA = 1e-10


def hand_spec(hand: Hand) -> MjSpec:
    """The hand alone as a MuJoCo spec (see the module docstring); its one root body is the hand's root frame.

    Raises
    ------
    SimulationError
        MuJoCo cannot compile the URDF, or a joint or shape of the model has no MuJoCo counterpart.
    InvalidHand
        The URDF cannot be read again as it was loaded (a file changed since).
    """
    mujoco = require_mujoco()
    source = hand.source
    if source is None or source.format != "urdf":
        return spec_from_model(hand.model, hand.geometry)
    try:
        return mujoco.MjSpec.from_string(mujoco_urdf(source))
    except ValueError as exn:
        raise SimulationError(f"MuJoCo cannot compile the hand's URDF {source.path}: {exn}") from exn


def mujoco_urdf(source: HandSource) -> str:
    """The hand's URDF text as loaded (meshes resolved, cut at ``hand_root``), made ready for MuJoCo's compiler.

    Adds the ``<mujoco><compiler/></mujoco>`` element (drop visuals, keep every link a body, balance inertias),
    makes collision names unique (URDFs repeat them across links and MuJoCo would drop the repeats), resolves the
    visual meshes too and drops the visuals whose mesh is nowhere (MuJoCo discards visuals, but reads their files).
    """
    root = ET.fromstring(source.urdf_text())
    roots = package_roots(source.path, source.package_dirs)
    for link in root.iter("link"):
        for i, collision in enumerate(link.findall("collision")):
            collision.set("name", f"{link.get('name')}__collision{i}")
        for visual in link.findall("visual"):
            for mesh in visual.iter("mesh"):
                found = resolve_mesh((mesh.get("filename") or "").strip(), source.path, roots)
                if found is None:
                    link.remove(visual)
                    break
                mesh.set("filename", str(found))
    for old in root.findall("mujoco"):
        root.remove(old)
    root.insert(0, ET.fromstring(_COMPILER))
    return re.sub(r"<\?xml[^>]*\?>", "", ET.tostring(root, encoding="unicode"))


# ------------------------------------------------------------------------------------ from the Pinocchio model


def quaternion(rotation: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, shape (4,)."""
    quat = np.zeros(4)
    require_mujoco().mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).ravel())
    return quat


def pose_matrix(pos: FloatArray, quat: FloatArray) -> FloatArray:
    """The (4, 4) pose of a position [m] (3,) and a unit quaternion (w, x, y, z) (4,)."""
    matrix = np.zeros(9)
    require_mujoco().mju_quat2Mat(matrix, np.asarray(quat, dtype=float))
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = matrix.reshape(3, 3), np.asarray(pos, dtype=float)
    return pose


def _body_frame(model: pin.Model, frame: int) -> int:
    """The body frame at or above ``frame`` (0, the universe, when there is none)."""
    while frame > 0 and model.frames[frame].type != pin.FrameType.BODY:
        frame = model.frames[frame].parentFrame
    return frame


def _joint_axis(model: pin.Model, j: int) -> tuple[str, FloatArray]:
    """``("hinge" | "slide", axis in the joint frame (3,))`` of a one-dof Pinocchio joint.

    Raises
    ------
    SimulationError
        A joint that is not revolute or prismatic with one coordinate (continuous joints have two).
    """
    joint = model.joints[j]
    kind = joint.shortname()
    match = re.fullmatch(r"JointModel(R|P)(X|Y|Z)", kind)
    if match:
        return ("hinge" if match[1] == "R" else "slide"), np.eye(3)["XYZ".index(match[2])]
    if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        return ("hinge" if "Revolute" in kind else "slide"), np.asarray(joint.extract().axis, dtype=float)
    raise SimulationError(
        f"joint {model.names[j]!r} is a {kind}: egws simulate rebuilds revolute and prismatic joints with one "
        "coordinate only"
    )


def _add_inertia(body: object, inertia: pin.Inertia, placement: pin.SE3) -> None:
    """Give ``body`` the joint's inertia (expressed in the joint frame) in its own frame ``placement`` (joint->body)."""
    if inertia.mass <= 0.0:
        return  # MuJoCo then takes it from the body's geoms
    R = placement.rotation
    tensor = R.T @ np.asarray(inertia.inertia) @ R
    body.explicitinertial = True  # type: ignore[attr-defined]
    body.mass = float(inertia.mass)  # type: ignore[attr-defined]
    body.ipos = placement.actInv(np.asarray(inertia.lever))  # type: ignore[attr-defined]
    body.fullinertia = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]  # type: ignore[attr-defined]


def _add_body(spec: MjSpec, model: pin.Model, f: int, bodies: dict[int, object]) -> None:
    """Add body frame ``f`` under its parent body, with the joint between them if there is one."""
    mujoco = require_mujoco()
    frame = model.frames[f]
    parent = _body_frame(model, frame.parentFrame)
    above = model.frames[parent]
    j = frame.parentJoint
    moves = j != above.parentJoint
    if moves and model.parents[j] != above.parentJoint:
        raise SimulationError(f"body {frame.name!r} hangs from joint {model.names[j]!r} by no body frame")
    relative = above.placement.inverse() * (model.jointPlacements[j] * frame.placement if moves else frame.placement)
    body = bodies[parent].add_body(name=frame.name, pos=relative.translation, quat=quaternion(relative.rotation))  # type: ignore[attr-defined]
    bodies[f] = body
    if not moves:
        return
    kind, axis = _joint_axis(model, j)
    types = {"hinge": mujoco.mjtJoint.mjJNT_HINGE, "slide": mujoco.mjtJoint.mjJNT_SLIDE}
    iq = model.idx_qs[j]
    body.add_joint(
        name=model.names[j],
        type=types[kind],
        pos=frame.placement.actInv(np.zeros(3)),
        axis=frame.placement.rotation.T @ axis,
        range=[float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    _add_inertia(body, model.inertias[j], frame.placement)


def _add_geom(spec: MjSpec, body: object, name: str, obj: pin.GeometryObject, placement: pin.SE3) -> None:
    """Add a geometry object to ``body`` at ``placement`` (body->geometry): a primitive, else a mesh of its vertices."""
    mujoco = require_mujoco()
    shape, types = obj.geometry, mujoco.mjtGeom
    geom = body.add_geom(name=name, pos=placement.translation, quat=quaternion(placement.rotation))  # type: ignore[attr-defined]
    if isinstance(shape, coal.Box):
        geom.type, geom.size = types.mjGEOM_BOX, np.asarray(shape.halfSide, dtype=float)
    elif isinstance(shape, coal.Sphere):
        geom.type, geom.size = types.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    elif isinstance(shape, coal.Ellipsoid):
        geom.type, geom.size = types.mjGEOM_ELLIPSOID, np.asarray(shape.radii, dtype=float)
    elif isinstance(shape, coal.Capsule | coal.Cylinder):
        capsule = isinstance(shape, coal.Capsule)
        geom.type = types.mjGEOM_CAPSULE if capsule else types.mjGEOM_CYLINDER
        geom.size = [shape.radius, shape.halfLength, 0.0]
    else:
        mesh = shape_mesh(obj)
        if mesh is None:
            raise SimulationError(f"geometry {obj.name!r} is a {type(shape).__name__}, which MuJoCo cannot collide")
        asset = spec.add_mesh(name=f"{name}_mesh")
        asset.uservert = np.asarray(mesh[0], dtype=float).ravel()
        geom.type, geom.meshname = types.mjGEOM_MESH, asset.name


def spec_from_model(model: pin.Model, geometry: pin.GeometryModel) -> MjSpec:
    r"""A MuJoCo spec of a fixed-base Pinocchio model and its collision geometry, one body per body frame.

    Body frame :math:`f` on joint :math:`j` with parent body frame :math:`p` is placed at
    :math:`{}^{p}T_f = ({}^{J_p}T_p)^{-1}\, {}^{J_p}T_{J_j}\, {}^{J_j}T_f` (the joint placement only when :math:`f`
    is the first body of joint :math:`j`, which then carries the joint, its range and the joint's inertia); a
    geometry object on :math:`f` at :math:`({}^{J_j}T_f)^{-1}\, {}^{J_j}T_g`. With every joint at 0 (Pinocchio's
    identity for revolute and prismatic joints, MuJoCo's ``qpos0``) both models place every body alike.

    Raises
    ------
    SimulationError
        A joint that is not one-coordinate revolute or prismatic, a body frame that cannot be placed, a shape
        MuJoCo cannot collide, or a model with several root bodies.
    """
    mujoco = require_mujoco()
    spec = mujoco.MjSpec()
    spec.modelname = str(model.name) or "hand"
    spec.compiler.boundmass, spec.compiler.boundinertia = BOUND_MASS, BOUND_INERTIA
    bodies: dict[int, object] = {0: spec.worldbody}
    for f in range(1, len(model.frames)):
        if model.frames[f].type == pin.FrameType.BODY:
            _add_body(spec, model, f, bodies)
    if len(list(spec.worldbody.bodies)) != 1:
        raise SimulationError(f"the hand must have one root body, found {[b.name for b in spec.worldbody.bodies]}")
    for k, obj in enumerate(geometry.geometryObjects):
        f = _body_frame(model, obj.parentFrame)
        if model.frames[f].parentJoint != obj.parentJoint:
            on_joint = [b for b in bodies if b and model.frames[b].parentJoint == obj.parentJoint]
            if not on_joint:
                raise SimulationError(f"geometry {obj.name!r} hangs from joint {obj.parentJoint} by no body frame")
            f = on_joint[0]
        placement = model.frames[f].placement.inverse() * obj.placement
        _add_geom(spec, bodies[f], f"{model.frames[f].name}__collision{k}", obj, placement)
    return spec
