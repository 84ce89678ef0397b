"""Hand kinematics on Pinocchio: URDF and MJCF loading, finger chains, torque limits, palm axes, states, preshapes.

The package re-exports everything the former module ``egws.hand`` exported, so ``from egws.hand import ...``
keeps working.  Modules: :mod:`~egws.hand.model` (:class:`Hand`), :mod:`~egws.hand.state` (:class:`HandState`),
:mod:`~egws.hand.fingers`, :mod:`~egws.hand.joints`, :mod:`~egws.hand.torque`, :mod:`~egws.hand.urdf`,
:mod:`~egws.hand.preshape`, :mod:`~egws.hand.close` (the generic ``close``), :mod:`~egws.hand.axis` (palm axes),
:mod:`~egws.hand.files` (URDF meshes and subtrees), :mod:`~egws.hand.mjcf` (MJCF hands) with
:mod:`~egws.hand.mjcf_xml` (the file flattened), :mod:`~egws.hand.registry` (``HANDS``, :func:`load_hand`), and one
module per shipped hand: :mod:`~egws.hand.barrett`, :mod:`~egws.hand.allegro`.
"""

from __future__ import annotations

from .allegro import (
    ALLEGRO_PRESHAPES,
    ALLEGRO_RIGHT_GRASP_FRAME,
    ALLEGRO_RIGHT_PALM_FRAME,
    ALLEGRO_RIGHT_TIP_FRAMES,
    ALLEGRO_THUMB_OPPOSED,
    allegro_grasp_hand,
    allegro_right_hand,
    allegro_urdf_path,
)
from .axis import PALM_AXES
from .barrett import (
    BARRETT_DISTAL_RATIO,
    BARRETT_GRASP_PRESHAPES,
    BARRETT_PAPER_GRASPS,
    BARRETT_PRESHAPES,
    BARRETT_SPREAD_PRESHAPES,
    BARRETT_TORQUE_LIMIT,
    barrett_coupled_q,
    barrett_hand,
    barrett_preshape,
    barrett_urdf_path,
)
from .close import CLOSE, close_preshape
from .fingers import Finger
from .joints import JointSpace
from .model import Hand
from .preshape import FLEXION, FingerClosing, Preshape, PreshapeFactory, flexion_preshape
from .registry import HANDS, HandSpec, load_hand
from .state import HandState
from .torque import TorqueLimits
from .urdf import example_robot_data_dir

__all__ = [
    "ALLEGRO_PRESHAPES",
    "ALLEGRO_RIGHT_GRASP_FRAME",
    "ALLEGRO_RIGHT_PALM_FRAME",
    "ALLEGRO_RIGHT_TIP_FRAMES",
    "ALLEGRO_THUMB_OPPOSED",
    "BARRETT_DISTAL_RATIO",
    "BARRETT_GRASP_PRESHAPES",
    "BARRETT_PAPER_GRASPS",
    "BARRETT_PRESHAPES",
    "BARRETT_SPREAD_PRESHAPES",
    "BARRETT_TORQUE_LIMIT",
    "CLOSE",
    "FLEXION",
    "HANDS",
    "Finger",
    "FingerClosing",
    "Hand",
    "HandSpec",
    "HandState",
    "PALM_AXES",
    "JointSpace",
    "Preshape",
    "PreshapeFactory",
    "TorqueLimits",
    "allegro_grasp_hand",
    "allegro_right_hand",
    "allegro_urdf_path",
    "barrett_coupled_q",
    "barrett_hand",
    "barrett_preshape",
    "barrett_urdf_path",
    "close_preshape",
    "example_robot_data_dir",
    "flexion_preshape",
    "load_hand",
]
