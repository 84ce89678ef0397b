r"""Continuous contact engagement: a link's share of the grasp as a smooth function of its gap to the object.

A link at gap :math:`d` [m] from the object takes the weight :math:`w(d) = \omega(\varphi(d))`, an exponential of
the gap beyond the contact tolerance :math:`d_0`, cut smoothly to exactly 0 where it is already negligible. With
:math:`u = \max(d - d_0, 0)`, the decay length :math:`\lambda` [m] and :math:`\varepsilon` =
:data:`~egws.tolerances.Tolerances.engagement` (the weight below which the evaluation leaves a contact out),

.. math::

    \varphi(u) = \begin{cases} u^2 / (2 \lambda^2) & u \le \lambda \\ u / \lambda - 1/2 & u > \lambda \end{cases}
    \qquad
    \omega(\varphi) = \frac{e^{-\varphi} - \varepsilon (1 + \varphi_c - \varphi)}{1 - \varepsilon (1 + \varphi_c)}
    \ (\varphi < \varphi_c), \quad 0 \ (\varphi \ge \varphi_c), \qquad \varphi_c = \ln (1 / \varepsilon).

:math:`\varphi` is :math:`C^1` (0 up to :math:`d_0`, quadratic over one decay length, then linear of slope
:math:`1 / \lambda`), and so is :math:`\omega`: its derivative :math:`(\varepsilon - e^{-\varphi}) / (1 - \varepsilon
(1 + \varphi_c))` vanishes at the cut :math:`\varphi_c`, where :math:`e^{-\varphi} = \varepsilon`. The weight is 1
up to :math:`d_0` (a link of a closing finger stops at :math:`d_0 / 2`, :data:`TARGET_FRACTION`), falls monotonically,
and is exactly 0 from the band :math:`b = d_0 + \lambda (\varphi_c + 1/2)` on: the band fixes
:math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` (:func:`decay_length`).

Its logarithmic derivative is bounded wherever the weight is not negligible:

.. math::

    \left| \frac{d \ln w}{d d} \right| = \varphi'(u)\, \frac{e^{-\varphi} - \varepsilon}
    {e^{-\varphi} - \varepsilon (1 + \varphi_c - \varphi)} \le \frac{1}{\lambda}\, \frac{e^t - 1}{e^t - 1 - t},
    \quad t = \varphi_c - \varphi,

at most :math:`1.05 / \lambda` where :math:`e^{-\varphi} \ge 100 \varepsilon` (:math:`w \gtrsim 10^{-4}`) and
:math:`1.01 / \lambda` from :math:`10^{-3}` on. A Q
proportional to the weight of a fading link (its only contact in some direction) therefore changes by at most
:math:`|\Delta d| / \lambda` relative when the link's gap moves by :math:`\Delta d`, however small the weight; a
smoothstep reaching 0 at a finite gap has :math:`|w' / w| \to \infty` there. The evaluation leaves a contact of weight below
:math:`\varepsilon` out (:func:`egws.evaluation.bound_contacts`): a Q hanging on it is then under :math:`\varepsilon`
times its value at contact, at or below the smallest scale the conic backend resolves
(:func:`egws.backends.conic.resolution`, :attr:`~egws.tolerances.Tolerances.accuracy` = :math:`10^{-6}` times the
contacts' bound sum), which it reports as 0 already.
"""

from __future__ import annotations

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ..tolerances import TOL
from ..validation import finite_scalar

__all__ = [
    "CUT_EXPONENT",
    "DEFAULT_ENGAGEMENT_BAND",
    "TARGET_FRACTION",
    "check_band",
    "decay_length",
    "engagement",
    "engagement_slope",
]

#: :math:`\varphi_c = \ln(1 / \varepsilon)`, :math:`\varepsilon` = :attr:`~egws.tolerances.Tolerances.engagement`:
#: the exponent at which the weight is cut to exactly 0 (13.8).
CUT_EXPONENT = float(np.log(1.0 / TOL.engagement))

#: Default engagement band :math:`b` [m]: a link farther than this from the object takes no load. With the contact
#: tolerance (0.1 mm) it gives the decay length :math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` = 0.133 mm
#: (:func:`decay_length`): rounding a pose to 9 significant digits moves a link's gap by about 1e-10 m (6e-11 to
#: 7e-11 m on the grasps measured in docs/closing.md), so a Q that hangs on a fading link moves by at most 7.5e-7
#: relative, within the 1e-6 issue 20 asks. The weight is 0.5 at 0.26 mm, 0.08 at 0.5 mm, 1.9e-3 at 1 mm (a
#: knuckle left at the approach clearance, :data:`~egws.closing.DEFAULT_CLEARANCE`) and 1e-6 at 1.85 mm. A 3 mm
#: band (0.203 mm) brought the planner validation's probe contacts from 86 % to 74 % of loads within +-25 %
#: (docs/closing.md): links a millimetre away weighed too much.
DEFAULT_ENGAGEMENT_BAND = 2e-3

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


def decay_length(full: float, band: float) -> float:
    r"""The decay length :math:`\lambda = (b - d_0) / (\varphi_c + 1/2)` [m] of the band ``band`` beyond ``full``."""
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


def engagement(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    r"""The weight :math:`w(d) \in [0, 1]` of gaps ``gap`` [m] (any shape): 1 up to ``full``, 0 from ``band`` on.

    See the module docstring; ``full`` is :math:`d_0`, ``band`` :math:`b > d_0`.
    """
    phi, _ = _exponent(gap, full, band)
    eps = TOL.engagement
    raw = np.exp(-phi) - eps * (1.0 + CUT_EXPONENT - phi)
    out: FloatArray = np.where(phi < CUT_EXPONENT, np.maximum(raw, 0.0), 0.0) / (1.0 - eps * (1.0 + CUT_EXPONENT))
    return out


def engagement_slope(gap: FloatArray | float, full: float, band: float) -> FloatArray:
    r"""The derivative :math:`w'(d)` [1/m] of :func:`engagement`: :math:`(\varepsilon - e^{-\varphi}) \varphi'(d)
    / (1 - \varepsilon (1 + \varphi_c))`, 0 up to ``full`` and from ``band`` on."""
    phi, slope = _exponent(gap, full, band)
    eps = TOL.engagement
    out: FloatArray = np.where(phi < CUT_EXPONENT, (eps - np.exp(-phi)) * slope, 0.0) / (
        1.0 - eps * (1.0 + CUT_EXPONENT)
    )
    return out
