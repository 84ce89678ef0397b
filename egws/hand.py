"""Hand kinematics on Pinocchio: URDF loading, finger chains, torque limits, poses and contact Jacobians."""

from __future__ import annotations

import importlib.metadata
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .arrays import as_vector, frozen
from .exceptions import InvalidHand, InvalidInput, LinkNotFound

__all__ = [
    "ALLEGRO_RIGHT_PALM_FRAME",
    "ALLEGRO_RIGHT_TIP_FRAMES",
    "BARRETT_DISTAL_RATIO",
    "BARRETT_PAPER_GRASPS",
    "BARRETT_SPREAD_PRESHAPES",
    "Finger",
    "Hand",
    "allegro_right_hand",
    "allegro_urdf_path",
    "barrett_coupled_q",
    "barrett_hand",
    "barrett_urdf_path",
    "example_robot_data_dir",
]

#: Tip frames of the right Allegro hand of example-robot-data (index, middle, ring, thumb).
ALLEGRO_RIGHT_TIP_FRAMES: tuple[str, ...] = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")

#: Palm frame of the right Allegro hand of example-robot-data (its root link).
ALLEGRO_RIGHT_PALM_FRAME = "palm_link"

#: Barrett BH8: the distal joint turns this fraction of the proximal angle while the TorqueSwitch is engaged
#: (125:1 proximal versus 375:1 distal gearing on one flexion motor).
BARRETT_DISTAL_RATIO = 1.0 / 3.0

#: Barrett BH8 preshapes: spread angle [rad] of F1 and F2 for each classical preshape.
BARRETT_SPREAD_PRESHAPES: dict[str, float] = {
    "two_opp_one": 0.0,
    "circle": math.pi / 3.0,
    "t_shape": math.pi / 2.0,
    "three_opp_palm": math.pi,
}

#: Grasp types named in the paper (Table 1 and 2) mapped onto :data:`BARRETT_SPREAD_PRESHAPES`.
BARRETT_PAPER_GRASPS: dict[str, str] = {"pinch": "t_shape", "spherical": "circle"}

_TIP_SUFFIX = "_tip"
_BARRETT_URDF = "barrett_bh8.urdf"
_ALLEGRO_RIGHT_URDF = "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"


# ------------------------------------------------------------------------------------------------ data files


def barrett_urdf_path() -> Path:
    """Return the path of the Barrett BH8 URDF shipped with egws.

    The file is looked up first in the package data (``egws/data/urdf/barrett_bh8.urdf``, for a wheel that
    bundles it) and then in the repository's ``urdf/`` directory (source checkout or editable install).

    Returns
    -------
    pathlib.Path
        Absolute path of ``barrett_bh8.urdf``.

    Raises
    ------
    FileNotFoundError
        When neither location holds the file (an installation that ships no URDF).
    """
    here = Path(__file__).resolve().parent
    candidates = (here / "data" / "urdf" / _BARRETT_URDF, here.parent / "urdf" / _BARRETT_URDF)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{_BARRETT_URDF} not found; looked in: {', '.join(map(str, candidates))}")


def example_robot_data_dir() -> Path:
    """Return the package directory of the installed ``example-robot-data`` distribution.

    This is ``<site-packages>/cmeel.prefix/share``, the directory to pass as ``package_dirs`` so that
    ``package://example-robot-data/...`` URIs resolve.

    Returns
    -------
    pathlib.Path
        The ``cmeel.prefix/share`` directory of the distribution.

    Raises
    ------
    FileNotFoundError
        When example-robot-data is not installed or holds no ``example-robot-data`` data directory.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exn:
        raise FileNotFoundError("the example-robot-data distribution is not installed") from exn
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data").is_dir():
        raise FileNotFoundError(f"example-robot-data is installed but {share / 'example-robot-data'} is missing")
    return share


def allegro_urdf_path() -> Path:
    """Return the path of the right Allegro hand URDF of example-robot-data.

    Its meshes use ``package://example-robot-data/...`` URIs: load it with
    ``package_dirs=[example_robot_data_dir()]`` (the default of :meth:`Hand.from_urdf`).

    Returns
    -------
    pathlib.Path
        Path of ``allegro_right_hand.urdf``.

    Raises
    ------
    FileNotFoundError
        When example-robot-data is not installed or the URDF is missing.
    """
    path = example_robot_data_dir() / _ALLEGRO_RIGHT_URDF
    if not path.is_file():
        raise FileNotFoundError(f"Allegro URDF not found at {path}")
    return path


# ------------------------------------------------------------------------------------------------ values


@dataclass(frozen=True)
class Finger:
    """One finger: the kinematic chain from the palm frame to a tip frame.

    Parameters
    ----------
    name
        Finger name: the tip frame's name without its ``_tip`` suffix (``"f1"``, ``"link_3.0"``).
    tip_frame
        Name of the fingertip frame.
    joint_names
        Actuated joints from the palm to the tip, in chain order (palm side first).
    q_indices
        Indices of those joints in the configuration vector ``q`` (nq,), one per joint for 1-coordinate
        joints, two (cos, sin) for unbounded revolute joints.
    v_indices
        Indices of those joints in the velocity / torque vector (nv,), one per joint; these are the columns
        of the hand Jacobian that belong to the finger, in ``joint_names`` order.
    link_names
        Links moved by the finger's joints and by no joint outside the finger (the tip frame's link included).
    """

    name: str
    tip_frame: str
    joint_names: tuple[str, ...]
    q_indices: tuple[int, ...]
    v_indices: tuple[int, ...]
    link_names: tuple[str, ...]

    @property
    def n_joints(self) -> int:
        """Number of actuated joints of the finger (columns of its contact Jacobian)."""
        return len(self.joint_names)


TorqueLimits = float | Mapping[str, float | tuple[float, float]] | Sequence[float] | np.ndarray | None


# ------------------------------------------------------------------------------------------------ the hand


class Hand:
    r"""A robot hand: a Pinocchio model, its collision geometry, its fingers and its joint torque limits.

    Works for any URDF whose actuated joints have one degree of freedom (revolute, continuous, prismatic).
    "World" is the frame of the URDF's root link (for the Barrett BH8, the mount face ``bh_base_link``).

    Torque model.  Every actuated joint :math:`j` has its own interval
    :math:`\tau_{\min,j} \le \tau_j \le \tau_{\max,j}` [N*m] (the paper's independent-joint model: each finger
    maps its joint torques to a contact force by :math:`\tau_i = J_i^T f_i`).  The paper counts three
    independent joints per Barrett finger, nine in all, with :math:`\pm 1` N*m; our Barrett URDF has eight
    joints because finger F3 has no spread joint.  The real BH8 is coupled: four motors, one spread motor
    driving F1 and F2 symmetrically in opposite senses, and one flexion motor per finger whose distal joint
    turns 1/3 of the proximal angle (125:1 versus 375:1 gearing) until the proximal link is blocked, after
    which the TorqueSwitch clutch lets the distal joint keep closing.  egws analyses the independent model;
    :func:`barrett_coupled_q` gives coupled configurations for a closing simulation.

    A ``Hand`` owns one ``pin.Data`` and one ``pin.GeometryData`` that :meth:`forward` and the query methods
    overwrite (:meth:`contact_jacobian` updates ``data`` but not ``geometry_data``): call :meth:`forward`
    before reading them.  It is not thread-safe.  Use :meth:`from_urdf` to build one.

    Parameters
    ----------
    model
        The kinematic model (fixed base).
    geometry
        Its collision geometry.
    torque_limits
        See :meth:`from_urdf`.
    tip_frames
        See :meth:`from_urdf`.
    palm_frame
        See :meth:`from_urdf`.
    urdf_path
        Where the model came from, if from a file.
    name
        Hand name; defaults to the model's name.
    """

    def __init__(
        self,
        model: pin.Model,
        geometry: pin.GeometryModel,
        torque_limits: TorqueLimits = None,
        *,
        tip_frames: Iterable[str] | None = None,
        palm_frame: str = "palm",
        urdf_path: str | Path | None = None,
        name: str | None = None,
    ) -> None:
        self._model = model
        self._geometry = geometry
        self._data = model.createData()
        self._geometry_data = pin.GeometryData(geometry)
        self._urdf_path = None if urdf_path is None else Path(urdf_path)
        self._name = name if name is not None else model.name
        self._jacobian_q: np.ndarray | None = None

        joint_ids = [j for j in range(1, model.njoints) if model.nvs[j] > 0]
        for j in joint_ids:
            if model.nvs[j] != 1:
                raise InvalidHand(
                    f"joint {model.names[j]!r} has {model.nvs[j]} degrees of freedom; "
                    "hand joints must have exactly one (revolute, continuous or prismatic)"
                )
        joint_ids.sort(key=lambda j: model.idx_qs[j])
        self._joint_ids = tuple(joint_ids)
        self._joint_names = tuple(model.names[j] for j in joint_ids)

        self._link_names = tuple(f.name for f in model.frames if f.type == pin.FrameType.BODY)
        self._palm_frame = palm_frame
        palm_id = self._frame_id(palm_frame)
        self._palm_joint = model.frames[palm_id].parentJoint
        self._fingers = self._build_fingers(tip_frames)
        self._finger_of_link = {link: f for f in self._fingers for link in f.link_names}
        self._tau_min, self._tau_max = self._resolve_torque_limits(torque_limits)

        self._q_lower = frozen(model.lowerPositionLimit)
        self._q_upper = frozen(model.upperPositionLimit)

    # ------------------------------------------------------------------------------------ construction

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        torque_limits: TorqueLimits = None,
        *,
        tip_frames: Iterable[str] | None = None,
        palm_frame: str = "palm",
        package_dirs: str | Path | Iterable[str | Path] | None = None,
        name: str | None = None,
    ) -> Hand:
        r"""Load a hand from a URDF file (kinematics and collision geometry).

        Parameters
        ----------
        path
            The URDF file.
        torque_limits
            Joint torque limits [N*m] (N for prismatic joints):

            - ``None``: the URDF ``effort`` of each joint, as :math:`[-e, e]`; it must be finite and > 0.
            - a scalar ``x > 0``: every joint in :math:`[-x, x]`.
            - a dict ``{joint_name: x}`` or ``{joint_name: (tau_min, tau_max)}``: those joints overridden,
              the others keep their URDF effort.
            - an array of shape (nv,): joint ``j`` in :math:`[-x_j, x_j]`, in :attr:`joint_names` order.

            Every final interval must be finite with :math:`\tau_{\min} \le 0 \le \tau_{\max}` and
            :math:`\tau_{\min} < \tau_{\max}`.
        tip_frames
            Fingertip frames, one finger each.  Default: every link whose name ends in ``_tip`` (or, when
            there is none, every frame whose name does), in model order.
        palm_frame
            The frame the fingers start from; the fingers are the joints between its parent joint and each
            tip frame.  The Allegro hand's is ``"palm_link"``.
        package_dirs
            Directories where ``package://`` URIs are resolved.  Default: the example-robot-data package
            directory (:func:`example_robot_data_dir`) when that distribution is installed.
        name
            Hand name; defaults to the URDF robot name.

        Returns
        -------
        Hand
            The loaded hand.

        Raises
        ------
        InvalidHand
            The file is missing or unreadable, its geometry cannot be loaded, it has no tip frame, or a torque
            limit is invalid.
        LinkNotFound
            The palm or a tip frame is not in the model, or a torque-limit dict names an unknown joint.
        """
        path = Path(path)
        if not path.is_file():
            raise InvalidHand(f"URDF file not found: {path}")
        dirs = _package_dirs(package_dirs)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exn:
            raise InvalidHand(f"cannot parse URDF {path}: {exn}") from exn
        try:
            geometry = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
        except (RuntimeError, ValueError, OSError) as exn:
            raise InvalidHand(f"cannot load the collision geometry of {path} (package_dirs={dirs}): {exn}") from exn
        return cls(
            model,
            geometry,
            torque_limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            urdf_path=path,
            name=name,
        )

    def with_torque_limits(self, torque_limits: TorqueLimits) -> Hand:
        """Return a new hand with the same model, geometry and fingers but other torque limits.

        Parameters
        ----------
        torque_limits
            As in :meth:`from_urdf`; ``None`` restores the URDF effort limits.

        Returns
        -------
        Hand
            A new hand sharing this hand's (unmodified) model and geometry.
        """
        return Hand(
            self._model,
            self._geometry,
            torque_limits,
            tip_frames=[f.tip_frame for f in self._fingers],
            palm_frame=self._palm_frame,
            urdf_path=self._urdf_path,
            name=self._name,
        )

    # ------------------------------------------------------------------------------------ properties

    @property
    def name(self) -> str:
        """Hand name."""
        return self._name

    @property
    def model(self) -> pin.Model:
        """The Pinocchio kinematic model (do not modify)."""
        return self._model

    @property
    def data(self) -> pin.Data:
        """The Pinocchio data updated by :meth:`forward` and the query methods."""
        return self._data

    @property
    def geometry(self) -> pin.GeometryModel:
        """The collision geometry model (do not modify)."""
        return self._geometry

    @property
    def geometry_data(self) -> pin.GeometryData:
        """Collision geometry placements (``oMg``), updated by :meth:`forward`."""
        return self._geometry_data

    @property
    def urdf_path(self) -> Path | None:
        """The URDF file the hand was loaded from, if any."""
        return self._urdf_path

    @property
    def palm_frame(self) -> str:
        """Name of the palm frame the fingers start from."""
        return self._palm_frame

    @property
    def nq(self) -> int:
        """Size of the configuration vector ``q``."""
        return int(self._model.nq)

    @property
    def nv(self) -> int:
        """Number of actuated joints (size of velocity and torque vectors)."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in configuration (``q``) order, which is also torque (``v``) order."""
        return self._joint_names

    @property
    def link_names(self) -> tuple[str, ...]:
        """Every link (body frame) of the model."""
        return self._link_names

    @property
    def fingers(self) -> tuple[Finger, ...]:
        """The fingers, one per tip frame, in tip-frame order."""
        return self._fingers

    @property
    def tau_min(self) -> np.ndarray:
        """Lower joint torque limits, shape (nv,) [N*m], read-only."""
        return self._tau_min

    @property
    def tau_max(self) -> np.ndarray:
        """Upper joint torque limits, shape (nv,) [N*m], read-only."""
        return self._tau_max

    @property
    def q_lower(self) -> np.ndarray:
        """Lower joint position limits, shape (nq,) [rad] or [m], read-only."""
        return self._q_lower

    @property
    def q_upper(self) -> np.ndarray:
        """Upper joint position limits, shape (nq,) [rad] or [m], read-only."""
        return self._q_upper

    def __repr__(self) -> str:
        fingers = ", ".join(f"{f.name}({f.n_joints})" for f in self._fingers)
        return f"Hand({self._name!r}, nq={self.nq}, fingers=[{fingers}])"

    # ------------------------------------------------------------------------------------ configurations

    def neutral(self) -> np.ndarray:
        """Return the configuration with every joint at zero, clipped into its position limits.

        Returns
        -------
        numpy.ndarray
            Configuration, shape (nq,) [rad].
        """
        q = np.array(pin.neutral(self._model), dtype=float)
        for j in self._joint_ids:
            if self._model.nqs[j] == 1:
                i = self._model.idx_qs[j]
                q[i] = min(max(q[i], self._q_lower[i]), self._q_upper[i])
        return q

    def q_from_dict(self, values: Mapping[str, float]) -> np.ndarray:
        """Build a configuration from joint values; joints not named stay at :meth:`neutral`.

        Parameters
        ----------
        values
            ``{joint_name: value}`` with angles [rad] (lengths [m] for prismatic joints).  Values are not
            clipped into the joint limits.

        Returns
        -------
        numpy.ndarray
            Configuration, shape (nq,).

        Raises
        ------
        LinkNotFound
            A name is not an actuated joint (``kind="joint"``).
        InvalidInput
            A value is not a finite number.
        """
        q = self.neutral()
        for joint, value in values.items():
            j = self._joint_id(joint)
            x = float(value)
            if not math.isfinite(x):
                raise InvalidInput(f"value of joint {joint!r} must be finite, got {x}")
            i = self._model.idx_qs[j]
            if self._model.nqs[j] == 1:
                q[i] = x
            else:  # unbounded revolute joint stored as (cos, sin)
                q[i : i + 2] = (math.cos(x), math.sin(x))
        return q

    def q_to_dict(self, q: np.ndarray | Sequence[float]) -> dict[str, float]:
        """Return ``{joint_name: value}`` for a configuration.

        Parameters
        ----------
        q
            Configuration, shape (nq,).

        Returns
        -------
        dict
            Joint values in :attr:`joint_names` order [rad] (or [m]).
        """
        q = self._check_q(q)
        out: dict[str, float] = {}
        for j, joint in zip(self._joint_ids, self._joint_names, strict=True):
            i = self._model.idx_qs[j]
            out[joint] = float(q[i]) if self._model.nqs[j] == 1 else math.atan2(q[i + 1], q[i])
        return out

    def joints_outside_limits(self, q: np.ndarray | Sequence[float], tol: float = 1e-12) -> tuple[str, ...]:
        """Return the joints whose value in ``q`` lies outside their position limits.

        Parameters
        ----------
        q
            Configuration, shape (nq,).
        tol
            Allowed excess beyond a limit [rad] (or [m]).

        Returns
        -------
        tuple of str
            Joint names in :attr:`joint_names` order; empty when ``q`` is within limits.
        """
        q = self._check_q(q)
        outside = []
        for j, joint in zip(self._joint_ids, self._joint_names, strict=True):
            i = self._model.idx_qs[j]
            if self._model.nqs[j] == 1 and not (self._q_lower[i] - tol <= q[i] <= self._q_upper[i] + tol):
                outside.append(joint)
        return tuple(outside)

    # ------------------------------------------------------------------------------------ kinematics

    def forward(self, q: np.ndarray | Sequence[float]) -> None:
        """Update joint, frame and collision-geometry placements for configuration ``q``.

        After this call ``hand.data.oMf`` and ``hand.geometry_data.oMg`` hold world placements.

        Parameters
        ----------
        q
            Configuration, shape (nq,), finite.

        Raises
        ------
        InvalidInput
            ``q`` has the wrong shape or is not finite.
        """
        q = self._check_q(q)
        pin.forwardKinematics(self._model, self._data, q)
        pin.updateFramePlacements(self._model, self._data)
        pin.updateGeometryPlacements(self._model, self._data, self._geometry, self._geometry_data)
        self._jacobian_q = None  # forwardKinematics overwrote the data of the last Jacobian

    def frame_pose(self, frame: str, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Return the world pose of a frame at configuration ``q``.

        Parameters
        ----------
        frame
            Any frame of the model (link, joint, fixed joint); a link is preferred when names clash.
        q
            Configuration, shape (nq,).

        Returns
        -------
        numpy.ndarray
            Homogeneous transform, shape (4, 4), translation in [m].

        Raises
        ------
        LinkNotFound
            ``frame`` is not in the model (``kind="frame"``).
        """
        fid = self._frame_id(frame)
        self.forward(q)
        return np.array(self._data.oMf[fid].homogeneous)

    def finger_of(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, or None when no finger does.

        None is returned for the palm and every link rigidly attached to it (for the Barrett hand:
        ``bh_base_link``, ``palm`` and ``f3_knuckle``), and for links moved by joints of no finger.

        Parameters
        ----------
        link
            A link name.

        Returns
        -------
        Finger or None
            The owning finger.

        Raises
        ------
        LinkNotFound
            ``link`` is not a link of the model.
        """
        self._link_id(link)
        return self._finger_of_link.get(link)

    def link_of_geometry(self, geometry: int | str) -> str:
        """Return the link that carries a collision object.

        Parameters
        ----------
        geometry
            Index in :attr:`geometry` or name of the collision object.

        Returns
        -------
        str
            The link name.

        Raises
        ------
        LinkNotFound
            No collision object has that index or name (``kind="geometry"``).
        """
        names = [g.name for g in self._geometry.geometryObjects]
        if isinstance(geometry, str):
            if geometry not in names:
                raise LinkNotFound(geometry, names, kind="geometry")
            index = names.index(geometry)
        else:
            index = int(geometry)
            if not 0 <= index < len(names):
                raise LinkNotFound(str(geometry), map(str, range(len(names))), kind="geometry")
        return self._model.frames[self._geometry.geometryObjects[index].parentFrame].name

    def contact_jacobian(
        self, q: np.ndarray | Sequence[float], link: str, point: np.ndarray | Sequence[float]
    ) -> np.ndarray:
        r"""Return the translational Jacobian of a point rigidly attached to a link, for its finger's joints.

        With :math:`o` the origin of the link frame, :math:`J_v` and :math:`J_\omega` the linear and angular
        rows of the link frame's Jacobian in world-aligned axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``), the
        velocity of the attached point :math:`p` is :math:`\dot p = J_v \dot q + \omega \times (p - o)`, so

        .. math:: J_p = J_v - [p - o]_\times J_\omega,

        where :math:`[a]_\times` is the skew matrix with :math:`[a]_\times b = a \times b`.  Only the columns
        of the owning finger are returned, in its :attr:`Finger.joint_names` order, so that the finger's
        joint torques balancing a contact force :math:`f` [N] are :math:`\tau = J_p^T f` [N*m].

        Parameters
        ----------
        q
            Configuration, shape (nq,).
        link
            The link the point moves with.
        point
            The point in world coordinates, shape (3,) [m].

        Returns
        -------
        numpy.ndarray
            Shape (3, n) with n the number of joints of the finger that owns ``link`` ([m/rad]); shape (3, 0)
            for the palm and links rigidly attached to it.

        Raises
        ------
        LinkNotFound
            ``link`` is not a link of the model.
        InvalidHand
            ``link`` is moved by joints that belong to no finger (add its tip frame).
        InvalidInput
            ``q`` or ``point`` has the wrong shape or is not finite.
        """
        fid = self._link_id(link)
        p = as_vector(point, "point", 3, error=InvalidInput)
        finger = self._finger_of_link.get(link)
        if finger is None:
            joint = self._model.frames[fid].parentJoint
            if joint not in self._model.supports[self._palm_joint]:
                raise InvalidHand(
                    f"link {link!r} is moved by joint {self._model.names[joint]!r} of no finger; "
                    f"fingers end at {[f.tip_frame for f in self._fingers]}"
                )
            return np.zeros((3, 0))
        q = self._check_q(q)
        if self._jacobian_q is None or not np.array_equal(q, self._jacobian_q):
            pin.computeJointJacobians(self._model, self._data, q)
            pin.updateFramePlacements(self._model, self._data)
            self._jacobian_q = q.copy()
        J = pin.getFrameJacobian(self._model, self._data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        cols = list(finger.v_indices)
        J_v, J_w = J[:3, cols], J[3:, cols]
        r = p - self._data.oMf[fid].translation
        return J_v - np.cross(r, J_w, axis=0)

    # ------------------------------------------------------------------------------------ internals

    def _frame_id(self, frame: str) -> int:
        """Return a frame index by name, a link (body frame) first; LinkNotFound(kind="frame") if absent."""
        if self._model.existFrame(frame, pin.FrameType.BODY):
            return int(self._model.getFrameId(frame, pin.FrameType.BODY))
        if self._model.existFrame(frame):
            return int(self._model.getFrameId(frame))
        raise LinkNotFound(frame, {f.name for f in self._model.frames}, kind="frame")

    def _link_id(self, link: str) -> int:
        """Return the body-frame index of a link; LinkNotFound(kind="link") listing the links if absent."""
        if not self._model.existFrame(link, pin.FrameType.BODY):
            raise LinkNotFound(link, self._link_names, kind="link")
        return int(self._model.getFrameId(link, pin.FrameType.BODY))

    def _joint_id(self, joint: str) -> int:
        """Return the index of an actuated joint; LinkNotFound(kind="joint") listing the joints if absent."""
        if joint not in self._joint_names:
            raise LinkNotFound(joint, self._joint_names, kind="joint")
        return int(self._model.getJointId(joint))

    def _check_q(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Validate a configuration: a finite float array of shape (nq,)."""
        return as_vector(q, "q", self.nq, error=InvalidInput)

    def _build_fingers(self, tip_frames: Iterable[str] | None) -> tuple[Finger, ...]:
        """Build the finger chains from the palm's parent joint to each tip frame."""
        model = self._model
        if tip_frames is None:
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name.endswith(_TIP_SUFFIX)]
            names = links or list(dict.fromkeys(f.name for f in model.frames if f.name.endswith(_TIP_SUFFIX)))
            if not names:
                raise InvalidHand(
                    f"no frame name ends in {_TIP_SUFFIX!r}; pass tip_frames=[...]; frames: "
                    + ", ".join(f.name for f in model.frames)
                )
        else:
            names = list(tip_frames)
            if not names:
                raise InvalidHand("tip_frames is empty; a hand needs at least one fingertip frame")
        palm_support = set(model.supports[self._palm_joint])
        fingers: list[Finger] = []
        owner: dict[int, str] = {}
        for tip in names:
            tip_joint = model.frames[self._frame_id(tip)].parentJoint
            support = list(model.supports[tip_joint])
            if self._palm_joint not in support:
                raise InvalidHand(f"tip frame {tip!r} is not downstream of the palm frame {self._palm_frame!r}")
            joints = [j for j in support if j not in palm_support and model.nvs[j] > 0]
            if not joints:
                raise InvalidHand(f"tip frame {tip!r} is rigidly attached to the palm: its finger has no joint")
            for j in joints:
                if j in owner:
                    raise InvalidHand(
                        f"tip frames {owner[j]!r} and {tip!r} share joint {model.names[j]!r}; "
                        "egws needs fingers with disjoint joint chains"
                    )
                owner[j] = tip
            q_idx: list[int] = []
            for j in joints:
                q_idx.extend(range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]))
            moved = set(joints)
            finger_links = tuple(
                f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint in moved
            )
            fingers.append(
                Finger(
                    name=tip.removesuffix(_TIP_SUFFIX),
                    tip_frame=tip,
                    joint_names=tuple(model.names[j] for j in joints),
                    q_indices=tuple(q_idx),
                    v_indices=tuple(int(model.idx_vs[j]) for j in joints),
                    link_names=finger_links,
                )
            )
        return tuple(fingers)

    def _resolve_torque_limits(self, torque_limits: TorqueLimits) -> tuple[np.ndarray, np.ndarray]:
        """Build the torque intervals (nv,) from the URDF effort and an override; validate each joint."""
        nv = self.nv
        effort = np.asarray(self._model.effortLimit, dtype=float).reshape(-1)
        lo, hi = -effort.copy(), effort.copy()
        source = ["URDF effort"] * nv
        if torque_limits is None:
            pass
        elif isinstance(torque_limits, Mapping):
            for joint, value in torque_limits.items():
                k = int(self._model.idx_vs[self._joint_id(joint)])
                lo[k], hi[k] = _interval(value, f"torque limit of joint {joint!r}")
                source[k] = "torque_limits"
        elif np.ndim(torque_limits) == 0:
            x = float(torque_limits)  # type: ignore[arg-type]
            if not (math.isfinite(x) and x > 0):
                raise InvalidHand(f"scalar torque limit must be finite and > 0, got {x}")
            lo[:], hi[:] = -x, x
            source = ["torque_limits"] * nv
        else:
            arr = np.asarray(torque_limits, dtype=float)
            if arr.shape != (nv,):
                raise InvalidHand(f"torque_limits array must have shape ({nv},), got {arr.shape}")
            lo, hi = -arr, arr.copy()
            source = ["torque_limits"] * nv
        for j in self._joint_ids:
            k = int(self._model.idx_vs[j])
            if not (np.isfinite(lo[k]) and np.isfinite(hi[k]) and lo[k] <= 0.0 <= hi[k] and lo[k] < hi[k]):
                hint = "; pass torque_limits to override it" if source[k] == "URDF effort" else ""
                raise InvalidHand(
                    f"joint {self._model.names[j]!r}: {source[k]} gives torque interval [{lo[k]}, {hi[k]}]; "
                    f"it must be finite with tau_min <= 0 <= tau_max and tau_min < tau_max "
                    f"(an effort limit must be finite and > 0){hint}"
                )
        return frozen(lo), frozen(hi)


# ------------------------------------------------------------------------------------------------ loaders


def barrett_hand(torque_limits: TorqueLimits = None) -> Hand:
    """Load the Barrett BH8 of egws (:func:`barrett_urdf_path`); its URDF effort is 1 N*m on every joint.

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`.

    Returns
    -------
    Hand
        Fingers ``f1``, ``f2`` (spread, proximal, distal) and ``f3`` (proximal, distal); palm frame ``palm``.
    """
    return Hand.from_urdf(barrett_urdf_path(), torque_limits, palm_frame="palm", package_dirs=[])


def allegro_right_hand(torque_limits: TorqueLimits = None) -> Hand:
    """Load the right Allegro hand of example-robot-data (16 joints, URDF effort 15 N*m).

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`.

    Returns
    -------
    Hand
        Four fingers ending at :data:`ALLEGRO_RIGHT_TIP_FRAMES`; palm frame ``palm_link``.
    """
    return Hand.from_urdf(
        allegro_urdf_path(),
        torque_limits,
        tip_frames=ALLEGRO_RIGHT_TIP_FRAMES,
        palm_frame=ALLEGRO_RIGHT_PALM_FRAME,
        package_dirs=[example_robot_data_dir()],
    )


def barrett_coupled_q(
    hand: Hand,
    spread: float,
    proximal: np.ndarray | Sequence[float],
    distal: np.ndarray | Sequence[float] | None = None,
) -> np.ndarray:
    r"""Return a Barrett BH8 configuration that obeys the real hand's coupling.

    F1 and F2 share the spread motor: ``f1_spread = f2_spread = spread`` (the URDF axes turn them in opposite
    senses).  Each flexion motor drives its proximal joint and, through the TorqueSwitch, the distal joint at
    :data:`BARRETT_DISTAL_RATIO` of the proximal angle:

    .. math:: \theta_{k,\mathrm{distal}} = \theta_{k,\mathrm{proximal}} / 3 \quad (k = 1, 2, 3)

    unless ``distal`` is given, as after the proximal link of a finger is blocked and its distal joint keeps
    closing alone.

    Parameters
    ----------
    hand
        A hand with the Barrett joint names (``f1_spread``, ..., ``f3_distal``).
    spread
        Spread angle of F1 and F2 [rad], in [0, pi]; see :data:`BARRETT_SPREAD_PRESHAPES`.
    proximal
        Proximal angles of F1, F2, F3, shape (3,) [rad].
    distal
        Distal angles of F1, F2, F3, shape (3,) [rad]; default ``proximal / 3``.

    Returns
    -------
    numpy.ndarray
        Configuration, shape (nq,) [rad].

    Raises
    ------
    InvalidInput
        Wrong shapes, non-finite values, or a value outside the joint limits.
    LinkNotFound
        ``hand`` lacks a Barrett joint name.
    """
    s = float(spread)
    prox = as_vector(proximal, "proximal", 3, error=InvalidInput)
    dist = prox * BARRETT_DISTAL_RATIO if distal is None else as_vector(distal, "distal", 3, error=InvalidInput)
    values = {"f1_spread": s, "f2_spread": s}
    for k in range(3):
        values[f"f{k + 1}_proximal"] = float(prox[k])
        values[f"f{k + 1}_distal"] = float(dist[k])
    q = hand.q_from_dict(values)
    outside = hand.joints_outside_limits(q)
    if outside:
        raise InvalidInput(f"Barrett joint values outside their limits: {list(outside)}")
    return q


# ------------------------------------------------------------------------------------------------ helpers


def _interval(value: float | tuple[float, float], what: str) -> tuple[float, float]:
    """Read a torque override as (tau_min, tau_max); a scalar x > 0 means (-x, x)."""
    if np.ndim(value) == 0:
        x = float(value)  # type: ignore[arg-type]
        if not (math.isfinite(x) and x > 0):
            raise InvalidHand(f"{what} must be finite and > 0, got {x}")
        return -x, x
    pair = np.asarray(value, dtype=float)
    if pair.shape != (2,):
        raise InvalidHand(f"{what} must be a scalar or (tau_min, tau_max), got shape {pair.shape}")
    return float(pair[0]), float(pair[1])


def _package_dirs(package_dirs: str | Path | Iterable[str | Path] | None) -> list[str]:
    """Normalise package directories to strings; default: example-robot-data's, when installed."""
    if package_dirs is None:
        try:
            return [str(example_robot_data_dir())]
        except FileNotFoundError:
            return []
    if isinstance(package_dirs, str | Path):
        return [str(package_dirs)]
    return [str(d) for d in package_dirs]
