r"""The right Allegro hand of example-robot-data: its URDF, palm, grasp and tip frames, preshapes and the loader.

Frames.  The URDF's root link ``palm_link`` has its x axis along the palm normal (out of the palm) and its z
axis along the fingers.  egws adds ``palm_grasp``, fixed to ``palm_link`` on the palm surface at the base of
the fingers, with the convention of the Barrett's ``palm`` frame: z out of the palm (the approach direction of
:meth:`egws.closing.ClosingScene.approach_pose`), x along the fingers.  :func:`allegro_right_hand` keeps
``palm_link`` as its palm frame by default (approach then means fingertips first); the registry's
``"allegro"`` (:data:`egws.hand.registry.HANDS`, ``--hand allegro``) uses ``palm_grasp``, so that an approach
direction means palm first, as for the Barrett.

Preshapes, with force closure on the approach poses of ``approach_pose`` (the four shipped objects x six axis
directions x four rolls, friction 0.5, ``HANDS["allegro"]``):

- ``power`` (88 of 96): the thumb opposed (``joint_12.0`` at its upper limit, 1.396 rad), the knuckles bent
  0.3 rad; every finger (joints 1-3) and the thumb (joints 13-15) wrap the object.
- ``tripod`` (85 of 96): the thumb opposed and raised (``joint_13.0`` 0.5 rad), index and middle knuckles bent
  0.6 rad; thumb, index and middle close, the ring finger is tucked (fully flexed) out of the way.
- ``flexion`` (45 of 96; 0 of 96 with ``palm_link`` as the palm): the hand-independent
  :func:`~egws.hand.preshape.flexion_preshape`, thumb not opposed.

A two-finger pinch is left out: its contacts lie near one line, and it never reached force closure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from .model import Hand
from .preshape import Preshape, PreshapeFactory, flexion_preshape
from .torque import TorqueLimits
from .urdf import example_robot_data_dir, example_robot_data_file, load_urdf

__all__ = [
    "ALLEGRO_PRESHAPES",
    "ALLEGRO_RIGHT_GRASP_FRAME",
    "ALLEGRO_RIGHT_PALM_FRAME",
    "ALLEGRO_RIGHT_TIP_FRAMES",
    "ALLEGRO_THUMB_OPPOSED",
    "allegro_grasp_hand",
    "allegro_right_hand",
    "allegro_urdf_path",
]

#: Tip frames of the right Allegro hand of example-robot-data (index, middle, ring, thumb).
ALLEGRO_RIGHT_TIP_FRAMES: tuple[str, ...] = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")

#: Palm frame of the right Allegro hand of example-robot-data (its root link).
ALLEGRO_RIGHT_PALM_FRAME = "palm_link"

#: Frame added by egws on the palm surface: z out of the palm, x along the fingers (see the module docstring).
ALLEGRO_RIGHT_GRASP_FRAME = "palm_grasp"

#: Placement of :data:`ALLEGRO_RIGHT_GRASP_FRAME` in ``palm_link``: origin on the palm's collision box face
#: (x = 0.0111 m) at the height of the finger bases (z = 0.005 m); columns x, y, z of the rotation.
_GRASP_IN_PALM = pin.SE3(np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]), np.array([0.0111, 0.0, 0.005]))

#: Thumb rotation joint value [rad] that opposes the thumb to the fingers (its upper limit).
ALLEGRO_THUMB_OPPOSED = {"joint_12.0": 1.396}

_ALLEGRO_RIGHT_URDF = "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"

_FLEX = {"link_3.0": (1, 2, 3), "link_7.0": (5, 6, 7), "link_11.0": (9, 10, 11), "link_15.0": (13, 14, 15)}

#: Fully flexed (tucked) values [rad] of joints 1-3 of a finger: its upper limits, rounded down.
_TUCKED = (1.6, 1.7, 1.6)


def _closing(*fingers: str) -> dict[str, list[str]]:
    """Flexion joints of the named fingers, each closing at rate +1."""
    return {f: [f"joint_{j}.0" for j in _FLEX[f]] for f in fingers}


def _tucked(*fingers: str) -> dict[str, float]:
    """Start values that tuck the named fingers against the palm."""
    return {f"joint_{j}.0": x for f in fingers for j, x in zip(_FLEX[f], _TUCKED, strict=True)}


def _knuckles(angle: float, *fingers: str) -> dict[str, float]:
    """Start values bending the first flexion joint (the knuckle) of the named fingers by ``angle`` [rad]."""
    return {f"joint_{_FLEX[f][0]}.0": angle for f in fingers}


def allegro_power(hand: Hand) -> Preshape:
    """Allegro power grasp: the thumb opposed, the knuckles bent 0.3 rad, every finger and the thumb wrapping."""
    start = {**ALLEGRO_THUMB_OPPOSED, **_knuckles(0.3, "link_3.0", "link_7.0", "link_11.0")}
    closing = _closing("link_3.0", "link_7.0", "link_11.0", "link_15.0")
    shape = flexion_preshape(hand, name="power", start=start, closing=closing)
    return Preshape(shape.name, None, shape.start, shape.closing, "thumb opposed, all four fingers wrap")


def allegro_tripod(hand: Hand) -> Preshape:
    """Allegro tripod: thumb opposed and raised, index and middle knuckles bent 0.6 rad, ring tucked."""
    start = {
        **ALLEGRO_THUMB_OPPOSED,
        "joint_13.0": 0.5,
        **_knuckles(0.6, "link_3.0", "link_7.0"),
        **_tucked("link_11.0"),
    }
    shape = flexion_preshape(hand, name="tripod", start=start, closing=_closing("link_3.0", "link_7.0", "link_15.0"))
    return Preshape(shape.name, None, shape.start, shape.closing, "thumb opposed to index and middle, ring tucked")


#: The preshapes an Allegro hand knows besides ``"flexion"``: ``{name: factory(hand)}``.
ALLEGRO_PRESHAPES: dict[str, PreshapeFactory] = {
    "power": allegro_power,
    "tripod": allegro_tripod,
}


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
    return example_robot_data_file(_ALLEGRO_RIGHT_URDF, "Allegro URDF")


def allegro_right_hand(torque_limits: TorqueLimits = None, *, palm_frame: str = ALLEGRO_RIGHT_PALM_FRAME) -> Hand:
    """Load the right Allegro hand of example-robot-data (16 joints, URDF effort 15 N*m).

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`; default the URDF's own limits (15 N*m).
    palm_frame
        ``"palm_link"`` (default, the URDF's root: z along the fingers) or :data:`ALLEGRO_RIGHT_GRASP_FRAME`
        (z out of the palm), or any other frame fixed to the palm.

    Returns
    -------
    Hand
        Four fingers ending at :data:`ALLEGRO_RIGHT_TIP_FRAMES`; the preshapes of :data:`ALLEGRO_PRESHAPES` and
        flexion; the model carries the frame :data:`ALLEGRO_RIGHT_GRASP_FRAME`.
    """
    path = allegro_urdf_path()
    model, geometry = load_urdf(path, [example_robot_data_dir()])
    palm = model.getFrameId(ALLEGRO_RIGHT_PALM_FRAME)
    placement = model.frames[palm].placement * _GRASP_IN_PALM
    model.addFrame(pin.Frame(ALLEGRO_RIGHT_GRASP_FRAME, 0, palm, placement, pin.FrameType.OP_FRAME))
    return Hand(
        model,
        geometry,
        torque_limits,
        tip_frames=ALLEGRO_RIGHT_TIP_FRAMES,
        palm_frame=palm_frame,
        urdf_path=path,
        preshapes=ALLEGRO_PRESHAPES,
    )


def allegro_grasp_hand(torque_limits: TorqueLimits = None) -> Hand:
    """Load the Allegro as ``--hand allegro`` does: palm frame :data:`ALLEGRO_RIGHT_GRASP_FRAME` (palm first).

    ``torque_limits`` as in :func:`allegro_right_hand`.
    """
    return allegro_right_hand(torque_limits, palm_frame=ALLEGRO_RIGHT_GRASP_FRAME)
