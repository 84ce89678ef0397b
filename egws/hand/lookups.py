"""The link and frame lookups of a hand, as members of :class:`~egws.hand.Hand`: the finger of a link, frame ids."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .fingers import Finger, FingerChains, frame_id

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["LinkLookups"]


class LinkLookups:
    """Members of :class:`~egws.hand.Hand` that look up links, collision objects and frames by name.

    The hand sets ``_model``, ``_geometry`` and ``_chains`` (:class:`~egws.hand.fingers.FingerChains`) in its
    constructor.
    """

    _model: pin.Model
    _geometry: pin.GeometryModel
    _chains: FingerChains

    def finger_of(self, link: str) -> Finger | None:
        """Return the finger that moves ``link``, None for the palm, links fixed to it and links of no finger.

        Raises LinkNotFound when ``link`` is not a link (for the Barrett, ``bh_base_link``, ``palm`` and
        ``f3_knuckle`` give None).
        """
        return self._chains.finger_of(link)

    def moving_finger(self, link: str) -> Finger | None:
        """Like :meth:`finger_of`, but InvalidHand for a link moved by joints of no finger."""
        return self._chains.moving_finger(link)

    def link_of_geometry(self, geometry: int | str) -> str:
        """Return the link carrying a collision object (index in :attr:`geometry` or name); else LinkNotFound."""
        return self._chains.geometry_link(self._geometry, geometry)

    def frame_id(self, frame: str) -> int:
        """Return a frame's index, a link first; LinkNotFound(kind="frame") listing the frames if absent."""
        return frame_id(self._model, frame)

    def link_frame_id(self, link: str) -> int:
        """Return a link's body-frame index; LinkNotFound(kind="link") listing the links if absent."""
        return self._chains.link_id(link)
