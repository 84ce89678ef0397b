r"""Gravity load (the paper's section 2.3): the heaviest object the grasp holds, for one direction and the worst one.

Gravity acts on every particle of the object; its resultant is the single force :math:`m g \hat g` [N] at the
centre of mass, i.e. the wrench :math:`w_g = [m g \hat g; 0]` about the centre of mass. The grasp holds the
object when it can produce :math:`-w_g`, so the allowable mass along :math:`\hat g` is

.. math::

    m_{\max}(\hat g) = \frac{1}{g} \max\{s \ge 0 : -s [\hat g; 0] \in \mathrm{GWS}\} \quad [\text{kg}],

and the safety factor of an object of mass :math:`m` is :math:`m_{\max} / m`. Over all directions, the worst
case is the zero-torque slice of the GWS, :math:`\{f : [f; 0] \in \mathrm{GWS}\} = \{f : A_f f \le b\}` with
:math:`A_f` the force columns of the H-representation: its inscribed radius about the origin,

.. math::

    \min_{\hat g} g\, m_{\max}(\hat g) = \min_k \frac{b_k}{\|A_{f,k}\|},

is reached for :math:`\hat g = -A_{f,k^*} / \|A_{f,k^*}\|` (gravity pushing straight through the nearest slice
facet).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import FloatArray, finite_or_none, frozen, unit_vector
from .backends import BACKENDS
from .closure import holds_nothing_along
from .exceptions import InvalidInput
from .gws import GraspWrenchSpace
from .limits import ForceLimits
from .tolerances import TOL
from .validation import check_choice, positive_scalar

#: Standard gravity [m/s^2].
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class GravityResult:
    r"""Allowable masses under gravity.

    Attributes
    ----------
    gravity_direction
        Unit direction of gravity in the object frame, shape (3,).
    allowable_mass
        :math:`m_{\max}` along that direction [kg] (``inf`` if the grasp holds any weight that way).
    mass
        The object's mass [kg], or ``None`` when not given.
    safety_factor
        ``allowable_mass / mass`` (``None`` without a mass).
    worst_allowable_mass
        The smallest allowable mass over every gravity direction [kg].
    worst_gravity_direction
        The direction that gives it, shape (3,); ``None`` when the grasp is not force closure (some direction
        then holds nothing), when no facet bounds the zero-torque slice, or when the worst case was not asked.
    gravity
        The gravitational acceleration used [m/s^2].
    """

    gravity_direction: FloatArray
    allowable_mass: float
    mass: float | None
    safety_factor: float | None
    worst_allowable_mass: float
    worst_gravity_direction: FloatArray | None
    gravity: float = STANDARD_GRAVITY

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``inf`` as ``None``)."""
        number = finite_or_none
        return {
            "gravity_direction": self.gravity_direction.tolist(),
            "mass": self.mass,
            "allowable_mass": number(self.allowable_mass),
            "safety_factor": number(self.safety_factor),
            "worst_allowable_mass": number(self.worst_allowable_mass),
            "worst_gravity_direction": (
                None if self.worst_gravity_direction is None else self.worst_gravity_direction.tolist()
            ),
        }


def gravity_wrench(direction: FloatArray) -> FloatArray:
    r"""Unit gravity wrench :math:`[\hat g; 0]` about the centre of mass, shape (6,)."""
    return np.concatenate([direction, np.zeros(3)])


def check_direction(direction: ArrayLike, name: str = "gravity direction") -> FloatArray:
    """A unit 3-vector from ``direction``; a zero, NaN or wrongly shaped input raises InvalidInput."""
    return unit_vector(direction, name, error=InvalidInput)


def check_mass(mass: float | None) -> float | None:
    """``mass`` [kg] as a float (or ``None``); anything but a finite positive number raises InvalidInput."""
    return None if mass is None else positive_scalar(mass, "mass", unit="kg")


def gravity_load(
    gws: GraspWrenchSpace,
    direction: ArrayLike,
    mass: float | None = None,
    *,
    gravity: float = STANDARD_GRAVITY,
    method: str = "hull",
    worst: bool = True,
    limits: ForceLimits | None = None,
) -> GravityResult:
    r"""Allowable mass along ``direction`` and over every direction (see the module docstring).

    Parameters
    ----------
    gws
        The grasp wrench space, whose reference point must be the object's centre of mass.
    direction
        Direction of gravity in the object frame, shape (3,) (normalised).
    mass
        Object mass [kg] for the safety factor.
    gravity
        Gravitational acceleration [m/s^2].
    method
        A backend of :data:`~egws.backends.BACKENDS`: ``"hull"`` or ``"lp"`` (the linearised GWS) or ``"conic"``
        (exact cones, with the same force limits). The worst direction comes from the same set: the hull's
        H-representation for the linearised set, sampled and refined exact rays for the cones
        (:meth:`~egws.backends.base.Backend.worst_force`).
    limits
        Linear force limits for ``method="conic"`` (the coupled joint torques of :func:`egws.limits.coupled_limits`);
        default those of the GWS's aggregation.
    worst
        Also compute the worst direction (needs the GWS hull, costly for ``"linf"`` with many contacts); when
        ``False`` the worst fields are ``nan`` and ``None``.

    Raises
    ------
    InvalidInput
        Bad direction, mass or gravity.
    DegenerateHull
        Qhull failed on the GWS.
    """
    g_hat = check_direction(direction)
    gravity = positive_scalar(gravity, "gravity", unit="m/s^2")
    mass = check_mass(mass)
    backend = BACKENDS[check_choice(method, "method", BACKENDS)]
    backend.check_limits(limits)
    # the worst direction first: a backend that builds a set for it (the hull) then shoots the ray on that set
    worst_scale, worst_direction = backend.worst_force(gws, limits) if worst else (float("nan"), None)
    W = gws.scale(gravity_wrench(g_hat)[None, :])
    # a direction that separates every contact cone and opposes holding the weight settles it without a solve
    scale = 0.0 if holds_nothing_along(gws, -W[0]) else float(backend.scales(gws, W, limits)[0])
    scale, worst_scale = (_resolved(value, gws) for value in (scale, worst_scale))
    allowable = scale / gravity
    return GravityResult(
        gravity_direction=frozen(g_hat),
        allowable_mass=allowable,
        mass=None if mass is None else float(mass),
        safety_factor=None if mass is None else allowable / float(mass),
        worst_allowable_mass=worst_scale / gravity,
        worst_gravity_direction=None if worst_direction is None else frozen(worst_direction),
        gravity=float(gravity),
    )


def force_reach(gws: GraspWrenchSpace) -> float:
    r"""An upper bound [N] of any net force the contacts can push: :math:`R = \sum_i f_{\max,i} \sqrt{1 + \mu_i^2}`.

    Every contact force lies in its cone with normal part at most :math:`f_{\max,i}`, so its norm is at most
    :math:`f_{\max,i} \sqrt{1 + \mu_i^2}`, and the net force at most the sum.
    """
    return float(sum(c.max_force * np.hypot(1.0, c.friction) for c in gws.contacts))


def _resolved(scale: float, gws: GraspWrenchSpace) -> float:
    r"""A gravity ray's scale [N], with solver noise read as 0.

    An interior-point solver renders a ray that leaves the set at once as a scale of about its tolerance times
    the set's size (masses of :math:`10^{-21}` to :math:`10^{-10}` kg from a grasp that holds nothing): a scale
    below :attr:`~egws.tolerances.Tolerances.accuracy` :math:`\cdot R` (:func:`force_reach`) is zero. A grasp that
    is not force closure may still hold a weight along one direction (an object resting on the fingers); that
    mass is kept.
    """
    return 0.0 if 0.0 <= scale <= TOL.accuracy * force_reach(gws) else scale


def gravity_load_nothing(direction: ArrayLike, mass: float | None = None) -> GravityResult:
    """The gravity result of a grasp that holds nothing: every allowable mass is zero."""
    g_hat = check_direction(direction)
    mass = check_mass(mass)
    return GravityResult(frozen(g_hat), 0.0, mass, None if mass is None else 0.0, 0.0, None)


def zero_torque_inscribed_radius(gws: GraspWrenchSpace) -> tuple[float, FloatArray | None]:
    r"""Inscribed radius [N] of the GWS's zero-torque slice and the gravity direction that reaches it.

    The slice :math:`\{f : A_f f \le b\}` keeps the force columns of every facet (forces are not torque-scaled,
    so the radius is in newtons). Facets with :math:`A_f = 0` (pure-torque facets) do not bound the slice.
    Returns ``(0, None)`` when the origin is not interior to the GWS.
    """
    polytope = gws.polytope
    if not polytope.contains_origin_strictly():
        return 0.0, None
    A_f = np.asarray(polytope.A)[:, :3]
    norms = np.linalg.norm(A_f, axis=1)
    bounding = norms > TOL.zero_norm
    if not bounding.any():
        return float("inf"), None
    ratios = np.asarray(polytope.b)[bounding] / norms[bounding]
    k = int(np.argmin(ratios))
    normal = A_f[bounding][k] / norms[bounding][k]
    return float(ratios[k]), -normal
