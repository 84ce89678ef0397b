"""Preshapes: resolving a preshape name for a hand, and the names a closing accepts.

The preshape types (:class:`~egws.hand.FingerClosing`, :class:`~egws.hand.Preshape`) and each hand's named
preshapes (:meth:`egws.hand.Hand.preshape`) belong to the hand package; they are re-exported here, where the old
module ``egws.closing`` had them.
"""

from __future__ import annotations

from ..exceptions import InvalidInput
from ..hand import (
    BARRETT_GRASP_PRESHAPES,
    CLOSE,
    FLEXION,
    FingerClosing,
    Hand,
    Preshape,
    barrett_preshape,
    flexion_preshape,
)

__all__ = [
    "BARRETT_GRASP_PRESHAPES",
    "CLOSE",
    "FLEXION",
    "FingerClosing",
    "Preshape",
    "barrett_preshape",
    "flexion_preshape",
    "preshape_names",
    "resolve_preshape",
]


def preshape_names(hand: Hand | None = None) -> tuple[str, ...]:
    """Preshape names :func:`resolve_preshape` accepts for ``hand`` (:attr:`egws.hand.Hand.preshape_names`).

    Without a hand: those of the default hand, the Barrett BH8 (its grasps, ``"flexion"`` and ``"close"``).
    """
    return (*BARRETT_GRASP_PRESHAPES, FLEXION, CLOSE) if hand is None else hand.preshape_names


def resolve_preshape(hand: Hand, preshape: str | Preshape) -> Preshape:
    """Return ``preshape`` itself, or the hand's preshape of that name (:meth:`egws.hand.Hand.preshape`).

    Parameters
    ----------
    hand
        The hand whose preshape a name means.
    preshape
        A :class:`~egws.hand.Preshape` or one of ``hand.preshape_names``.

    Returns
    -------
    Preshape
        The preshape.

    Raises
    ------
    InvalidInput
        Not a name or a Preshape, or a name the hand does not know; the message lists the hand's names.
    """
    if isinstance(preshape, Preshape):
        return preshape
    if not isinstance(preshape, str):
        raise InvalidInput(f"preshape must be a name or a Preshape, got {type(preshape).__name__}")
    return hand.preshape(preshape)
