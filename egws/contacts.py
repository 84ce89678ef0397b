r"""Point contacts with Coulomb friction: validation, tangent frames, linearised cones and contact wrench maps.

A contact force :math:`f \in \mathbb{R}^3` [N] applied by a finger at the point :math:`p` [m] of the object exerts,
about a reference point :math:`r` [m], the wrench

.. math::

    w = \begin{bmatrix} f \\ (p - r) \times f \end{bmatrix} = G(p, r) f, \qquad
    G(p, r) = \begin{bmatrix} I_3 \\ [p - r]_\times \end{bmatrix} \in \mathbb{R}^{6 \times 3},

in [N] and [N*m]. The force is limited by the friction cone
:math:`\|f_t\| \le \mu f_n` around the inward normal :math:`n` and by the largest normal force the finger can
apply there, ``max_force`` (the paper's :math:`f_{c,\max}`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from .arrays import FloatArray, frozen, skew
from .exceptions import EgwsWarning, InvalidContact
from .tolerances import TOL
from .validation import as_vector, check_cone_edges, positive_scalar, unit_vector


def tangent_basis(normal: FloatArray, tangent: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    r"""Two unit tangents :math:`t_1, t_2` with :math:`(t_1, t_2, n)` a right-handed orthonormal frame.

    When ``tangent`` is given, :math:`t_1` is its projection on the tangent plane. Otherwise :math:`t_1` is the
    projection of the coordinate axis least aligned with :math:`n` (the first such axis on ties), so that for an
    axis-aligned normal the pyramid edges lie along the other two axes.

    Parameters
    ----------
    normal
        Unit normal, shape (3,).
    tangent
        Optional reference direction, shape (3,), not parallel to the normal.
    """
    if tangent is None:
        axis = np.zeros(3)
        axis[int(np.argmin(np.abs(normal)))] = 1.0
    else:
        axis = tangent
    t1 = axis - float(axis @ normal) * normal
    norm = float(np.linalg.norm(t1))
    if norm < TOL.parallel:
        raise InvalidContact(f"tangent must not be parallel to the normal, got tangent {axis.tolist()}")
    t1 = t1 / norm
    t2 = skew(normal) @ t1  # normal x t1 (np.cross costs more than the rest of this function for one vector)
    return t1, t2


@dataclass(frozen=True, eq=False)
class Contact:
    r"""A frictional point contact between a finger and the object.

    Parameters
    ----------
    position
        Contact point :math:`p` on the object surface [m], shape (3,), in the object frame.
    normal
        Inward unit normal :math:`n` (pointing into the object, the direction the finger pushes), shape (3,);
        normalised on input.
    friction
        Coulomb coefficient :math:`\mu \ge 0` (dimensionless).
    max_force
        Largest normal force :math:`f_{c,\max} > 0` [N] the finger can apply at this contact.
    link
        Optional name of the hand link that touches the object.
    tangent
        Optional reference tangent direction fixing the orientation of the linearised cone (see
        :func:`tangent_basis`); it makes the pyramid follow the contact under rigid motions.
    finger
        Optional name of the finger that moves ``link`` (None for the palm, or for a contact you give).
    facet
        Optional index of the object facet the point lies on (input-file order).
    engagement
        Weight :math:`w \in (0, 1]` of the contact's link (:mod:`egws.closing.engagement`): ``max_force`` is
        already :math:`w f_{c,\max}`, and the coupled model divides the contact's torque rows by :math:`w`
        (:func:`~egws.limits.engaged_limits`). 1 for a contact you give.

    Notes
    -----
    This is the one contact value with a force bound. The analyzer makes it from a closed grasp's
    :class:`~egws.closing.GraspContact` (geometry only) with :meth:`~egws.closing.GraspContact.to_contact`, once
    the bound is known, and fills ``link``, ``finger``, ``facet`` and ``engagement``; a contacts file
    (:mod:`egws.io`) or your own code gives position, normal, friction and ``max_force``.

    Raises
    ------
    InvalidContact
        Wrong shape, NaN or infinite values, a zero normal, :math:`\mu < 0`, ``max_force <= 0``, a facet that
        is not a non-negative integer or an engagement outside (0, 1].
    """

    position: FloatArray
    normal: FloatArray
    friction: float
    max_force: float
    link: str | None = None
    tangent: FloatArray | None = field(default=None)
    finger: str | None = None
    facet: int | None = None
    engagement: float = 1.0

    def __post_init__(self) -> None:
        position = as_vector(self.position, "position")
        normal = unit_vector(self.normal, "normal")
        friction = check_friction(self.friction)
        max_force = positive_scalar(self.max_force, "max_force", InvalidContact, largest=MAX_FORCE)
        for name in ("link", "finger"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), str):
                raise InvalidContact(f"{name} must be a string or None, got {getattr(self, name)!r}")
        if self.facet is not None and (
            isinstance(self.facet, bool) or not isinstance(self.facet, int | np.integer) or self.facet < 0
        ):
            raise InvalidContact(f"facet must be a non-negative integer or None, got {self.facet!r}")
        engagement = positive_scalar(self.engagement, "engagement", InvalidContact, largest=1.0)
        tangent = None if self.tangent is None else frozen(as_vector(self.tangent, "tangent"))
        if tangent is not None:
            tangent_basis(normal, tangent)  # rejects a tangent parallel to the normal
        object.__setattr__(self, "position", frozen(position))
        object.__setattr__(self, "normal", frozen(normal))
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "max_force", max_force)
        object.__setattr__(self, "tangent", tangent)
        object.__setattr__(self, "facet", None if self.facet is None else int(self.facet))
        object.__setattr__(self, "engagement", engagement)

    def _key(self) -> tuple[object, ...]:
        tangent = None if self.tangent is None else tuple(self.tangent.tolist())
        return (
            tuple(self.position.tolist()),
            tuple(self.normal.tolist()),
            self.friction,
            self.max_force,
            self.link,
            tangent,
            self.finger,
            self.facet,
            self.engagement,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Contact):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling keeps the arrays read-only, the cached frame's too (results cross process pools)."""
        for key, value in state.items():
            if isinstance(value, np.ndarray):
                value = frozen(value)
            elif key == "_frame":
                value = tuple(frozen(v) for v in value)
            object.__setattr__(self, key, value)

    def frame(self) -> tuple[FloatArray, FloatArray]:
        """Tangents :math:`(t_1, t_2)` of this contact, each of shape (3,) (computed once, read-only)."""
        return self._frame

    @cached_property
    def _frame(self) -> tuple[FloatArray, FloatArray]:
        t1, t2 = tangent_basis(self.normal, self.tangent)
        return frozen(t1), frozen(t2)

    def pyramid_edges(self, edges: int = 8) -> FloatArray:
        r"""Edges of the linearised friction cone, shape (edges, 3) [N].

        .. math::

            e_k = f_{c,\max}\,\bigl(n + \mu (\cos\theta_k\, t_1 + \sin\theta_k\, t_2)\bigr), \qquad
            \theta_k = 2 \pi k / M,

        every edge has normal component ``max_force`` and lies on the Coulomb cone, so the pyramid is inscribed
        in it. With :math:`\mu = 0` all edges coincide with :math:`f_{c,\max} n`.
        """
        return self.max_force * self._spans(edges)

    def edge_directions(self, edges: int = 8) -> FloatArray:
        r"""Unit directions of the pyramid's edges, shape (edges, 3): :math:`e_k / \|e_k\|` (no force bound in them).

        What a picture draws of the cone: its shape depends on the normal, the tangents and :math:`\mu` only.
        """
        spans = self._spans(edges)
        return spans / np.linalg.norm(spans, axis=1, keepdims=True)

    def _spans(self, edges: int) -> FloatArray:
        r""":math:`n + \mu (\cos\theta_k\, t_1 + \sin\theta_k\, t_2)`, shape (edges, 3): the edges per newton."""
        edges = check_cone_edges(edges, InvalidContact)
        t1, t2 = self.frame()
        theta = 2.0 * np.pi * np.arange(edges) / edges
        tangential = np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2
        result: FloatArray = self.normal + self.friction * tangential
        return result

    def wrench_map(self, reference: FloatArray) -> FloatArray:
        r"""Contact wrench map :math:`G(p, r)`, shape (6, 3): force [N] to wrench [N; N*m] about ``reference``."""
        return np.vstack([np.eye(3), skew(self.position - reference)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (metres, newtons)."""
        out: dict[str, Any] = {
            "position": self.position.tolist(),
            "normal": self.normal.tolist(),
            "friction": self.friction,
            "max_force": self.max_force,
        }
        for name in ("link", "finger", "facet"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        if self.tangent is not None:
            out["tangent"] = self.tangent.tolist()
        if self.engagement != 1.0:
            out["engagement"] = self.engagement
        return out

    @classmethod
    def from_dict(cls, data: Any) -> Contact:
        """Build a contact from a mapping with keys position, normal, friction, max_force (and the optional ones)."""
        if not isinstance(data, dict):
            raise InvalidContact(
                f"a contact must be an object with position, normal, friction, max_force, got {data!r}"
            )
        missing = [key for key in ("position", "normal", "friction", "max_force") if key not in data]
        if missing:
            raise InvalidContact(f"contact is missing {', '.join(missing)}: got keys {sorted(data)}")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise InvalidContact(f"contact has unknown keys {unknown}")
        return cls(**data)


#: The keys of :meth:`Contact.to_dict` / :meth:`Contact.from_dict`: its fields.
_KEYS = ("position", "normal", "friction", "max_force", "link", "tangent", "finger", "facet", "engagement")


#: Largest accepted friction coefficient and normal-force bound [N]: beyond them a value is no physical contact,
#: and its wrenches would swamp the others numerically.
MAX_FRICTION = 1e3
MAX_FORCE = 1e9

#: Largest plausible Coulomb coefficient (dimensionless): rubber on rough surfaces reaches about 1 to 2; above it
#: :func:`check_friction` warns (a coefficient of 100 gives Q = 526 N with 25 N fingers).
PLAUSIBLE_FRICTION = 2.0


def check_friction(value: Any) -> float:
    r"""Return a Coulomb coefficient :math:`\mu \ge 0` as a float, or raise :class:`InvalidContact`.

    Above :data:`MAX_FRICTION` it is an error; above :data:`PLAUSIBLE_FRICTION` an
    :class:`~egws.exceptions.EgwsWarning`.
    """
    mu = positive_scalar(value, "friction", InvalidContact, allow_zero=True, largest=MAX_FRICTION)
    if mu > PLAUSIBLE_FRICTION:
        warnings.warn(
            f"friction {mu:g} is above any plausible Coulomb coefficient ({PLAUSIBLE_FRICTION:g}); "
            "Q grows with it without bound",
            EgwsWarning,
            stacklevel=3,
        )
    return mu


def check_contacts(contacts: Sequence[Contact]) -> tuple[Contact, ...]:
    """Return ``contacts`` as a tuple after checking it holds at least one :class:`Contact` and nothing else."""
    if isinstance(contacts, Contact):
        contacts = [contacts]
    items = tuple(contacts)
    if not items:
        raise InvalidContact("at least one contact is needed, got none")
    for k, item in enumerate(items):
        if not isinstance(item, Contact):
            raise InvalidContact(f"contact {k} must be an egws.Contact, got {type(item).__name__}")
    return items


def fully_engaged(contacts: Sequence[Contact], friction: float | None = None) -> list[Contact]:
    r"""The contacts as a physics engine touches them: every engagement :math:`w_i = 1`.

    The friction coefficient is ``friction`` when given, else each contact's own. A simulated probe presses the
    object at its contact whatever the contact's engagement weight (:mod:`egws.closing.engagement`): torques solved
    with egws's cost :math:`f_i / w_i` of a fading contact would press it :math:`1 / w_i` times harder in the engine
    than solved for.
    """
    return [replace(c, engagement=1.0, friction=c.friction if friction is None else friction) for c in contacts]


def contact_wrench_maps(contacts: Sequence[Contact], reference: FloatArray) -> FloatArray:
    """Stack of the contact wrench maps, shape (k, 6, 3), about ``reference`` [m]."""
    return np.stack([c.wrench_map(reference) for c in contacts])
