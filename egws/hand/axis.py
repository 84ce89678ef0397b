r"""The palm axis: the direction out of the palm, along which a hand approaches an object, in the palm frame.

A closing places the hand by its *approach frame* :math:`A`, the palm frame :math:`P` turned so that its z axis is
the palm axis :math:`a` (:func:`approach_rotation`, :math:`R_{PA}`); for ``"+z"`` it is the palm frame itself.
When the caller names no axis, :func:`infer_palm_axis` reads it from the fingers at the neutral configuration (each
finger's tip point :math:`p_i`, :class:`FingerTips`):

1. each finger's tip velocity when every joint of the finger turns toward the far end of its range (the side with
   more travel from the neutral value: a flexion joint's), :math:`v_i = \sum_j s_j J_{ij}`; if the mean of the unit
   velocities :math:`\bar v = \frac1n \sum_i v_i / |v_i|` has a length of at least :data:`CURL_AGREEMENT`, the
   fingers curl toward one side (an Allegro, a Barrett: out of the palm) and :math:`\bar v` is the axis;
2. otherwise (jaws that move toward or away from each other cancel) the mean direction from the palm to the
   fingertips, :math:`\bar p = \frac1n \sum_i p_i / |p_i|` (a gripper approaches along its fingers).

The axis is the signed coordinate axis of :math:`P` nearest that mean (largest component).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..arrays import SIGNED_AXES, FloatArray, frozen
from ..exceptions import InvalidHand

__all__ = [
    "CURL_AGREEMENT",
    "PALM_AXES",
    "FingerTips",
    "approach_rotation",
    "check_palm_axis",
    "infer_palm_axis",
    "no_touch_note",
]

#: The palm axes a caller may name, as unit vectors in the palm frame.
PALM_AXES: dict[str, tuple[float, float, float]] = SIGNED_AXES

#: Smallest length of the mean unit tip velocity :math:`\bar v` that makes it the palm axis (fingers that agree
#: within about 60 degrees); below, the fingertips' mean direction decides.
CURL_AGREEMENT = 0.5


def check_palm_axis(axis: str) -> str:
    """A palm axis as given (``"+x"``, ``"-z"``, also ``"x"`` for ``"+x"``), normalised; InvalidHand otherwise."""
    text = axis.strip().lower() if isinstance(axis, str) else ""
    text = f"+{text}" if text in ("x", "y", "z") else text
    if text not in PALM_AXES:
        raise InvalidHand(f"palm_axis must be one of {', '.join(PALM_AXES)}, got {axis!r}")
    return text


def approach_rotation(axis: str) -> FloatArray:
    r"""The rotation :math:`R_{PA}` (3, 3) of the approach frame in the palm frame: columns x, y, z with z = ``axis``.

    For ``±z`` the x axis is the palm's x, otherwise the palm's z; :math:`y = z \times x`. ``"+z"`` gives the
    identity, so a hand approaching along its palm frame's z uses the palm frame itself.
    """
    z = np.array(PALM_AXES[check_palm_axis(axis)])
    x = np.array([1.0, 0.0, 0.0]) if z[2] != 0.0 else np.array([0.0, 0.0, 1.0])
    return frozen(np.column_stack([x, np.cross(z, x), z]))


def _nearest_axis(direction: FloatArray) -> str:
    """The signed coordinate axis with the largest component of ``direction`` (3,) (x before y before z on ties)."""
    k = int(np.argmax(np.abs(direction)))
    return ("+" if direction[k] > 0.0 else "-") + "xyz"[k]


def _far_side(model: pin.Model, joint: int, q: FloatArray) -> float:
    """+1 or -1: the side of the joint's range with more travel from its value in ``q``; 0 if even or unbounded."""
    i = int(model.idx_qs[joint])
    lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
    if model.nqs[joint] != 1 or not (np.isfinite(lo) and np.isfinite(hi)):
        return 0.0
    up, down = hi - q[i], q[i] - lo
    if abs(up - down) <= 0.1 * (hi - lo):
        return 0.0
    return 1.0 if up > down else -1.0


class FingerTips:
    r"""The fingertip points of a hand in its palm frame: their positions and Jacobians at a configuration.

    A finger's tip point is the centre of the collision geometry on its tip frame's link, averaged over its
    geometries (bounding-box centres, in the tip frame), or the tip frame's origin when that link has none: a URDF
    whose "tip" is a finger's last link, with its origin at the joint, still gets a point at the finger's end.

    Parameters
    ----------
    model, geometry
        The kinematic model and its collision geometry.
    palm_frame
        The palm frame's index.
    tip_frames
        The tip frames' indices, one per finger.
    """

    def __init__(
        self, model: pin.Model, geometry: pin.GeometryModel, palm_frame: int, tip_frames: Sequence[int]
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.palm = palm_frame
        self.frames = list(tip_frames)
        self.offsets = [self._centre(geometry, f) for f in self.frames]

    def _centre(self, geometry: pin.GeometryModel, frame: int) -> FloatArray:
        """Mean centre (3,) [m] in frame ``frame`` of the geometries on its link, or zeros."""
        link = self.model.frames[frame]
        to_frame = link.placement.inverse()  # joint frame -> this frame
        centres = []
        for obj in geometry.geometryObjects:
            if int(obj.parentJoint) != int(link.parentJoint) or self.model.frames[obj.parentFrame].name != link.name:
                continue
            shape = obj.geometry
            shape.computeLocalAABB()
            local = np.asarray(obj.placement.act(np.asarray(shape.aabb_center, dtype=float)))  # geometry -> joint
            centres.append(np.asarray(to_frame.act(local)))
        return np.mean(centres, axis=0) if centres else np.zeros(3)

    def positions(self, q: FloatArray) -> FloatArray:
        """Tip points (n, 3) [m] in the palm frame at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        palm = self.data.oMf[self.palm]
        return np.array(
            [np.asarray(palm.actInv(self.data.oMf[f].act(c))) for f, c in zip(self.frames, self.offsets, strict=True)]
        )

    def jacobian(self, q: FloatArray, finger: int) -> FloatArray:
        r"""Velocity (3, nv) of finger ``finger``'s tip point per joint speed, in the palm frame, at ``q``.

        With :math:`(v, \omega)` the frame's twist in world axes and :math:`r` the point's offset in them,
        :math:`\dot p = v + \omega \times r`.
        """
        frame = self.frames[finger]
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        J = np.asarray(J).reshape(6, -1)  # (6, nv) also for a one-joint hand
        r = np.asarray(self.data.oMf[frame].rotation) @ self.offsets[finger]
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return np.asarray(self.data.oMf[self.palm].rotation).T @ (J[:3] - skew @ J[3:])


def infer_palm_axis(tips: FingerTips, finger_joints: Sequence[Sequence[int]], q: FloatArray) -> str:
    """The palm axis read from the fingers at configuration ``q`` (nq,): see the module docstring.

    Parameters
    ----------
    tips
        The hand's fingertip points.
    finger_joints
        Each finger's joint indices, in the order of ``tips``.
    q
        The configuration (the hand's neutral one).

    Raises
    ------
    InvalidHand
        The fingertips neither curl toward one side nor lie off the palm origin (pass ``palm_axis``).
    """
    model = tips.model
    p = tips.positions(q)
    velocities: list[FloatArray] = []
    positions: list[FloatArray] = []
    for finger, joints in enumerate(finger_joints):
        J = tips.jacobian(q, finger)
        v = sum((_far_side(model, j, q) * J[:, int(model.idx_vs[j])] for j in joints), np.zeros(3))
        for out, w in ((velocities, v), (positions, p[finger])):
            norm = float(np.linalg.norm(w))
            out.append(w / norm if norm > 1e-12 else np.zeros(3))
    curl = np.mean(velocities, axis=0)
    if float(np.linalg.norm(curl)) >= CURL_AGREEMENT:
        return _nearest_axis(curl)
    reach = np.mean(positions, axis=0)
    if float(np.linalg.norm(reach)) < 1e-6:
        raise InvalidHand(
            "cannot infer the palm axis: the fingertips neither curl toward one side nor lie off the palm "
            "origin; pass palm_axis (--palm-axis +x|-x|+y|-y|+z|-z)"
        )
    return _nearest_axis(reach)


def no_touch_note(palm_frame: str, axis: str, inferred: bool) -> str:
    """The reason to give when no approach of a hand touched the object: which axis the hand approached along."""
    how = "inferred from the fingers" if inferred else "as given"
    return (
        f"the hand approached along the palm axis {axis} of frame {palm_frame!r} ({how}) and touched nothing; "
        "if the palm faces another way, pass palm_axis (--palm-axis +x|-x|+y|-y|+z|-z)"
    )
