r"""Grasp candidates: a preshape and a palm pose, or a preshape and how to reach one (approach, roll, standoff, offset).

A :class:`Candidate` is a small frozen value that pickles cheaply to a worker process and has a stable id (a hash
of its exact numbers), so a dataset can tell which candidates it already holds and a table can be sorted the same
way whatever the number of workers that computed it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..exceptions import InvalidInput
from ..validation import as_vector, finite_scalar, positive_scalar, unit_vector

#: Default gap [m] between the nearest hand geometry and the object at the start pose (the closing's default).
DEFAULT_STANDOFF = 1e-3

#: Number of hexadecimal digits of a candidate id (a 64-bit hash).
ID_LENGTH = 16

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class Candidate:
    r"""One grasp to try: a preshape and either an approach or an explicit palm pose.

    With an approach :math:`a`, the palm pose is :meth:`egws.closing.ClosingScene.approach_pose`'s: the hand,
    preshaped and rolled by :math:`\rho` about :math:`a`, slides along the line :math:`c - s\,a` through the centre
    of mass :math:`c` until its nearest geometry is ``standoff`` from the object; the palm origin is then shifted by
    ``offset`` (as :func:`egws.reproduce.case_pose` does).

    Attributes
    ----------
    preshape
        Preshape name (``"spherical"``, ``"pinch"``, ``"flexion"``...).
    approach
        Approach direction in the object frame, unit, shape (3,), or ``None`` for a candidate given by ``pose``.
    roll
        Roll :math:`\rho` of the palm about the approach direction [rad].
    offset
        Shift of the palm origin after the approach [m], shape (3,), in the object frame.
    standoff
        Gap :math:`\epsilon \ge 0` [m] between the nearest hand geometry and the object at the start pose.
    pose
        Explicit palm pose in the object frame, 16 floats (the (4, 4) matrix row by row), or ``None``.
    offset_line
        With an approach: ``offset`` shifts the approach line, :math:`c + \delta - s\,a`, and the hand slides to
        ``standoff`` along it (``line_offset`` of :meth:`~egws.closing.ClosingScene.approach_pose`; it never
        starts inside the object), instead of shifting the palm after the slide through :math:`c` (``False``).

    Raises
    ------
    InvalidInput
        Neither or both of ``approach`` and ``pose``, a zero or non-finite approach, a non-finite roll, offset or
        pose, or a negative standoff.
    """

    preshape: str
    approach: Vector3 | None = None
    roll: float = 0.0
    offset: Vector3 = (0.0, 0.0, 0.0)
    standoff: float = DEFAULT_STANDOFF
    pose: tuple[float, ...] | None = None
    offset_line: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.preshape, str) or not self.preshape:
            raise InvalidInput(f"preshape must be a non-empty name, got {self.preshape!r}")
        if (self.approach is None) == (self.pose is None):
            raise InvalidInput("a candidate needs exactly one of approach and pose")
        if self.approach is not None:
            object.__setattr__(self, "approach", tuple(unit_vector(self.approach, "approach", InvalidInput).tolist()))
        if self.pose is not None:
            object.__setattr__(self, "pose", _floats(self.pose, 16, "pose"))
        object.__setattr__(self, "offset", _floats(self.offset, 3, "offset"))
        object.__setattr__(self, "roll", finite_scalar(self.roll, "roll", unit="rad"))
        object.__setattr__(self, "standoff", positive_scalar(self.standoff, "standoff", allow_zero=True, unit="m"))

    @classmethod
    def from_pose(cls, preshape: str, pose: Any) -> Candidate:
        """A candidate at an explicit palm pose, shape (4, 4), in the object frame."""
        matrix = np.asarray(pose, dtype=float)
        if matrix.shape != (4, 4):
            raise InvalidInput(f"pose must have shape (4, 4), got {matrix.shape}")
        return cls(preshape, pose=tuple(matrix.ravel().tolist()))

    @cached_property
    def id(self) -> str:
        """Stable id: the first :data:`ID_LENGTH` hex digits of a BLAKE2b hash of the exact field values."""
        fields = (self.preshape, self.approach, self.roll, self.offset, self.standoff, self.pose)
        text = repr((*fields, "offset_line") if self.offset_line else fields)  # earlier ids unchanged
        return hashlib.blake2b(text.encode(), digest_size=ID_LENGTH // 2).hexdigest()

    def palm_pose(self, scene: Any) -> np.ndarray:
        """The palm pose in the object frame, shape (4, 4), for a :class:`~egws.closing.ClosingScene`.

        Raises
        ------
        InvalidInput
            The approach misses the object (see :meth:`~egws.closing.ClosingScene.approach_pose`).
        """
        if self.pose is None:
            shifts = {"line_offset": self.offset} if self.offset_line else {"offset": self.offset}
            return np.array(
                scene.approach_pose(self.preshape, self.approach, self.roll, clearance=self.standoff, **shifts)
            )
        pose = np.array(self.pose, dtype=float).reshape(4, 4)
        pose[:3, 3] += self.offset
        return pose

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description, with the id."""
        return {
            "id": self.id,
            "preshape": self.preshape,
            "approach": None if self.approach is None else list(self.approach),
            "roll": self.roll,
            "offset": list(self.offset),
            "standoff": self.standoff,
            "pose": None if self.pose is None else list(self.pose),
            "offset_line": self.offset_line,
        }


def _floats(values: Any, count: int, name: str) -> tuple[float, ...]:
    """``values`` (any shape with ``count`` entries) as a tuple of finite floats."""
    return tuple(as_vector(np.ravel(values), name, count, error=InvalidInput).tolist())


def candidate_ids(candidates: Sequence[Candidate]) -> np.ndarray:
    """The ids of ``candidates``, shape (N,), fixed-width strings."""
    return np.array([c.id for c in candidates], dtype=f"U{ID_LENGTH}")
