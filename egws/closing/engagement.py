r"""Continuous contact engagement: a link's share of the grasp as a smooth function of its gap to the object.

A link at gap :math:`d` [m] from the object takes a weight :math:`w(d) \in [0, 1]`: 1 up to the contact tolerance
:math:`d_0` (a link of a closing finger stops at :math:`d_0 / 2`, :data:`TARGET_FRACTION`), 0 from the engagement
band :math:`b` on, monotone and :math:`C^1` between. The evaluation (:mod:`egws.evaluation`) scales each contact's
capacity by its link's weight, so that a link coming into or out of reach changes Q continuously. Two laws
(:data:`ENGAGEMENT_LAWS`, ``Settings.engagement_law``):

``smoothstep`` (the default), over a band of 0.5 mm (:data:`DEFAULT_ENGAGEMENT_BAND`):

.. math::

    w(d) = 1 - 3 x^2 + 2 x^3, \quad x = \operatorname{clip}\left(\frac{d - d_0}{b - d_0}, 0, 1\right),

Lipschitz with constant :math:`3 / (2 (b - d_0))` [1/m]; its logarithmic derivative :math:`2 / (b - d)` grows without
bound at the band's end, and so does the relative change of a Q that hangs on a link there.

``exponential``, over a band of 2 mm (:data:`EXPONENTIAL_BAND`): with :math:`u = \max(d - d_0, 0)`, the decay
length :math:`\lambda` [m] and :math:`\varepsilon` = :attr:`~egws.tolerances.Tolerances.engagement` (the weight
below which the evaluation leaves a contact out), :math:`w = \omega(\varphi(u))`,

.. math::

    \varphi(u) = \begin{cases} u^2 / (2 \lambda^2) & u \le \lambda \\ u / \lambda - 1/2 & u > \lambda \end{cases}
    \qquad
    \omega(\varphi) = \frac{e^{-\varphi} - \varepsilon (1 + \varphi_c - \varphi)}{1 - \varepsilon (1 + \varphi_c)}
    \ (\varphi < \varphi_c), \quad 0 \ (\varphi \ge \varphi_c), \qquad \varphi_c = \ln (1 / \varepsilon).

:math:`\varphi` is :math:`C^1` (0 up to :math:`d_0`, quadratic over one decay length, then linear of slope
:math:`1 / \lambda`), and so is :math:`\omega`: its derivative :math:`(\varepsilon - e^{-\varphi}) / (1 - \varepsilon
(1 + \varphi_c))` vanishes at the cut :math:`\varphi_c`, where :math:`e^{-\varphi} = \varepsilon`; the weight is
exactly 0 from :math:`b = d_0 + \lambda (\varphi_c + 1/2)` on, so the band fixes
:math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` (:func:`decay_length`). Its logarithmic derivative is bounded
wherever the weight is not negligible:

.. math::

    \left| \frac{d \ln w}{d d} \right| = \varphi'(u)\, \frac{e^{-\varphi} - \varepsilon}
    {e^{-\varphi} - \varepsilon (1 + \varphi_c - \varphi)} \le \frac{1}{\lambda}\, \frac{e^t - 1}{e^t - 1 - t},
    \quad t = \varphi_c - \varphi,

at most :math:`1.05 / \lambda` where :math:`w \gtrsim 10^{-4}` and :math:`1.01 / \lambda` from :math:`10^{-3}` on.
A Q proportional to the weight of a fading link therefore changes by at most :math:`|\Delta d| / \lambda` relative
when the link's gap moves by :math:`\Delta d`, however small the weight. The evaluation leaves a contact of weight
below :math:`\varepsilon` out (:func:`egws.evaluation.bound_contacts`): a Q hanging on it is then under
:math:`\varepsilon` times its value at contact, at or below the smallest scale the conic backend resolves
(:func:`egws.backends.conic.resolution`, :attr:`~egws.tolerances.Tolerances.accuracy` = :math:`10^{-6}` times the
contacts' bound sum), which it reports as 0 already. The price of a bounded :math:`|d \ln w / dd|`: no weight can fall
faster than :math:`e^{-d / \lambda}`, so links a millimetre away stay (weak) contacts (docs/closing.md has what that
costs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ..tolerances import TOL
from ..validation import check_choice, finite_scalar

__all__ = [
    "CUT_EXPONENT",
    "DEFAULT_ENGAGEMENT_BAND",
    "DEFAULT_ENGAGEMENT_LAW",
    "ENGAGEMENT_LAWS",
    "EXPONENTIAL_BAND",
    "TARGET_FRACTION",
    "EngagementLaw",
    "check_band",
    "decay_length",
    "engagement",
    "engagement_slope",
]

#: :math:`\varphi_c = \ln(1 / \varepsilon)`, :math:`\varepsilon` = :attr:`~egws.tolerances.Tolerances.engagement`:
#: the exponent at which the exponential law's weight is cut to exactly 0 (13.8).
CUT_EXPONENT = float(np.log(1.0 / TOL.engagement))

#: Default engagement band :math:`b` [m] of the default (smoothstep) law: a link farther than this from the object
#: takes no load; from the contact tolerance (0.1 mm) to here its weight falls smoothly from 1 to 0. Half the
#: approach clearance (:data:`~egws.closing.DEFAULT_CLEARANCE`, 1 mm): a knuckle left at that clearance is no
#: contact, one pressed closer by an offset pose enters continuously.
DEFAULT_ENGAGEMENT_BAND = 5e-4

#: Default band [m] of the exponential law. With the contact tolerance (0.1 mm) it gives the decay length
#: :math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` = 0.133 mm (:func:`decay_length`): rounding a pose to 9
#: significant digits moves a link's gap by about 1e-10 m (4e-11 to 8e-11 m on the grasps of docs/closing.md), so a
#: Q that hangs on a fading link moves by at most 7.5e-7 relative, within the 1e-6 issue 20 asks. The weight is 0.5
#: at 0.26 mm, 0.08 at 0.5 mm, 1.9e-3 at 1 mm (a knuckle left at the approach clearance) and 1e-6 at 1.85 mm. A 3 mm
#: band (0.203 mm) brought the planner validation's probe contacts from 86 % to 74 % of loads within +-25 %.
EXPONENTIAL_BAND = 2e-3

#: A closing finger stops where its first link's gap equals this fraction of the tolerance (found by a converged
#: root-find, :func:`egws.closing.simulation.close_fingers`): the final joint values are a function of the pose.
TARGET_FRACTION = 0.5

#: A law's weight or slope of gaps [m] (any shape), given :math:`d_0` and :math:`b` [m].
LawFunction = Callable[[FloatArray | float, float, float], FloatArray]


@dataclass(frozen=True)
class EngagementLaw:
    """One engagement law of :data:`ENGAGEMENT_LAWS`: its weight :math:`w(d)`, slope :math:`w'(d)` [1/m], band [m]."""

    name: str
    description: str
    weight: LawFunction
    slope: LawFunction
    default_band: float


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


def _smoothstep(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    x = np.clip((np.asarray(gap, dtype=float) - full) / (band - full), 0.0, 1.0)
    out: FloatArray = 1.0 - x * x * (3.0 - 2.0 * x)
    return out


def _smoothstep_slope(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    x = np.clip((np.asarray(gap, dtype=float) - full) / (band - full), 0.0, 1.0)
    out: FloatArray = -6.0 * x * (1.0 - x) / (band - full)
    return out


def decay_length(full: float, band: float) -> float:
    r"""The exponential law's decay length :math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` [m] beyond ``full``."""
    return (band - full) / (CUT_EXPONENT + 0.5)


def _exponent(gap: FloatArray | float, full: float, band: float) -> tuple[FloatArray, FloatArray]:
    r""":math:`\varphi` and :math:`d\varphi / dd` [1/m] of ``gap`` [m] (see the module docstring)."""
    scale = decay_length(full, band)
    d = np.asarray(gap, dtype=float)
    u = np.maximum((d - full) / scale, 0.0)  # in decay lengths
    quadratic = u <= 1.0
    phi = np.where(d < band, np.where(quadratic, 0.5 * u * u, u - 0.5), CUT_EXPONENT)  # exactly 0 from the band on
    slope = np.where(quadratic, u, 1.0) / scale
    return phi, slope


def _exponential(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    phi, _ = _exponent(gap, full, band)
    eps = TOL.engagement
    raw = np.exp(-phi) - eps * (1.0 + CUT_EXPONENT - phi)
    out: FloatArray = np.where(phi < CUT_EXPONENT, np.maximum(raw, 0.0), 0.0) / (1.0 - eps * (1.0 + CUT_EXPONENT))
    return out


def _exponential_slope(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    phi, slope = _exponent(gap, full, band)
    eps = TOL.engagement
    out: FloatArray = np.where(phi < CUT_EXPONENT, (eps - np.exp(-phi)) * slope, 0.0) / (
        1.0 - eps * (1.0 + CUT_EXPONENT)
    )
    return out


#: The engagement laws by name (module docstring); ``Settings.engagement_law``, CLI ``--engagement-law``.
ENGAGEMENT_LAWS: dict[str, EngagementLaw] = {
    "smoothstep": EngagementLaw(
        "smoothstep",
        "1 - 3 x^2 + 2 x^3 over a 0.5 mm band: Lipschitz, |d ln w / dd| unbounded at the band's end",
        _smoothstep,
        _smoothstep_slope,
        DEFAULT_ENGAGEMENT_BAND,
    ),
    "exponential": EngagementLaw(
        "exponential",
        "exp(-d / lambda) beyond the tolerance, cut to 0 at 1e-6, over a 2 mm band: |d ln w / dd| <= 1.01 / lambda",
        _exponential,
        _exponential_slope,
        EXPONENTIAL_BAND,
    ),
}

#: The law of the physical model by default.
DEFAULT_ENGAGEMENT_LAW = "smoothstep"


def engagement(gap: FloatArray | float, full: float, band: float, law: str = DEFAULT_ENGAGEMENT_LAW) -> FloatArray:
    r"""The weight :math:`w(d) \in [0, 1]` of gaps ``gap`` [m] (any shape): 1 up to ``full``, 0 from ``band`` on.

    See the module docstring; ``full`` is :math:`d_0`, ``band`` :math:`b > d_0`, ``law`` a name of
    :data:`ENGAGEMENT_LAWS`.
    """
    return ENGAGEMENT_LAWS[check_choice(law, "engagement_law", ENGAGEMENT_LAWS)].weight(gap, full, band)


def engagement_slope(
    gap: FloatArray | float, full: float, band: float, law: str = DEFAULT_ENGAGEMENT_LAW
) -> FloatArray:
    r"""The derivative :math:`w'(d)` [1/m] of :func:`engagement`: 0 up to ``full`` and from ``band`` on.

    Smoothstep: :math:`-6 x (1 - x) / (b - d_0)`; exponential: :math:`(\varepsilon - e^{-\varphi}) \varphi'(d) /
    (1 - \varepsilon (1 + \varphi_c))`.
    """
    return ENGAGEMENT_LAWS[check_choice(law, "engagement_law", ENGAGEMENT_LAWS)].slope(gap, full, band)
