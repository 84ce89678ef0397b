"""The Hand: a Pinocchio model with its collision geometry, finger chains, joint limits and named preshapes."""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from .fingers import Finger, FingerChains, frame_id
from .joints import JointSpace
from .preshape import FLEXION, Preshape, PreshapeFactory, flexion_preshape
from .state import CachedKinematics
from .torque import TorqueLimits, resolve_torque_limits
from .urdf import load_urdf

__all__ = ["Hand"]


class Hand(CachedKinematics):
    r"""A robot hand: a Pinocchio model, its collision geometry, its fingers, torque limits and preshapes.

    Works for any URDF whose actuated joints have one degree of freedom (revolute, continuous, prismatic).
    "World" is the frame of the URDF's root link (for the Barrett BH8, the mount face ``bh_base_link``).
    Torque model: every actuated joint :math:`j` has its own interval :math:`\tau_{\min,j} \le \tau_j \le
    \tau_{\max,j}` [N*m] (the paper's independent-joint model: a finger maps its joint torques to a contact
    force by :math:`\tau_i = J_i^T f_i`); see :mod:`egws.hand.barrett` for the coupled BH8.

    A hand is not modified by its queries.  Kinematics at a configuration live in a :class:`HandState`
    (:meth:`state`); the methods that take ``q`` (:meth:`frame_pose`, :meth:`contact_jacobian`,
    :meth:`forward`) use one cached state per thread, which :attr:`data` and :attr:`geometry_data` expose.
    A hand pickles (without that cache).

    Parameters
    ----------
    model
        The kinematic model (fixed base).
    geometry
        Its collision geometry.
    torque_limits
        Joint torque limits (:data:`~egws.hand.torque.TorqueLimits`); None: the URDF effort of each joint.
    tip_frames
        Fingertip frames, one finger each.  Default: every link whose name ends in ``_tip`` (or, when there
        is none, every frame whose name does), in model order.
    palm_frame
        The frame the fingers start from (the joints between its parent joint and each tip frame make the
        fingers); its z axis is the approach direction of a closing.  Default: ``"palm"`` when the model has
        that frame, else the URDF's root link.
    urdf_path
        Where the model came from, if from a file.
    name
        Hand name; defaults to the model's name.
    preshapes
        Named preshapes ``{name: factory(hand) -> Preshape}`` this hand knows besides ``"flexion"``.

    Raises
    ------
    InvalidHand
        A joint with several degrees of freedom, no tip frame, a bad finger chain or torque limit.
    LinkNotFound
        The palm or a tip frame is not in the model (the message lists the frames), or a torque-limit dict
        names an unknown joint.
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
        self._name = name if name is not None else str(model.name)
        self._joints = JointSpace(model)
        self._chains = FingerChains(model, palm_frame, tip_frames)
        self._tau_min, self._tau_max = resolve_torque_limits(model, self._joints.ids, self._joints.index, torque_limits)
        self._preshapes = dict(preshapes or {})
        self._preshapes.setdefault(FLEXION, flexion_preshape)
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
        """Load a hand from a URDF file (kinematics and collision geometry, :func:`~egws.hand.urdf.load_urdf`).

        ``package_dirs`` are where ``package://`` URIs resolve (default: example-robot-data's when installed);
        the other arguments are those of :class:`Hand`.

        Raises
        ------
        InvalidHand
            ``URDF file not found: PATH``, an unreadable file or geometry (one line), or as :class:`Hand`.
        LinkNotFound
            As :class:`Hand`.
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

    def _rebuilt(self, torque_limits: TorqueLimits, palm_frame: str, tip_frames: Iterable[str]) -> Hand:
        """A new hand on the same model, geometry, name and preshapes."""
        return Hand(
            self._model,
            self._geometry,
            torque_limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            urdf_path=self._urdf_path,
            name=self._name,
            preshapes=self._preshapes,
        )

    def with_torque_limits(self, torque_limits: TorqueLimits) -> Hand:
        """Return a new hand with other torque limits (None: the URDF effort); the rest is shared."""
        return self._rebuilt(torque_limits, self.palm_frame, [f.tip_frame for f in self.fingers])

    def with_frames(self, *, palm_frame: str | None = None, tip_frames: Iterable[str] | None = None) -> Hand:
        """Return a new hand with another palm frame and/or tip frames, keeping torque limits and preshapes."""
        limits = {
            joint: (float(self._tau_min[k]), float(self._tau_max[k]))
            for joint, k in zip(self.joint_names, (self._model.idx_vs[j] for j in self._joints.ids), strict=True)
        }
        tips = [f.tip_frame for f in self.fingers] if tip_frames is None else tip_frames
        return self._rebuilt(limits, self.palm_frame if palm_frame is None else palm_frame, tips)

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
    def geometry(self) -> pin.GeometryModel:
        """The collision geometry model (do not modify)."""
        return self._geometry

    @property
    def urdf_path(self) -> Path | None:
        """The URDF file the hand was loaded from, if any."""
        return self._urdf_path

    @property
    def palm_frame(self) -> str:
        """Name of the palm frame the fingers start from."""
        return self._chains.palm_frame

    @property
    def fingers(self) -> tuple[Finger, ...]:
        """The fingers, one per tip frame, in tip-frame order."""
        return self._chains.fingers

    @property
    def link_names(self) -> tuple[str, ...]:
        """Every link (body frame) of the model."""
        return self._chains.link_names

    @property
    def joints(self) -> JointSpace:
        """The actuated joints."""
        return self._joints

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in configuration (``q``) order, which is also torque (``v``) order."""
        return self._joints.names

    @property
    def tau_min(self) -> FloatArray:
        """Lower joint torque limits, shape (nv,) [N*m], read-only."""
        return self._tau_min

    @property
    def tau_max(self) -> FloatArray:
        """Upper joint torque limits, shape (nv,) [N*m], read-only."""
        return self._tau_max

    @property
    def q_lower(self) -> FloatArray:
        """Lower joint position limits, shape (nq,) [rad] or [m], read-only."""
        return self._joints.q_lower

    @property
    def q_upper(self) -> FloatArray:
        """Upper joint position limits, shape (nq,) [rad] or [m], read-only."""
        return self._joints.q_upper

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
        fingers = ", ".join(f"{f.name}({f.n_joints})" for f in self.fingers)
        return f"Hand({self._name!r}, nq={self.nq}, fingers=[{fingers}])"

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_local"}  # the per-thread cache is rebuilt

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
            valid = ", ".join(self._preshapes)
            raise InvalidInput(f"unknown preshape {name!r} for hand {self._name!r}; valid names: {valid}")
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

    # ------------------------------------------------------------------------------------ links and frames

    def finger_of(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, None for the palm, links fixed to it and links of no finger.

        Raises LinkNotFound when ``link`` is not a link (for the Barrett, ``bh_base_link``, ``palm`` and
        ``f3_knuckle`` give None).
        """
        return self._chains.finger_of(link)

    def moving_finger(self, link: str) -> Finger | None:
        """Like :meth:`finger_of`, but InvalidHand for a link moved by joints of no finger."""
        return self._chains.moving_finger(link)

    def link_of_geometry(self, geometry: int | str) -> str:
        """Return the link carrying a collision object (index in :attr:`geometry` or name); else LinkNotFound."""
        return self._chains.geometry_link(self._geometry, geometry)

    def frame_id(self, frame: str) -> int:
        """Return a frame's index, a link first; LinkNotFound(kind="frame") listing the frames if absent."""
        return frame_id(self._model, frame)

    def link_frame_id(self, link: str) -> int:
        """Return a link's body-frame index; LinkNotFound(kind="link") listing the links if absent."""
        return self._chains.link_id(link)
