"""The Hand: a Pinocchio model with its collision geometry, finger chains, joint limits and named preshapes."""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray
from ..exceptions import InvalidHand, InvalidInput
from .axis import approach_rotation, check_palm_axis
from .close import CLOSE, close_preshape
from .files import HandSource
from .fingers import Finger, FingerChains
from .joints import JointSpace
from .lookups import LinkLookups
from .palm import PalmApproach
from .preshape import FLEXION, Preshape, PreshapeFactory, flexion_preshape
from .state import CachedKinematics
from .torque import TorqueLimits, resolve_torque_limits
from .urdf import load_urdf
from .urdf import package_dirs as _package_dirs

__all__ = ["Hand"]


class Hand(CachedKinematics, PalmApproach, LinkLookups):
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
        fingers).  Default: ``"palm"`` when the model has that frame, else the URDF's root link.
    palm_axis
        The direction out of the palm in the palm frame, ``"+x"``, ``"-x"``, ..., ``"-z"``: the approach direction
        of a closing (:mod:`egws.hand.axis`); default ``"+z"`` (the palm frame's z, as egws always took it); None infers
        it from the fingers (:func:`~egws.hand.axis.infer_palm_axis`, what :func:`~egws.hand.load_hand` does for a
        hand file); :attr:`palm_axis_inferred` says which.
    urdf_path
        Where the model came from, if from a file (a URDF with the default package folders, or an MJCF file by its
        suffix); ``source`` says more.
    source
        The file and the settings that made the model (:class:`~egws.hand.files.HandSource`), which the MuJoCo model
        and the viewer read again; default from ``urdf_path``.
    name
        Hand name; defaults to the model's name.
    preshapes
        Named preshapes ``{name: factory(hand) -> Preshape}`` this hand knows besides ``"flexion"`` and
        ``"close"`` (:func:`~egws.hand.close.close_preshape`), which every hand knows.
    default_preshapes
        The preshapes a planner samples when told none (:attr:`default_preshapes`); default: the named
        ``preshapes`` and ``"flexion"`` when there are named ones (the shipped hands), else ``"close"``.

    Raises
    ------
    InvalidHand
        A joint with several degrees of freedom, no tip frame, a bad finger chain, torque limit or palm axis, or
        a palm axis that cannot be inferred.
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
        palm_axis: str | None = "+z",
        default_preshapes: Sequence[str] | None = None,
        source: HandSource | None = None,
    ) -> None:
        self._model = model
        self._geometry = geometry
        if source is None and urdf_path is not None:
            source = HandSource.of_file(urdf_path, _package_dirs(None))
        self._source = source
        self._name = name if name is not None else str(model.name)
        self._joints = JointSpace(model)
        self._chains = FingerChains(model, palm_frame, tip_frames)
        self._tau_min, self._tau_max = resolve_torque_limits(model, self._joints.ids, self._joints.index, torque_limits)
        self._preshapes = dict(preshapes or {})
        named = tuple(self._preshapes)
        self._preshapes.setdefault(FLEXION, flexion_preshape)
        self._preshapes.setdefault(CLOSE, close_preshape)
        self._defaults = self._default_names(named, default_preshapes)
        self._axis_inferred = palm_axis is None
        self._palm_axis = self._inferred_axis() if palm_axis is None else check_palm_axis(palm_axis)
        self._approach = approach_rotation(self._palm_axis)
        self._local = threading.local()

    def _default_names(self, named: tuple[str, ...], given: Sequence[str] | None) -> tuple[str, ...]:
        """The default preshapes: ``given``, checked, or the named ones and flexion, or ``"close"``."""
        if given is None:
            return (*named, *(() if FLEXION in named else (FLEXION,))) if named else (CLOSE,)
        names = tuple(given)
        unknown = [n for n in names if n not in self._preshapes]
        if unknown or not names:
            raise InvalidHand(
                f"default_preshapes {list(names)} must be preshapes of the hand: {', '.join(self._preshapes)}"
            )
        return names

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
        hand_root: str | None = None,
        palm_axis: str | None = "+z",
        default_preshapes: Sequence[str] | None = None,
    ) -> Hand:
        """Load a hand from a URDF file (kinematics and collision geometry, :func:`~egws.hand.urdf.load_urdf`).

        ``package_dirs`` are searched first for ``package://`` URIs (default: example-robot-data's when
        installed), then the URDF's folder and its parents; other mesh names are relative to the URDF.
        ``hand_root`` is the link the hand hangs from: only its subtree is loaded (an arm or a body above it is
        dropped).  The other arguments are those of :class:`Hand`.

        Raises
        ------
        InvalidHand
            ``URDF file not found: PATH``, an unreadable file, a mesh not found (the message says where it
            looked and what to pass), or as :class:`Hand`.
        LinkNotFound
            ``hand_root`` is not a link, or as :class:`Hand`.
        """
        model, geometry = load_urdf(path, package_dirs, hand_root)
        return cls(
            model,
            geometry,
            torque_limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            source=HandSource(Path(path), "urdf", tuple(_package_dirs(package_dirs)), hand_root),
            name=name,
            preshapes=preshapes,
            palm_axis=palm_axis,
            default_preshapes=default_preshapes,
        )

    @classmethod
    def from_mjcf(
        cls,
        path: str | Path,
        torque_limits: TorqueLimits = None,
        *,
        tip_frames: Iterable[str] | None = None,
        palm_frame: str | None = None,
        hand_root: str | None = None,
        palm_axis: str | None = None,
        name: str | None = None,
    ) -> Hand:
        """Load a hand from an MJCF (MuJoCo XML) file: :func:`~egws.hand.mjcf.load_mjcf`.

        Torque limits come from the file's actuators (:func:`~egws.hand.mjcf.actuator_limits`); ``torque_limits``
        overrides them (a value for every joint, or a dict for some).  ``hand_root`` is the body the hand hangs
        from.  Tip frames default to the sites and bodies whose names end in ``_tip``.

        Raises
        ------
        InvalidHand
            An unreadable file, a coupling egws does not model (tendon, equality constraint) without explicit
            limits for its joints, a joint no actuator bounds, or as :class:`Hand`.
        """
        from .mjcf import load_mjcf

        model, geometry, limits = load_mjcf(path, torque_limits, hand_root)
        return cls(
            model,
            geometry,
            limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            source=HandSource(Path(path), "mjcf", (), hand_root),
            name=name,
            palm_axis=palm_axis,
        )

    def _rebuilt(
        self, torque_limits: TorqueLimits, palm_frame: str, tip_frames: Iterable[str], axis: str | None
    ) -> Hand:
        """A new hand on the same model, geometry, name and preshapes; palm axis ``axis`` (None: inferred)."""
        return Hand(
            self._model,
            self._geometry,
            torque_limits,
            tip_frames=tip_frames,
            palm_frame=palm_frame,
            source=self._source,
            name=self._name,
            preshapes=self._preshapes,
            palm_axis=axis,
            default_preshapes=self._defaults,
        )

    def _limits_dict(self) -> dict[str, tuple[float, float]]:
        """``{joint: (tau_min, tau_max)}`` of every actuated joint [N*m]."""
        return {
            joint: (float(self._tau_min[k]), float(self._tau_max[k]))
            for joint, k in zip(self.joint_names, (self._model.idx_vs[j] for j in self._joints.ids), strict=True)
        }

    def _given_axis(self) -> str | None:
        """The palm axis to keep in a rebuilt hand: the given one, None (infer again) for an inferred one."""
        return None if self._axis_inferred else self._palm_axis

    def with_torque_limits(self, torque_limits: TorqueLimits) -> Hand:
        """Return a new hand with other torque limits (None: the URDF effort); the rest is shared."""
        return self._rebuilt(torque_limits, self.palm_frame, [f.tip_frame for f in self.fingers], self._given_axis())

    def with_frames(
        self,
        *,
        palm_frame: str | None = None,
        tip_frames: Iterable[str] | None = None,
        palm_axis: str | None = None,
    ) -> Hand:
        """Return a new hand with another palm frame, tip frames and/or palm axis, keeping limits and preshapes.

        A new palm frame without a ``palm_axis`` infers the axis again (:func:`~egws.hand.axis.infer_palm_axis`).
        """
        tips = [f.tip_frame for f in self.fingers] if tip_frames is None else tip_frames
        axis = palm_axis if palm_axis is not None else (None if palm_frame is not None else self._given_axis())
        return self._rebuilt(self._limits_dict(), self.palm_frame if palm_frame is None else palm_frame, tips, axis)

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
        """The hand file (URDF or MJCF) the hand was loaded from, if any (:attr:`source` says how)."""
        return None if self._source is None else self._source.path

    @property
    def source(self) -> HandSource | None:
        """The file and settings that made the model (package folders, ``hand_root``), None for a model in memory."""
        return self._source

    @property
    def palm_frame(self) -> str:
        """Name of the palm frame the fingers start from."""
        return self._chains.palm_frame

    @property
    def default_preshapes(self) -> tuple[str, ...]:
        """The preshapes a planner samples when told none: ones that close the hand."""
        return self._defaults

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
