r"""What loading an object did (:class:`LoadReport`), and the check of its size against the hand's.

A mesh in the wrong units loads and plans like any other, and its answers look ordinary: a can written in
millimetres is 1000 times larger than the hand, and no grasp touches it. :func:`size_warning` compares the
object's extents with the hand's span and the size of its fingertips and names the likely fix.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .arrays import FloatArray

if TYPE_CHECKING:
    from .hand import Hand

#: Length of one unit in metres, for ``units=``.
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}

#: An object whose largest extent exceeds this many hand spans is far too large for the hand.
TOO_LARGE = 4.0

#: An object whose largest extent is below this fraction of a fingertip's size is far too small for the hand.
TOO_SMALL = 0.2


@dataclass(frozen=True)
class LoadReport:
    """What :func:`~egws.mesh.load_object` did to the file (all counts are facets unless named otherwise).

    Attributes
    ----------
    units
        Unit of the file's lengths (``"m"``, ``"cm"``, ``"mm"``).
    scale
        Per-axis scale applied after the units (dimensionless), shape (3,).
    kind
        ``"mesh"``, or the description file's kind (``"urdf"``, ``"sdf"``, ``"mjcf"``).
    parts
        Collision geometries read from a description file (1 for a mesh).
    bodies
        Connected bodies of the mesh as loaded; ``remaining`` after the union.
    united
        Whether the bodies were replaced by their union's outer surface.
    internal
        Facets of positive area dropped as internal to the union.
    degenerate
        Facets of zero area (kept in place, flagged, carrying no task wrench).
    merged
        Facets left out of the closed-surface test and the volume: with a repeated vertex, duplicated, or in
        opposite pairs (see :mod:`egws.mesh_solid`).
    closed
        Whether the surface is closed.
    center_of_mass
        Where the centre of mass comes from: ``"volume"``, ``"file"`` (the description's inertial),
        ``"filled holes"`` or ``"surface"`` (a thin shell).
    mass
        Mass [kg] given by the description file, or None.
    notes
        One line per thing worth a warning, already issued as :class:`~egws.exceptions.EgwsWarning`.
    """

    units: str
    scale: tuple[float, float, float]
    kind: str
    parts: int
    bodies: int
    remaining: int
    united: bool
    internal: int
    degenerate: int
    merged: int
    closed: bool
    center_of_mass: str
    mass: float | None
    notes: tuple[str, ...] = ()

    def lines(self) -> tuple[str, ...]:
        """The report as short lines, for a CLI or a log."""
        scale = "x".join(f"{s:g}" for s in self.scale) if len(set(self.scale)) > 1 else f"{self.scale[0]:g}"
        out = [f"{self.kind}, {self.parts} part(s), units {self.units}, scale {scale}"]
        if self.united:
            after = f" ({self.remaining} separate after the union)" if self.remaining > 1 else ""
            out.append(f"{self.bodies} bodies united{after}, {self.internal} internal facets dropped")
        elif self.bodies > 1:
            out.append(f"{self.bodies} bodies, not united")
        if self.degenerate or self.merged:
            out.append(f"{self.degenerate} zero-area facets flagged, {self.merged} left out of the closed-surface test")
        out.append(f"{'closed' if self.closed else 'open'} surface; centre of mass from {self.center_of_mass}")
        if self.mass is not None:
            out.append(f"mass {self.mass:g} kg (from the file)")
        return tuple(out)


def scale_vector(units: str, scale: float | Sequence[float] | None) -> FloatArray:
    """The per-axis factor [m per file unit] of ``units`` times ``scale``, shape (3,).

    Raises
    ------
    InvalidInput
        ``units`` is not one of :data:`UNITS`, or ``scale`` is not a positive finite number or three of them.
    """
    from .exceptions import InvalidInput

    if units not in UNITS:
        raise InvalidInput(f"units must be one of {', '.join(UNITS)}, got {units!r}")
    try:
        given = np.ones(3) if scale is None else np.asarray(scale, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exn:
        raise InvalidInput(f"scale must be one number or three (x, y, z), got {scale!r}") from exn
    if given.size not in (1, 3):
        raise InvalidInput(f"scale must be one number or three (x, y, z), got {scale!r}")
    factor = np.broadcast_to(given, (3,)).copy()
    if not np.all(np.isfinite(factor)) or np.any(factor <= 0.0):
        raise InvalidInput(f"scale must be positive and finite, got {scale!r}")
    return UNITS[units] * factor


def size_warning(extents: Sequence[float], hand_span: float, tip_size: float) -> str | None:
    r"""A one-line warning when an object is far larger than the hand's span or far smaller than its fingertips.

    Parameters
    ----------
    extents
        The object's bounding-box extents [m], shape (3,).
    hand_span
        The largest distance between two points of the hand's fingers [m] (what it can wrap).
    tip_size
        The size of a fingertip [m] (the smallest feature it can pinch).

    Returns
    -------
    str or None
        ``"0.05 x 0.05 x 80 m is 400 times the hand's span 0.2 m: is the file in mm? --units mm"`` when the
        largest extent :math:`L > 4 s` (:data:`TOO_LARGE`), or the analogue when :math:`L < t / 5`
        (:data:`TOO_SMALL`); None when the object is within reach. The fix named is the unit (mm, cm) that
        brings :math:`L` between the fingertip and the span, else a ``--scale``.
    """
    size = np.asarray(extents, dtype=float)
    largest = float(size.max())
    shown = " x ".join(f"{e:.3g}" for e in size) + " m"
    if largest > TOO_LARGE * hand_span:
        what = f"{shown} is {largest / hand_span:.3g} times the hand's span {hand_span:.3g} m"
        for unit in ("mm", "cm"):
            if tip_size <= largest * UNITS[unit] <= TOO_LARGE * hand_span:
                return f"{what}: is the file in {unit}? --units {unit}"
        return f"{what}: is the file scaled? --scale {hand_span / largest:.2g}"
    if largest < TOO_SMALL * tip_size:
        what = f"{shown} is far smaller than the hand's fingertip {tip_size:.3g} m"
        return f"{what}: is the file in another unit, or meant to be scaled? --scale {hand_span / (2 * largest):.2g}"
    return None


def hand_scale(hand: Hand) -> tuple[float, float]:
    r"""The hand's span and fingertip size [m], the two lengths :func:`size_warning` compares an object with.

    The span is the largest distance between two fingertip frames over the joint configurations at the lower
    limits, the neutral one and the upper limits (a single finger: twice its palm-to-tip distance). The fingertip
    size is the shortest last segment of a finger at the neutral configuration: the distance from the finger's
    last joint to its tip frame.
    """
    neutral = np.asarray(hand.neutral(), dtype=float)
    configurations = [np.where(np.isfinite(q), q, neutral) for q in (hand.q_lower, neutral, hand.q_upper)]
    span = 0.0
    for q in configurations:
        tips = np.array([hand.frame_pose(f.tip_frame, q)[:3, 3] for f in hand.fingers])
        if len(tips) == 1:
            span = max(span, 2.0 * float(np.linalg.norm(tips[0] - hand.frame_pose(hand.palm_frame, q)[:3, 3])))
        else:
            span = max(span, float(np.max(np.linalg.norm(tips[:, None] - tips[None], axis=2))))
    segments = [
        float(
            np.linalg.norm(
                hand.frame_pose(f.tip_frame, neutral)[:3, 3] - hand.frame_pose(f.joint_names[-1], neutral)[:3, 3]
            )
        )
        for f in hand.fingers
        if f.joint_names
    ]
    return span, (min(segments) if segments else span / 10.0)
