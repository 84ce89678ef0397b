r"""The Barrett BH8: its URDF, spread preshapes, the paper's grasp names, coupled configurations and the loader."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..exceptions import InvalidInput
from ..validation import as_vector
from .model import Hand
from .preshape import FingerClosing, Preshape, PreshapeFactory
from .torque import TorqueLimits
from .urdf import packaged_urdf

__all__ = [
    "BARRETT_DISTAL_RATIO",
    "BARRETT_GRASP_PRESHAPES",
    "BARRETT_PAPER_GRASPS",
    "BARRETT_PRESHAPES",
    "BARRETT_SPREAD_PRESHAPES",
    "BARRETT_TORQUE_LIMIT",
    "barrett_coupled_q",
    "barrett_hand",
    "barrett_preshape",
    "barrett_urdf_path",
]

#: Barrett BH8: the distal joint turns this fraction of the proximal angle while the TorqueSwitch is engaged
#: (125:1 proximal versus 375:1 distal gearing on one flexion motor).
BARRETT_DISTAL_RATIO = 1.0 / 3.0

#: Barrett BH8 preshapes: spread angle [rad] of F1 and F2 for each classical preshape.
BARRETT_SPREAD_PRESHAPES: dict[str, float] = {
    "two_opp_one": 0.0,
    "circle": math.pi / 3.0,
    "t_shape": math.pi / 2.0,
    "three_opp_palm": math.pi,
}

#: Grasp types named in the paper (Table 1 and 2) mapped onto :data:`BARRETT_SPREAD_PRESHAPES`.
BARRETT_PAPER_GRASPS: dict[str, str] = {"pinch": "t_shape", "spherical": "circle"}

#: The paper's grasp names (and the cylindrical grasp) mapped onto the Barrett preshapes of
#: :data:`BARRETT_SPREAD_PRESHAPES`.
BARRETT_GRASP_PRESHAPES: dict[str, str] = {**BARRETT_PAPER_GRASPS, "cylindrical": "two_opp_one"}

#: The paper's joint torque limit [N*m], the default of :func:`barrett_hand` (and the URDF effort).
BARRETT_TORQUE_LIMIT = 1.0

_BARRETT_URDF = "barrett_bh8.urdf"


def barrett_urdf_path() -> Path:
    """Return the path of the Barrett BH8 URDF shipped with egws (:func:`egws.hand.urdf.packaged_urdf`).

    Raises
    ------
    FileNotFoundError
        When the installation ships no ``barrett_bh8.urdf``.
    """
    return packaged_urdf(_BARRETT_URDF)


def _barrett_finger(k: int) -> FingerClosing:
    """Barrett finger ``fk``: proximal at rate 1, distal at :data:`BARRETT_DISTAL_RATIO`."""
    return FingerClosing(f"f{k}", (f"f{k}_proximal", f"f{k}_distal"), (1.0, BARRETT_DISTAL_RATIO))


def barrett_preshape(name: str) -> Preshape:
    r"""The Barrett BH8 preshape of a grasp name: ``"pinch"``, ``"spherical"`` or ``"cylindrical"``.

    =============== =============== ====== ==================================================================
    grasp           BH8 preshape    spread fingers that close
    =============== =============== ====== ==================================================================
    ``pinch``       ``t_shape``     90 deg F1, F2, F3: F1 and F2 face each other, F3 closes across them
    ``spherical``   ``circle``      60 deg F1, F2, F3, 120 deg apart
    ``cylindrical`` ``two_opp_one`` 0 deg  F1, F2 side by side, opposing F3
    =============== =============== ====== ==================================================================

    Both spread joints start at the spread angle, every flexion joint at 0; each finger drives its proximal joint
    at rate 1 and its distal joint at 1/3 (:data:`BARRETT_DISTAL_RATIO`). Two point contacts can never hold an
    object (it spins about the line through them), so the pinch closes F3 too: the paper's pinch grasps are
    force closure. For a two-finger pinch, build a :class:`Preshape` with F3 left out of ``closing``.

    Parameters
    ----------
    name
        A key of :data:`BARRETT_GRASP_PRESHAPES`.

    Returns
    -------
    Preshape
        The preshape, for hands with the Barrett joint names.

    Raises
    ------
    InvalidInput
        Unknown name (the message lists the valid ones).
    """
    if name not in BARRETT_GRASP_PRESHAPES:
        raise InvalidInput(f"unknown Barrett preshape {name!r}; valid names: {', '.join(BARRETT_GRASP_PRESHAPES)}")
    bh8 = BARRETT_GRASP_PRESHAPES[name]
    spread = BARRETT_SPREAD_PRESHAPES[bh8]
    return Preshape(
        name=name,
        spread=spread,
        start={"f1_spread": spread, "f2_spread": spread},
        closing=tuple(_barrett_finger(k) for k in (1, 2, 3)),
        description=f"Barrett {bh8} (spread {math.degrees(spread):.0f} deg), every finger closing.",
    )


class _BarrettPreshape:
    """A picklable preshape factory for one Barrett grasp name (hands with preshapes must pickle)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __call__(self, hand: Hand) -> Preshape:
        return barrett_preshape(self.name)

    def __repr__(self) -> str:
        return f"barrett_preshape({self.name!r})"


#: The preshapes a Barrett hand knows besides ``"flexion"``: ``{grasp name: factory(hand)}``.
BARRETT_PRESHAPES: dict[str, PreshapeFactory] = {name: _BarrettPreshape(name) for name in BARRETT_GRASP_PRESHAPES}


def barrett_hand(torque_limits: TorqueLimits = BARRETT_TORQUE_LIMIT) -> Hand:
    """Load the Barrett BH8 of egws (:func:`barrett_urdf_path`) with the paper's 1 N*m on every joint.

    Parameters
    ----------
    torque_limits
        As in :meth:`Hand.from_urdf`; default :data:`BARRETT_TORQUE_LIMIT` (the URDF effort is the same).

    Returns
    -------
    Hand
        Fingers ``f1``, ``f2`` (spread, proximal, distal) and ``f3`` (proximal, distal); palm frame ``palm``;
        preshapes pinch, spherical, cylindrical and flexion.
    """
    return Hand.from_urdf(
        barrett_urdf_path(), torque_limits, palm_frame="palm", package_dirs=[], preshapes=BARRETT_PRESHAPES
    )


def barrett_coupled_q(
    hand: Hand,
    spread: float,
    proximal: np.ndarray | Sequence[float],
    distal: np.ndarray | Sequence[float] | None = None,
) -> np.ndarray:
    r"""Return a Barrett BH8 configuration that obeys the real hand's coupling.

    The real BH8 has four motors: one spread motor driving F1 and F2 symmetrically in opposite senses, and one
    flexion motor per finger.  F1 and F2 share the spread motor: ``f1_spread = f2_spread = spread`` (the URDF
    axes turn them in opposite senses).  Each flexion motor drives its proximal joint and, through the
    TorqueSwitch, the distal joint at :data:`BARRETT_DISTAL_RATIO` of the proximal angle:

    .. math:: \theta_{k,\mathrm{distal}} = \theta_{k,\mathrm{proximal}} / 3 \quad (k = 1, 2, 3)

    unless ``distal`` is given, as after the proximal link of a finger is blocked and its distal joint keeps
    closing alone.  egws analyses the paper's independent-joint model (three joints per finger with
    :math:`\pm 1` N*m; our URDF has eight joints because F3 has no spread joint); this function gives coupled
    configurations for a closing simulation.

    Parameters
    ----------
    hand
        A hand with the Barrett joint names (``f1_spread``, ..., ``f3_distal``).
    spread
        Spread angle of F1 and F2 [rad], in [0, pi]; see :data:`BARRETT_SPREAD_PRESHAPES`.
    proximal
        Proximal angles of F1, F2, F3, shape (3,) [rad].
    distal
        Distal angles of F1, F2, F3, shape (3,) [rad]; default ``proximal / 3``.

    Returns
    -------
    numpy.ndarray
        Configuration, shape (nq,) [rad].

    Raises
    ------
    InvalidInput
        Wrong shapes, non-finite values, or a value outside the joint limits.
    LinkNotFound
        ``hand`` lacks a Barrett joint name.
    """
    s = float(spread)
    prox = as_vector(proximal, "proximal", 3, error=InvalidInput)
    dist = prox * BARRETT_DISTAL_RATIO if distal is None else as_vector(distal, "distal", 3, error=InvalidInput)
    values = {"f1_spread": s, "f2_spread": s}
    for k in range(3):
        values[f"f{k + 1}_proximal"] = float(prox[k])
        values[f"f{k + 1}_distal"] = float(dist[k])
    q = hand.q_from_dict(values)
    outside = hand.joints_outside_limits(q)
    if outside:
        raise InvalidInput(f"Barrett joint values outside their limits: {list(outside)}")
    return q
