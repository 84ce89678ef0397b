"""The Hand: a Pinocchio model with its collision geometry, finger chains, joint limits and named preshapes."""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..exceptions import InvalidHand, InvalidInput, LinkNotFound
from .fingers import Finger, build_fingers, default_palm_frame, frame_id, link_id
from .joints import JointSpace
from .preshape import FLEXION, Preshape, PreshapeFactory, flexion_preshape
from .state import HandState
from .torque import TorqueLimits, resolve_torque_limits
from .urdf import load_urdf

__all__ = ["Hand"]


class Hand:
    r"""A robot hand: a Pinocchio model, its collision geometry, its fingers, torque limits and preshapes.

    Works for any URDF whose actuated joints have one degree of freedom (revolute, continuous, prismatic).
    "World" is the frame of the URDF's root link (for the Barrett BH8, the mount face ``bh_base_link``).
    Torque model: every actuated joint :math:`j` has its own interval :math:`\tau_{\min,j} \le \tau_j \le
    \tau_{\max,j}` [N*m] (the paper's independent-joint model: a finger maps its joint torques to a contact
    force by :math:`\tau_i = J_i^T f_i`); see :mod:`egws.hand.barrett` for the coupled BH8.

    A hand is not modified by its queries.  Kinematics at a configuration live in a :class:`HandState`
    (:meth:`state`); the methods that take ``q`` (:meth:`frame_pose`, :meth:`contact_jacobian`,
    :meth:`forward`) use one cached state per thread, which :attr:`data` and :attr:`geometry_data` expose.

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
    preshapes
        Named preshapes ``{name: factory(hand) -> Preshape}`` this hand knows besides ``"flexion"``.
    """

    def __init__(
        self,
        model: pin.Model,
        geometry: pin.GeometryModel,
        torque_limits: TorqueLimits = None,
        *,
        tip_frames: Iterable[str] | None = None,
        palm_frame: str | None = None,
        urdf_path: str | Path | None = None,
        name: str | None = None,
        preshapes: Mapping[str, PreshapeFactory] | None = None,
    ) -> None:
        self._model = model
        self._geometry = geometry
        self._urdf_path = None if urdf_path is None else Path(urdf_path)
        self._name = name if name is not None else model.name
        self._joints = JointSpace(model)
        self._link_names = tuple(f.name for f in model.frames if f.type == pin.FrameType.BODY)
        self._palm_frame = default_palm_frame(model) if palm_frame is None else palm_frame
        self._palm_joint = model.frames[frame_id(model, self._palm_frame)].parentJoint
        self._fingers = build_fingers(model, self._palm_frame, tip_frames)
        self._finger_of_link = {link: f for f in self._fingers for link in f.link_names}
        self._tau_min, self._tau_max = resolve_torque_limits(model, self._joints.ids, self._joints.index, torque_limits)
        shapes = dict(preshapes or {})
        shapes.setdefault(FLEXION, flexion_preshape)
        self._preshapes = shapes
        self._local = threading.local()

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        torque_limits: TorqueLimits = None,
        *,
        tip_frames: Iterable[str] | None = None,
        palm_frame: str | None = None,
        package_dirs: str | Path | Iterable[str | Path] | None = None,
        name: str | None = None,
        preshapes: Mapping[str, PreshapeFactory] | None = None,
    ) -> Hand:
        r"""Load a hand from a URDF file (kinematics and collision geometry).

        Parameters
        ----------
        path
            The URDF file.
        torque_limits
            Joint torque limits [N*m] (N for prismatic joints): ``None``, the URDF ``effort`` :math:`e` of
            each joint as :math:`[-e, e]` (finite and > 0); a scalar ``x > 0``, every joint in :math:`[-x, x]`;
            a dict ``{joint_name: x}`` or ``{joint_name: (tau_min, tau_max)}``, those joints overridden; an
            array (nv,), joint ``j`` in :math:`[-x_j, x_j]` in :attr:`joint_names` order.  Every interval must
            be finite with :math:`\tau_{\min} \le 0 \le \tau_{\max}` and :math:`\tau_{\min} < \tau_{\max}`.
        tip_frames
            Fingertip frames, one finger each.  Default: every link whose name ends in ``_tip`` (or, when
            there is none, every frame whose name does), in model order.
        palm_frame
            The frame the fingers start from (the joints between its parent joint and each tip frame make the
            fingers).  Default: ``"palm"`` when the model has it, else the URDF's root link.
        package_dirs
            Directories where ``package://`` URIs are resolved; default: example-robot-data's when installed.
        name
            Hand name; defaults to the URDF robot name.
        preshapes
            Named preshapes besides ``"flexion"`` (see :meth:`preshape`).

        Returns
        -------
        Hand
            The loaded hand.

        Raises
        ------
        InvalidHand
            ``URDF file not found: PATH``, an unreadable file or geometry, no tip frame, a bad torque limit.
        LinkNotFound
            The palm or a tip frame is not in the model (the message lists the frames), or a torque-limit
            dict names an unknown joint.
        """
        model, geometry = load_urdf(path, package_dirs)
        return cls(
            model,
            geometry,
            torque_limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            urdf_path=path,
            name=name,
            preshapes=preshapes,
        )

    def with_torque_limits(self, torque_limits: TorqueLimits) -> Hand:
        """Return a new hand with the same model, geometry, fingers and preshapes but other torque limits.

        ``torque_limits`` is read as in :meth:`from_urdf`; ``None`` restores the URDF effort limits.
        """
        return Hand(
            self._model,
            self._geometry,
            torque_limits,
            tip_frames=[f.tip_frame for f in self._fingers],
            palm_frame=self._palm_frame,
            urdf_path=self._urdf_path,
            name=self._name,
            preshapes=self._preshapes,
        )

    def with_frames(self, *, palm_frame: str | None = None, tip_frames: Iterable[str] | None = None) -> Hand:
        """Return a new hand with another palm frame and/or tip frames, keeping torque limits and preshapes.

        Raises
        ------
        LinkNotFound
            A frame is not in the model (the message lists the frames).
        """
        limits = {
            name: (float(self._tau_min[k]), float(self._tau_max[k]))
            for name, k in zip(self.joint_names, (self._model.idx_vs[j] for j in self._joints.ids), strict=True)
        }
        return Hand(
            self._model,
            self._geometry,
            limits,
            tip_frames=[f.tip_frame for f in self._fingers] if tip_frames is None else tip_frames,
            palm_frame=self._palm_frame if palm_frame is None else palm_frame,
            urdf_path=self._urdf_path,
            name=self._name,
            preshapes=self._preshapes,
        )

    # ------------------------------------------------------------------------------------ properties

    name = property(lambda self: self._name, doc="Hand name.")
    model = property(lambda self: self._model, doc="The Pinocchio kinematic model (do not modify).")
    geometry = property(lambda self: self._geometry, doc="The collision geometry model (do not modify).")
    urdf_path = property(lambda self: self._urdf_path, doc="The URDF file the hand was loaded from, if any.")
    palm_frame = property(lambda self: self._palm_frame, doc="Name of the palm frame the fingers start from.")
    joints = property(lambda self: self._joints, doc="The actuated joints (:class:`JointSpace`).")
    joint_names = property(lambda self: self._joints.names, doc="Actuated joints in ``q`` (and ``v``) order.")
    link_names = property(lambda self: self._link_names, doc="Every link (body frame) of the model.")
    fingers = property(lambda self: self._fingers, doc="The fingers, one per tip frame, in tip-frame order.")
    tau_min = property(lambda self: self._tau_min, doc="Lower joint torque limits (nv,) [N*m], read-only.")
    tau_max = property(lambda self: self._tau_max, doc="Upper joint torque limits (nv,) [N*m], read-only.")
    q_lower = property(lambda self: self._joints.q_lower, doc="Lower position limits (nq,) [rad], read-only.")
    q_upper = property(lambda self: self._joints.q_upper, doc="Upper position limits (nq,) [rad], read-only.")

    @property
    def nq(self) -> int:
        """Size of the configuration vector ``q``."""
        return int(self._model.nq)

    @property
    def nv(self) -> int:
        """Number of actuated joints (size of velocity and torque vectors)."""
        return int(self._model.nv)

    @property
    def preshape_names(self) -> tuple[str, ...]:
        """Names :meth:`preshape` accepts (``"flexion"`` for every hand)."""
        return tuple(self._preshapes)

    def __repr__(self) -> str:
        fingers = ", ".join(f"{f.name}({f.n_joints})" for f in self._fingers)
        return f"Hand({self._name!r}, nq={self.nq}, fingers=[{fingers}])"

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_local"]  # the per-thread kinematic cache is rebuilt on demand
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    # ------------------------------------------------------------------------------------ preshapes

    def preshape(self, name: str) -> Preshape:
        """Return this hand's preshape of a name (one of :attr:`preshape_names`).

        Raises
        ------
        InvalidInput
            Unknown name; the message lists the hand's preshapes.
        """
        factory = self._preshapes.get(name) if isinstance(name, str) else None
        if factory is None:
            raise InvalidInput(
                f"unknown preshape {name!r} for hand {self._name!r}; valid names: {', '.join(self._preshapes)}"
            )
        return factory(self)

    # ------------------------------------------------------------------------------------ configurations

    def neutral(self) -> np.ndarray:
        """Return every joint at zero, clipped into its limits, shape (nq,) [rad] (:meth:`JointSpace.neutral`)."""
        return self._joints.neutral()

    def q_from_dict(self, values: Mapping[str, float]) -> np.ndarray:
        """Return a configuration (nq,) from ``{joint: value}`` [rad], unclipped (:meth:`JointSpace.q_from_dict`)."""
        return self._joints.q_from_dict(values)

    def q_to_dict(self, q: np.ndarray | Sequence[float]) -> dict[str, float]:
        """Return ``{joint: value}`` [rad] of a configuration (nq,) in :attr:`joint_names` order."""
        return self._joints.q_to_dict(q)

    def joints_outside_limits(self, q: np.ndarray | Sequence[float], tol: float = 1e-12) -> tuple[str, ...]:
        """Return the joints of ``q`` more than ``tol`` [rad] outside their position limits (joint order)."""
        return self._joints.outside_limits(q, tol)

    # ------------------------------------------------------------------------------------ kinematics

    def state(self, q: np.ndarray | Sequence[float] | None = None) -> HandState:
        """Return a new :class:`HandState` of this hand at ``q`` (default :meth:`neutral`), owned by the caller."""
        return HandState(self, q)

    def _cached_state(self, q: np.ndarray | Sequence[float] | None = None) -> HandState:
        """Return this thread's cached state, moved to ``q`` when given."""
        state: HandState | None = getattr(self._local, "state", None)
        if state is None:
            state = self._local.state = HandState(self, q)
        elif q is not None:
            state.update(q)
        return state

    @property
    def data(self) -> pin.Data:
        """Pinocchio data of this thread's cached state (placements at the last ``q`` given to the hand)."""
        return self._cached_state().data

    @property
    def geometry_data(self) -> pin.GeometryData:
        """Collision placements (``oMg``) of this thread's cached state, at the last ``q`` given to the hand."""
        return self._cached_state().geometry_data

    def forward(self, q: np.ndarray | Sequence[float]) -> None:
        """Move this thread's cached state to ``q``: :attr:`data` and :attr:`geometry_data` then hold it.

        Raises
        ------
        InvalidInput
            ``q`` has the wrong shape or is not finite.
        """
        self._cached_state(q).geometry_data  # noqa: B018 - computes the placements

    def frame_pose(self, frame: str, q: np.ndarray | Sequence[float]) -> FloatArray:
        """Return the world pose (4, 4) [m] of a frame at ``q`` (see :meth:`HandState.frame_pose`)."""
        self.frame_id(frame)
        return self._cached_state(q).frame_pose(frame)

    def contact_jacobian(
        self, q: np.ndarray | Sequence[float], link: str, point: np.ndarray | Sequence[float]
    ) -> FloatArray:
        """Return the (3, n) [m/rad] Jacobian of a point on ``link`` at ``q`` (:meth:`HandState.contact_jacobian`)."""
        self.link_frame_id(link)
        return self._cached_state(q).contact_jacobian(link, point)

    # ------------------------------------------------------------------------------------ links and frames

    def finger_of(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, or None when no finger does.

        None is returned for the palm and every link rigidly attached to it (for the Barrett hand:
        ``bh_base_link``, ``palm`` and ``f3_knuckle``), and for links moved by joints of no finger.

        Raises
        ------
        LinkNotFound
            ``link`` is not a link of the model.
        """
        self.link_frame_id(link)
        return self._finger_of_link.get(link)

    def moving_finger(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, None for a link rigidly attached to the palm.

        Raises
        ------
        LinkNotFound
            ``link`` is not a link of the model.
        InvalidHand
            ``link`` is moved by joints of no finger (its contacts cannot be bounded: add its tip frame).
        """
        finger = self.finger_of(link)
        if finger is None:
            joint = self._model.frames[self.link_frame_id(link)].parentJoint
            if joint not in self._model.supports[self._palm_joint]:
                raise InvalidHand(
                    f"link {link!r} is moved by joint {self._model.names[joint]!r} of no finger; "
                    f"fingers end at {[f.tip_frame for f in self._fingers]}"
                )
        return finger

    def link_of_geometry(self, geometry: int | str) -> str:
        """Return the link that carries a collision object, given its index in :attr:`geometry` or its name.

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
        return str(self._model.frames[self._geometry.geometryObjects[index].parentFrame].name)

    def frame_id(self, frame: str) -> int:
        """Return a frame's index, a link first; LinkNotFound(kind="frame") listing the frames if absent."""
        return frame_id(self._model, frame)

    def link_frame_id(self, link: str) -> int:
        """Return a link's body-frame index; LinkNotFound(kind="link") listing the links if absent."""
        return link_id(self._model, link, self._link_names)
