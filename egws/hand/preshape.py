"""Preshapes: the start joint values of a grasp and the fingers that close, hand-independent values."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

from ..exceptions import InvalidInput
from ..validation import finite_scalar

if TYPE_CHECKING:
    from .model import Hand

__all__ = ["FLEXION", "FingerClosing", "Preshape", "PreshapeFactory", "flexion_preshape"]

#: Name of the hand-independent preshape of :func:`flexion_preshape`, known to every hand.
FLEXION = "flexion"


@dataclass(frozen=True)
class FingerClosing:
    r"""How one finger closes: its closing joints move together, driven by one motor angle :math:`t` [rad].

    Joint :math:`j` moves by :math:`\dot q_j = r_j \dot t` while it is free; the sign of the rate :math:`r_j`
    is the closing direction (+ toward the upper limit). A joint stops at its limit in that direction, or when
    a link it moves touches the object; the other joints of the finger carry on at their own rates (the
    Barrett TorqueSwitch: distal rate 1/3, still turning after the proximal link is blocked).

    Parameters
    ----------
    finger
        Finger name (:attr:`egws.hand.Finger.name`).
    joints
        Closing joints of the finger, in chain order.
    rates
        Rate :math:`r_j` of each joint (dimensionless, non-zero), same length as ``joints``.
    """

    finger: str
    joints: tuple[str, ...]
    rates: tuple[float, ...]

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        rates = tuple(float(r) for r in self.rates)
        if not joints:
            raise InvalidInput(f"finger {self.finger!r}: a closing needs at least one joint")
        if len(rates) != len(joints):
            raise InvalidInput(
                f"finger {self.finger!r}: one rate per joint is needed, got {len(rates)} for {len(joints)} joints"
            )
        if not all(math.isfinite(r) and r != 0.0 for r in rates):
            raise InvalidInput(f"finger {self.finger!r}: rates must be finite and non-zero, got {list(rates)}")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "rates", rates)


@dataclass(frozen=True)
class Preshape:
    r"""A preformed grasp: start joint values and the fingers that close.

    Joints not named in ``start`` start at :meth:`egws.hand.Hand.neutral`. Fingers not in ``closing`` stay at
    their start values (idle); their links still give contacts when they touch the object at the start pose.

    Parameters
    ----------
    name
        Preshape name, reported in :attr:`egws.closing.Grasp.preshape`.
    spread
        Spread angle [rad] of a hand with a spread preshape (the Barrett's F1 and F2), or None.
    start
        Start values ``{joint: value}`` [rad] (spread joints, a thumb's opposition joint, ...).
    closing
        One :class:`FingerClosing` per closing finger.
    description
        What the preshape is for.
    """

    name: str
    spread: float | None
    start: Mapping[str, float]
    closing: tuple[FingerClosing, ...]
    description: str = ""

    def __post_init__(self) -> None:
        start = {
            str(k): finite_scalar(v, f"start value of joint {k!r}", unit="rad") for k, v in dict(self.start).items()
        }
        closing = tuple(self.closing)
        fingers = [c.finger for c in closing]
        if len(set(fingers)) != len(fingers):
            raise InvalidInput(f"preshape {self.name!r}: a finger appears twice in closing: {fingers}")
        object.__setattr__(self, "start", MappingProxyType(start))
        object.__setattr__(self, "closing", closing)

    def key(self) -> tuple[object, ...]:
        """Hashable identity of the preshape (name, start values, closing), for caches."""
        return (self.name, self.spread, tuple(sorted(self.start.items())), self.closing)

    def __reduce__(self) -> tuple[object, ...]:  # a MappingProxyType does not pickle
        return (Preshape, (self.name, self.spread, dict(self.start), self.closing, self.description))


#: Builds a hand's named preshape for that hand (:meth:`egws.hand.Hand.preshape`).
PreshapeFactory = Callable[["Hand"], Preshape]


def flexion_preshape(
    hand: Hand,
    *,
    start: Mapping[str, float] | None = None,
    closing: Mapping[str, Sequence[str] | Mapping[str, float]] | None = None,
    name: str = FLEXION,
) -> Preshape:
    """A hand-independent preshape: every flexion joint of every finger closes at rate +1.

    By default a finger's flexion joints are all its joints except the first when it has three or more (that
    first joint being its abduction or spread joint, as on the Barrett F1/F2 and every Allegro finger); they
    close toward their upper limits. Pass ``closing`` to choose them.

    Parameters
    ----------
    hand
        The hand whose fingers close.
    start
        Start joint values [rad]; others start at :meth:`Hand.neutral` (for the Allegro thumb, set
        ``joint_12.0`` near its upper limit to oppose the fingers).
    closing
        ``{finger: [joints]}`` (rate +1 each) or ``{finger: {joint: rate}}`` (sign = direction), for the
        fingers that close; the others stay idle. Default: every finger, as above.
    name
        Preshape name.

    Returns
    -------
    Preshape
        The preshape (``spread`` None).
    """
    if closing is None:
        spec: dict[str, Mapping[str, float]] = {
            f.name: dict.fromkeys(f.joint_names[1:] if f.n_joints >= 3 else f.joint_names, 1.0) for f in hand.fingers
        }
    else:
        spec = {
            finger: dict(joints) if isinstance(joints, Mapping) else dict.fromkeys(joints, 1.0)
            for finger, joints in closing.items()
        }
    return Preshape(
        name=name,
        spread=None,
        start=dict(start or {}),
        closing=tuple(FingerClosing(f, tuple(js), tuple(js.values())) for f, js in spec.items()),
        description="every flexion joint closes toward its upper limit",
    )
