"""The right Allegro hand of example-robot-data: its URDF, palm and tip frames, preshapes and the loader."""

from __future__ import annotations

from pathlib import Path

from .model import Hand
from .preshape import PreshapeFactory
from .torque import TorqueLimits
from .urdf import example_robot_data_dir

__all__ = [
    "ALLEGRO_PRESHAPES",
    "ALLEGRO_RIGHT_PALM_FRAME",
    "ALLEGRO_RIGHT_TIP_FRAMES",
    "allegro_right_hand",
    "allegro_urdf_path",
]

#: Tip frames of the right Allegro hand of example-robot-data (index, middle, ring, thumb).
ALLEGRO_RIGHT_TIP_FRAMES: tuple[str, ...] = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")

#: Palm frame of the right Allegro hand of example-robot-data (its root link).
ALLEGRO_RIGHT_PALM_FRAME = "palm_link"

_ALLEGRO_RIGHT_URDF = "example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"

#: The preshapes an Allegro hand knows besides ``"flexion"``: ``{name: factory(hand)}``.
ALLEGRO_PRESHAPES: dict[str, PreshapeFactory] = {}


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


def allegro_right_hand(torque_limits: TorqueLimits = None) -> Hand:
    """Load the right Allegro hand of example-robot-data (16 joints, URDF effort 15 N*m).

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`; default the URDF's own limits.

    Returns
    -------
    Hand
        Four fingers ending at :data:`ALLEGRO_RIGHT_TIP_FRAMES`; palm frame ``palm_link``; the preshapes of
        :data:`ALLEGRO_PRESHAPES` and flexion.
    """
    return Hand.from_urdf(
        allegro_urdf_path(),
        torque_limits,
        tip_frames=ALLEGRO_RIGHT_TIP_FRAMES,
        palm_frame=ALLEGRO_RIGHT_PALM_FRAME,
        package_dirs=[example_robot_data_dir()],
        preshapes=ALLEGRO_PRESHAPES,
    )
