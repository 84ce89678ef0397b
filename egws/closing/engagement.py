r"""Continuous contact engagement: a link's share of the grasp as a smooth function of its gap to the object.

A link at gap :math:`d` [m] from the object takes the weight

.. math::

    w(d) = \begin{cases} 1 & d \le d_0 \\ 1 - 3 x^2 + 2 x^3, \quad x = \dfrac{d - d_0}{b - d_0} & d_0 < d < b \\
    0 & d \ge b \end{cases}

with :math:`d_0` the closing's contact tolerance :math:`\tau` (a link of a closing finger stops at
:math:`\tau / 2`, :data:`TARGET_FRACTION`, and weighs 1) and :math:`b` the engagement band
(:data:`DEFAULT_ENGAGEMENT_BAND`). :math:`w` is :math:`C^1` (a smoothstep: :math:`w' = 0` at both ends), monotone,
and Lipschitz with constant :math:`3 / (2 (b - d_0))` [1/m]. The evaluation (:mod:`egws.evaluation`) scales each
contact's capacity by its link's weight, so that a link coming into or out of reach changes Q continuously.
"""

from __future__ import annotations

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ..validation import finite_scalar

__all__ = [
    "DEFAULT_ENGAGEMENT_BAND",
    "TARGET_FRACTION",
    "check_band",
    "engagement",
    "engagement_slope",
]

#: Default engagement band :math:`b` [m]: a link farther than this from the object takes no load; from the contact
#: tolerance (0.1 mm) to here its weight falls smoothly from 1 to 0. Half the approach clearance
#: (:data:`~egws.closing.DEFAULT_CLEARANCE`, 1 mm): a knuckle left at that clearance is no contact, one pressed
#: closer by an offset pose enters continuously.
DEFAULT_ENGAGEMENT_BAND = 5e-4

#: A closing finger stops where its first link's gap equals this fraction of the tolerance (found by a converged
#: root-find, :func:`egws.closing.simulation.close_fingers`): the final joint values are a function of the pose.
TARGET_FRACTION = 0.5


def check_band(band: float | None, tolerance: float) -> float | None:
    """``band`` [m] validated against the contact ``tolerance`` [m]; None for None or 0 (no engagement).

    Without engagement a link is a contact when within ``tolerance``, of weight 1 (the hard rule).
    """
    if band is None:
        return None
    value = finite_scalar(band, "engagement_band", unit="m")
    if value == 0.0:
        return None
    if value <= tolerance:
        raise InvalidInput(
            f"engagement_band must be 0 (off) or exceed the contact tolerance {tolerance:g} m, got {value!r} [m]"
        )
    return value


def engagement(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    r"""The weight :math:`w(d) \in [0, 1]` of gaps ``gap`` [m] (any shape): 1 up to ``full``, 0 from ``band`` on.

    See the module docstring; ``full`` is :math:`d_0`, ``band`` :math:`b > d_0`.
    """
    x = np.clip((np.asarray(gap, dtype=float) - full) / (band - full), 0.0, 1.0)
    out: FloatArray = 1.0 - x * x * (3.0 - 2.0 * x)
    return out


def engagement_slope(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    r"""The derivative :math:`w'(d)` [1/m] of :func:`engagement`: :math:`-6 x (1 - x) / (b - d_0)`, 0 outside."""
    x = np.clip((np.asarray(gap, dtype=float) - full) / (band - full), 0.0, 1.0)
    out: FloatArray = -6.0 * x * (1.0 - x) / (band - full)
    return out
