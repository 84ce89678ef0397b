r"""The force models: how a closed hand's contacts are bounded, which backend solves them, which contacts enter.

A force model is one entry of :data:`FORCE_MODELS`, not a string compared in the analyzer:

- ``"coupled"`` (the default, the physical model): the contacts of a finger share its joint (or motor) torques,

  .. math:: \tau_{\min} \le \sum_i J_i^T f_i \le \tau_{\max},

  a :class:`~egws.limits.ForceLimits` on the exact Coulomb cones, so only the ``conic`` backend solves it; a link
  touching along a line or a face enters as its patch contacts (they share the link's joints, so the corners of a
  patch cannot each use the full torques).
- ``"paper"``: one bound :math:`f_{c,\max}` per contact from eq. (4) of the paper, the friction pyramid of ``gws``
  aggregated over the contacts; any backend (``hull`` by default), one closest point per link.

Importing this module imports no robot library: the coupled limits are built by
:data:`egws.hand.transmission.TORQUE_MODELS`, imported when they are first needed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .exceptions import InvalidInput
from .validation import check_choice

if TYPE_CHECKING:
    from .hand import Hand
    from .limits import ContactKinematics, ForceLimits

__all__ = ["DEFAULT_FORCE_MODEL", "FORCE_MODELS", "TORQUE_MODEL_NAMES", "ForceModel", "check_force_model"]

#: The physical model, the default of :class:`~egws.settings.Settings`.
DEFAULT_FORCE_MODEL = "coupled"

#: The places the coupled model's torque limits can sit: the keys of :data:`egws.hand.transmission.TORQUE_MODELS`
#: (a test keeps them equal), written out so that checking a setting imports no robot library.
TORQUE_MODEL_NAMES: tuple[str, ...] = ("joints", "motors")

#: ``limits(hand, kinematics, palm_max_force, torque_model)``: a force model's shared limits, or None.
LimitsRule = Callable[["Hand", "Sequence[ContactKinematics]", float, str], "ForceLimits | None"]


def _coupled_limits(
    hand: Hand, kinematics: Sequence[ContactKinematics], palm_max_force: float, torque_model: str
) -> ForceLimits:
    """The coupled model's limits: the torque model's rows (joints or motors) on the contact forces."""
    from .hand.transmission import TORQUE_MODELS

    return TORQUE_MODELS[torque_model](hand, kinematics, palm_max_force)


def _no_limits(hand: Hand, kinematics: Sequence[ContactKinematics], palm_max_force: float, torque_model: str) -> None:
    """The paper's model: no shared limits, each contact carries its own bound of eq. (4)."""
    return None


@dataclass(frozen=True)
class ForceModel:
    """One force model: its default backend, the backends and torque models it admits, and its limits.

    Attributes
    ----------
    name
        The key in :data:`FORCE_MODELS` (``--force-model``).
    description
        One line for ``--help`` and the docs.
    default_method
        The backend used unless ``method`` says otherwise.
    methods
        The backends that can solve the model (``None``: every backend of :data:`egws.backends.BACKENDS`).
    torque_models
        The torque models the model admits (only the coupled model reads them).
    patches
        Whether a closed link enters as its patch contacts by default (else one closest point per link).
    engagement_band
        The closing's engagement band [m] by default (:mod:`egws.closing.engagement`; 0: none, contacts within the
        0.1 mm tolerance of weight 1). The coupled model's is
        :data:`~egws.closing.engagement.DEFAULT_ENGAGEMENT_BAND` (a test keeps them equal), written out so that
        checking a setting imports no robot library.
    limits
        ``limits(hand, kinematics, palm_max_force, torque_model)``: the shared force limits of the model's
        contacts, or None where each contact's own bound of eq. (4) is all there is.
    """

    name: str
    description: str
    default_method: str
    methods: tuple[str, ...] | None
    torque_models: tuple[str, ...]
    patches: bool
    limits: LimitsRule
    engagement_band: float = 0.0

    def check_method(self, method: str) -> str:
        """Return ``method`` if this model can be solved with it, else raise :class:`InvalidInput`."""
        if self.methods is not None and method not in self.methods:
            raise InvalidInput(
                f"force_model={self.name!r} needs method={' or '.join(map(repr, self.methods))}, got method={method!r}"
            )
        return method

    def check_torque_model(self, torque_model: str) -> str:
        """Return ``torque_model`` if this model reads it, else raise :class:`InvalidInput`."""
        check_choice(torque_model, "torque_model", TORQUE_MODEL_NAMES)
        if torque_model not in self.torque_models:
            raise InvalidInput(
                f"torque_model={torque_model!r} needs force_model='coupled' (the paper's bounds of eq. (4) sit on "
                f"the joints), got force_model={self.name!r}"
            )
        return torque_model


#: The force models by name (the default is :data:`DEFAULT_FORCE_MODEL`).
FORCE_MODELS: dict[str, ForceModel] = {
    "paper": ForceModel(
        "paper",
        "the paper's per-contact bounds of eq. (4), friction pyramids aggregated by --gws",
        default_method="hull",
        methods=None,
        torque_models=("joints",),
        patches=False,
        limits=_no_limits,
    ),
    "coupled": ForceModel(
        "coupled",
        "the contacts of a finger share its joint torques, exact cones: the force a real hand resists",
        default_method="conic",
        methods=("conic",),
        torque_models=TORQUE_MODEL_NAMES,
        patches=True,
        limits=_coupled_limits,
        engagement_band=5e-4,
    ),
}


def check_force_model(name: str) -> ForceModel:
    """The :class:`ForceModel` named ``name``, or :class:`InvalidInput` listing the models."""
    return FORCE_MODELS[check_choice(name, "force_model", FORCE_MODELS)]
