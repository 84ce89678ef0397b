"""The hands egws ships, by name (``HANDS``), and :func:`load_hand` for a name or any URDF or MJCF file."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from ..exceptions import EgwsWarning, InvalidInput
from .allegro import ALLEGRO_PRESHAPES, allegro_grasp_hand, allegro_urdf_path
from .barrett import BARRETT_PRESHAPES, BARRETT_TORQUE_LIMIT, barrett_hand, barrett_urdf_path
from .close import CLOSE
from .files import MJCF_SUFFIXES
from .fingers import DEFAULT_PALM
from .model import Hand
from .panda import PANDA_PRESHAPES, panda_hand
from .preshape import FLEXION, PreshapeFactory
from .torque import TorqueLimits
from .urdf import package_dirs as package_dir_list
from .urdf import urdf_file

__all__ = ["DEFAULT", "HANDS", "MJCF_SUFFIXES", "URDF", "HandSpec", "load_hand"]

#: ``torque_limits=DEFAULT`` in :func:`load_hand`: the hand's :attr:`HandSpec.default_torque_limit`.
DEFAULT: Literal["default"] = "default"

#: ``torque_limits=URDF`` in :func:`load_hand`: the URDF effort limits (as ``None``).
URDF: Literal["urdf"] = "urdf"


@dataclass(frozen=True)
class HandSpec:
    """A hand egws knows by name.

    Parameters
    ----------
    name
        The name (``--hand NAME`` on the command line).
    load
        ``load(torque_limits) -> Hand``; ``torque_limits`` as in :meth:`Hand.from_urdf` (None: the URDF's).
    description
        One line for ``--help``.
    default_torque_limit
        Torque limit [N*m] used on every joint unless told otherwise, or None to keep the URDF's limits.
    preshapes
        The named preshapes the loaded hand has besides ``"flexion"`` (the ``preshapes`` of :class:`Hand`).
    urdf
        ``urdf() -> Path`` of the hand's URDF file, if it has one: :func:`load_hand` of that path gives the
        hand these preshapes too.
    """

    name: str
    load: Callable[..., Hand]
    description: str
    default_torque_limit: float | None = None
    preshapes: Mapping[str, PreshapeFactory] = field(default_factory=dict)
    urdf: Callable[[], Path] | None = None

    @property
    def preshape_names(self) -> tuple[str, ...]:
        """The loaded hand's :attr:`Hand.preshape_names`, known without loading it (for ``--help``)."""
        return (*self.preshapes, *(name for name in (FLEXION, CLOSE) if name not in self.preshapes))


#: Shipped hands by name.  A new hand adds its module (``egws/hand/<name>.py``) and one entry here.
HANDS: dict[str, HandSpec] = {
    "barrett": HandSpec(
        "barrett",
        barrett_hand,
        "Barrett BH8 (8 joints, 3 fingers), the paper's hand",
        BARRETT_TORQUE_LIMIT,
        BARRETT_PRESHAPES,
        barrett_urdf_path,
    ),
    "allegro": HandSpec(
        "allegro",
        allegro_grasp_hand,
        "right Allegro hand of example-robot-data (16 joints, 4 fingers)",
        None,
        ALLEGRO_PRESHAPES,
        allegro_urdf_path,
    ),
    "panda": HandSpec(
        "panda", panda_hand, "Franka Panda hand of example-robot-data (2 prismatic jaws, 100 N)", None, PANDA_PRESHAPES
    ),
}


def _shipped_preshapes(path: Path) -> Mapping[str, PreshapeFactory] | None:
    """The preshapes of the shipped hand whose URDF file is ``path``, or None."""
    target = path.resolve()
    for spec in HANDS.values():
        try:
            if spec.urdf is not None and spec.urdf().resolve() == target:
                return spec.preshapes
        except FileNotFoundError:  # a hand whose data is not installed
            continue
    return None


def _limits(torque_limits: TorqueLimits | str, default: float | None) -> TorqueLimits:
    """Translate ``DEFAULT`` / ``URDF`` into the limits :meth:`Hand.from_urdf` takes."""
    if isinstance(torque_limits, str):
        if torque_limits == DEFAULT:
            return default
        if torque_limits == URDF:
            return None
        raise InvalidInput(f"torque_limits must be a number, {DEFAULT!r} or {URDF!r}, got {torque_limits!r}")
    return torque_limits


def load_hand(
    name_or_urdf_path: str | Path,
    torque_limits: TorqueLimits | str = DEFAULT,
    palm_frame: str | None = None,
    tip_frames: Iterable[str] | None = None,
    *,
    package_dirs: Iterable[str | Path] = (),
    hand_root: str | None = None,
    palm_axis: str | None = None,
) -> Hand:
    """Load a shipped hand by name (a key of :data:`HANDS`) or a hand from a URDF or MJCF (``.xml``) file.

    Parameters
    ----------
    name_or_urdf_path
        ``"barrett"``, ``"allegro"``, ``"panda"`` (the keys of :data:`HANDS`) or the path of a URDF file or of an
        MJCF file (suffix ``.xml`` or ``.mjcf``, :meth:`Hand.from_mjcf`).
    torque_limits
        ``"default"``: the hand's :attr:`HandSpec.default_torque_limit` (1 N*m for the Barrett, the URDF's
        own limits for the others and for a URDF file); ``"urdf"`` or None: the URDF's limits; else as in
        :meth:`Hand.from_urdf` (a value [N*m] for every joint, a dict, an array).
    palm_frame
        The frame the fingers start from.  Default: the hand's own; for a URDF file, ``"palm"`` when it has
        that frame, else its root link (an :class:`~egws.exceptions.EgwsWarning` names the choice).
    tip_frames
        Fingertip frames; default: the hand's own, or the frames whose names end in ``_tip``.
    package_dirs
        Folders where ``package://NAME/...`` mesh URIs of a file are looked up first (``--package-dir``); then
        example-robot-data's, the file's folder and each of its parents.
    hand_root
        For a file: the link (URDF) or body (MJCF) the hand hangs from (``--hand-root``); only its subtree is
        loaded, an arm or body above it is dropped.
    palm_axis
        The direction out of the palm in the palm frame, ``"+x"`` ... ``"-z"`` (``--palm-axis``); default: the
        shipped hand's own (``"+z"``), for a file inferred from the fingers (:func:`~egws.hand.axis.infer_palm_axis`;
        :attr:`Hand.palm_axis` and :attr:`Hand.palm_axis_inferred` say which).

    Returns
    -------
    Hand
        The hand; a shipped hand, by name or by its URDF's path, has its preshapes.

    Raises
    ------
    InvalidInput
        An unknown name that is not a path (the message lists the names).
    InvalidHand
        ``URDF file not found: PATH``, an unreadable file, a mesh not found, a bad or missing torque limit.
    LinkNotFound
        ``palm_frame``, a tip frame or ``hand_root`` is not in the model (the message lists the frames).
    """
    key = str(name_or_urdf_path)
    spec = HANDS.get(key)
    if spec is not None:
        given = [name for name, value in (("hand_root", hand_root), ("package_dirs", tuple(package_dirs))) if value]
        if given:
            raise InvalidInput(f"{' and '.join(given)} apply to a hand file, not to the shipped hand {key!r}")
        hand = spec.load(_limits(torque_limits, spec.default_torque_limit))
        if palm_frame is None and tip_frames is None and palm_axis is None:
            return hand
        return hand.with_frames(palm_frame=palm_frame, tip_frames=tip_frames, palm_axis=palm_axis or hand.palm_axis)
    path = Path(name_or_urdf_path)
    suffix = path.suffix.lower()
    if suffix not in (".urdf", *MJCF_SUFFIXES) and not path.exists() and len(path.parts) == 1:
        raise InvalidInput(f"unknown hand {key!r}; valid names: {', '.join(HANDS)}, or the path of a URDF or MJCF file")
    limits = _limits(torque_limits, None)
    if suffix in MJCF_SUFFIXES:
        return Hand.from_mjcf(
            urdf_file(path),
            limits,
            palm_frame=palm_frame,
            tip_frames=tip_frames,
            hand_root=hand_root,
            palm_axis=palm_axis,
        )
    shipped = _shipped_preshapes(path)
    hand = Hand.from_urdf(
        urdf_file(path),
        limits,
        palm_frame=palm_frame,
        tip_frames=tip_frames,
        preshapes=shipped,
        package_dirs=[*package_dirs, *package_dir_list(None)],
        hand_root=hand_root,
        palm_axis=palm_axis,
    )
    if palm_frame is None and hand.palm_frame != DEFAULT_PALM:
        warnings.warn(
            f"{path} has no frame {DEFAULT_PALM!r}; using its root link {hand.palm_frame!r} as the palm "
            "(choose another with palm_frame)",
            EgwsWarning,
            stacklevel=2,
        )
    return hand
