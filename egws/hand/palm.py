"""The palm axis of a hand, as members of :class:`~egws.hand.Hand`: the approach frame, the fingertips, the note."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray, frozen
from .axis import FingerTips, infer_palm_axis, no_touch_note
from .fingers import frame_id

if TYPE_CHECKING:
    import pinocchio as pin

    from .fingers import Finger

__all__ = ["PalmApproach"]


class PalmApproach:
    """Members of :class:`~egws.hand.Hand` about its palm axis (:mod:`egws.hand.axis`).

    The hand sets ``_palm_axis``, ``_axis_inferred`` and ``_approach`` in its constructor.
    """

    _palm_axis: str
    _axis_inferred: bool
    _approach: FloatArray
    _model: pin.Model
    _geometry: pin.GeometryModel

    if TYPE_CHECKING:  # provided by Hand

        @property
        def palm_frame(self) -> str:
            """The palm frame's name."""

        @property
        def fingers(self) -> tuple[Finger, ...]:
            """The fingers."""

        def neutral(self) -> np.ndarray:
            """The neutral configuration (nq,)."""

        def frame_pose(self, frame: str, q: np.ndarray | Sequence[float]) -> FloatArray:
            """A frame's pose (4, 4) in the root frame at ``q``."""

    def _inferred_axis(self) -> str:
        """The palm axis read from the fingers at the neutral configuration (:func:`infer_palm_axis`)."""
        joints = [[int(self._model.getJointId(j)) for j in f.joint_names] for f in self.fingers]
        return infer_palm_axis(self.finger_tips(), joints, self.neutral())

    def finger_tips(self) -> FingerTips:
        """The fingertip points of the hand, in its palm frame (:class:`~egws.hand.axis.FingerTips`)."""
        frames = [frame_id(self._model, f.tip_frame) for f in self.fingers]
        return FingerTips(self._model, self._geometry, frame_id(self._model, self.palm_frame), frames)

    @property
    def palm_axis(self) -> str:
        """The direction out of the palm in the palm frame (``"+x"`` ... ``"-z"``): the approach direction."""
        return self._palm_axis

    @property
    def palm_axis_inferred(self) -> bool:
        """True when :attr:`palm_axis` was inferred from the fingers, False when it was given."""
        return self._axis_inferred

    @property
    def approach_rotation(self) -> FloatArray:
        """:math:`R_{PA}`, the approach frame in the palm frame, shape (3, 3), read-only (:mod:`egws.hand.axis`)."""
        return self._approach

    @property
    def palm_axis_note(self) -> str:
        """One line to report when no approach touched the object: the axis the hand approached along."""
        return no_touch_note(self.palm_frame, self._palm_axis, self._axis_inferred)

    def approach_frame_pose(self, q: np.ndarray | Sequence[float]) -> FloatArray:
        r"""Pose (4, 4) of the approach frame in the root frame at ``q``: :math:`T_{BP}(q)` turned by :math:`R_{PA}`.

        Its z axis is the palm axis; for ``"+z"`` it is :meth:`frame_pose` of the palm frame.
        """
        T = self.frame_pose(self.palm_frame, q)
        if self._palm_axis == "+z":
            return T
        out = np.array(T, dtype=float)
        out[:3, :3] = out[:3, :3] @ self._approach
        return frozen(out)
