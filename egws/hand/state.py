r"""The kinematic state of a hand at one configuration: placements and Jacobians computed once, on first use."""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
import pinocchio as pin

from ..arrays import FloatArray, frozen, skew
from ..exceptions import InvalidInput
from ..validation import as_vector

if TYPE_CHECKING:
    from .model import Hand

__all__ = ["CachedKinematics", "HandState"]

_KINEMATICS, _FRAMES, _JACOBIANS, _GEOMETRY = 1, 2, 4, 8


class HandState:
    r"""Forward kinematics of a hand at a configuration :math:`q`, computed lazily and at most once.

    A state owns its ``pin.Data`` and ``pin.GeometryData``.  Each query computes what it needs the first time
    and reuses it until :meth:`update` sets another configuration: joint placements (forward kinematics),
    frame placements (:meth:`frame_pose`), joint Jacobians (:meth:`contact_jacobian`) and collision-geometry
    placements (:attr:`geometry_placements`).  Build one with :meth:`egws.hand.Hand.state`; a state is not
    shared between threads (make one per thread).  The arrays it returns are copies (:attr:`q` is read-only);
    :attr:`data`, :attr:`geometry_data` and :attr:`geometry_placements` are its own and change at the next
    :meth:`update`.

    Parameters
    ----------
    hand
        The hand (read, never modified).
    q
        Configuration, shape (nq,); default :meth:`Hand.neutral`.

    Raises
    ------
    InvalidInput
        ``q`` has the wrong shape or is not finite.
    """

    def __init__(self, hand: Hand, q: np.ndarray | Sequence[float] | None = None) -> None:
        self._hand = hand
        self._model = hand.model
        self._data = hand.model.createData()
        self._geometry_data: pin.GeometryData | None = None
        self._shape = (hand.nq,)
        self._q: FloatArray = frozen(np.zeros(0))
        self._key = b""
        self._done = 0
        self.update(hand.neutral() if q is None else q)

    def update(self, q: np.ndarray | Sequence[float]) -> HandState:
        """Set a new configuration; everything is recomputed on the next query (nothing if ``q`` is unchanged).

        Parameters
        ----------
        q
            Configuration, shape (nq,), finite.

        Returns
        -------
        HandState
            ``self``, for chaining.

        Raises
        ------
        InvalidInput
            ``q`` has the wrong shape or is not finite.
        """
        arr = q if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self._shape else None
        if arr is not None and self._done and arr.tobytes() == self._key:
            return self
        if arr is None or not math.isfinite(arr @ arr):  # the fast path skips as_vector for a finite float array
            arr = as_vector(q, "q", self._shape[0], error=InvalidInput)
        else:
            arr = arr.copy()
        arr.setflags(write=False)
        self._q, self._key = arr, arr.tobytes()
        self._done = 0
        return self

    # ------------------------------------------------------------------------------------ properties

    @property
    def hand(self) -> Hand:
        """The hand."""
        return self._hand

    @property
    def q(self) -> FloatArray:
        """The configuration, shape (nq,) [rad] (or [m] for prismatic joints), read-only."""
        return self._q

    @property
    def data(self) -> pin.Data:
        """Pinocchio data with joint (``oMi``) and frame (``oMf``) placements for :attr:`q` (do not modify)."""
        self._ensure(_FRAMES)
        return self._data

    @property
    def geometry_data(self) -> pin.GeometryData:
        """Collision-geometry data with the placements ``oMg`` for :attr:`q` (do not modify)."""
        self._ensure(_GEOMETRY)
        assert self._geometry_data is not None
        return self._geometry_data

    @property
    def geometry_placements(self) -> Sequence[pin.SE3]:
        """World placement (``pin.SE3``) of each collision object, in :attr:`Hand.geometry` order."""
        return self.geometry_data.oMg

    # ------------------------------------------------------------------------------------ queries

    def frame_pose(self, frame: str) -> FloatArray:
        """Return the world pose of a frame (link, joint or fixed joint; a link when names clash).

        Parameters
        ----------
        frame
            Frame name.

        Returns
        -------
        numpy.ndarray
            Homogeneous transform, shape (4, 4), translation in [m].

        Raises
        ------
        LinkNotFound
            ``frame`` is not in the model (``kind="frame"``).
        """
        fid = self._hand.frame_id(frame)
        self._ensure(_FRAMES)
        return np.array(self._data.oMf[fid].homogeneous)

    def geometry_pose(self, index: int) -> FloatArray:
        """Return the world pose of collision object ``index`` of :attr:`Hand.geometry`, shape (4, 4) [m]."""
        return np.array(self.geometry_placements[index].homogeneous)

    def contact_jacobian(self, link: str, point: np.ndarray | Sequence[float]) -> FloatArray:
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
            ``point`` has the wrong shape or is not finite.
        """
        hand = self._hand
        fid = hand.link_frame_id(link)
        p = as_vector(point, "point", 3, error=InvalidInput)
        finger = hand.moving_finger(link)
        if finger is None:
            return np.zeros((3, 0))
        self._ensure(_FRAMES | _JACOBIANS)
        J = pin.getFrameJacobian(self._model, self._data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        cols = list(finger.v_indices)
        J_v, J_w = J[:3, cols], J[3:, cols]
        r = p - self._data.oMf[fid].translation
        out: FloatArray = J_v - skew(r) @ J_w  # [r]x J_w: np.cross costs more than the rest for a (3, n) block
        return out

    # ------------------------------------------------------------------------------------ internals

    def _ensure(self, needed: int) -> None:
        """Compute the parts of the state in ``needed`` that are not computed yet."""
        missing = needed & ~self._done
        if not missing:
            return
        model, data, q = self._model, self._data, self._q
        if missing & _JACOBIANS:
            if self._done & _KINEMATICS:
                pin.computeJointJacobians(model, data)
            else:  # computes the joint placements too
                pin.computeJointJacobians(model, data, q)
            self._done |= _KINEMATICS | _JACOBIANS
        if not self._done & _KINEMATICS:
            pin.forwardKinematics(model, data, q)
            self._done |= _KINEMATICS
        if missing & _FRAMES:
            pin.updateFramePlacements(model, data)
        if missing & _GEOMETRY:
            if self._geometry_data is None:
                self._geometry_data = pin.GeometryData(self._hand.geometry)
            pin.updateGeometryPlacements(model, data, self._hand.geometry, self._geometry_data)
        self._done |= needed


class CachedKinematics:
    """The kinematic queries of :class:`~egws.hand.Hand` that take ``q``, on one cached :class:`HandState` per thread.

    A base class of :class:`~egws.hand.Hand`: :meth:`frame_pose`, :meth:`contact_jacobian` and :meth:`forward`
    move this thread's state to ``q`` (recomputing only what a new ``q`` invalidates), and :attr:`data` /
    :attr:`geometry_data` show that state.  Code that holds a configuration for a while (a closing loop, a
    picture) should own a state instead (:meth:`state`).
    """

    _local: threading.local

    def state(self, q: np.ndarray | Sequence[float] | None = None) -> HandState:
        """Return a new :class:`HandState` at ``q`` (default :meth:`neutral`), owned by the caller.

        Raises
        ------
        InvalidInput
            ``q`` has the wrong shape or is not finite.
        """
        return HandState(cast("Hand", self), q)

    def _cached_state(self, q: np.ndarray | Sequence[float] | None = None) -> HandState:
        """Return this thread's cached state, moved to ``q`` when given."""
        state: HandState | None = getattr(self._local, "state", None)
        if state is None:
            state = self._local.state = HandState(cast("Hand", self), q)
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
        """Move this thread's cached state to ``q`` (nq,): :attr:`data` and :attr:`geometry_data` then hold it.

        Raises
        ------
        InvalidInput
            ``q`` has the wrong shape or is not finite.
        """
        self._cached_state(q).geometry_data  # noqa: B018 - computes the placements

    def frame_pose(self, frame: str, q: np.ndarray | Sequence[float]) -> FloatArray:
        """Return the world pose (4, 4) [m] of a frame at ``q`` (:meth:`HandState.frame_pose`)."""
        cast("Hand", self).frame_id(frame)
        return self._cached_state(q).frame_pose(frame)

    def contact_jacobian(
        self, q: np.ndarray | Sequence[float], link: str, point: np.ndarray | Sequence[float]
    ) -> FloatArray:
        """Return the (3, n) [m/rad] Jacobian of a point on ``link`` at ``q`` (:meth:`HandState.contact_jacobian`)."""
        cast("Hand", self).link_frame_id(link)
        return self._cached_state(q).contact_jacobian(link, point)
