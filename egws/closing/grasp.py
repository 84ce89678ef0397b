"""The result of a closing: :class:`Grasp`, its :class:`GraspContact` values and the :class:`ObjectKey` it carries.

Every result is a frozen dataclass that pickles (for process pools) and compares by value: arrays by their
entries (NaN equal to NaN), mappings by their items.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ..arrays import FloatArray, frozen
from ..contacts import Contact
from ..exceptions import InvalidInput
from ..mesh import ObjectModel
from ..validation import unit_vector

__all__ = ["Grasp", "GraspContact", "ObjectKey", "closing_reason", "object_key", "same_value"]


#: Dataclass fields that hold measurements of a run, not values: :func:`same_value` skips them.
_MEASUREMENTS = frozenset({"timings"})


def same_value(a: Any, b: Any) -> bool:
    """Whether two results are equal by value: dataclasses field by field, arrays entry by entry (NaN == NaN).

    Fields named ``timings`` (seconds a run took) are measurements and are not compared.
    Mappings compare by their items, sequences element by element; other objects with ``__dict__`` and no
    ``__eq__`` of their own (solver caches, hulls) by their attributes, everything else with ``==``.
    """
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return _same_array(np.asarray(a), np.asarray(b))
    if type(a) is not type(b):
        return False
    if dataclasses.is_dataclass(a):
        return all(
            same_value(getattr(a, f.name), getattr(b, f.name))
            for f in dataclasses.fields(a)
            if f.compare and f.name not in _MEASUREMENTS
        )
    return _same_plain(a, b)


def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    """Arrays of one shape and kind with equal entries, NaN equal to NaN."""
    if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
        return False
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


def _same_plain(a: Any, b: Any) -> bool:
    """Two values of one type that are not arrays or dataclasses (see :func:`same_value`)."""
    if isinstance(a, Mapping):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return a == b or (a != a and b != b)
    if hasattr(a, "__dict__") and type(a).__eq__ is object.__eq__:
        return same_value(vars(a), vars(b))
    return bool(a == b)


class ValueResult:
    """Mixin of the frozen results: equality by :func:`same_value`; pickling that keeps arrays read-only.

    Mapping proxies (which do not pickle) are stored as dicts and wrapped again on loading; a field added since
    a value was pickled takes its default.
    """

    __hash__ = None  # type: ignore[assignment]  # arrays are not hashable

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return same_value(self, other)

    def __getstate__(self) -> dict[str, Any]:
        return {k: dict(v) if isinstance(v, MappingProxyType) else v for k, v in vars(self).items()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        proxies = getattr(type(self), "_proxies", ())
        for f in dataclasses.fields(self):  # type: ignore[arg-type]  # a field added since the value was pickled
            if f.name not in state and f.default_factory is not dataclasses.MISSING:
                state = {**state, f.name: f.default_factory()}
        for key, value in state.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            elif key in proxies and isinstance(value, dict):
                value = MappingProxyType(value)
            object.__setattr__(self, key, value)


@dataclass(frozen=True)
class ObjectKey:
    """Identity of the object a grasp was closed on: its name, facet count and a digest of its geometry.

    Attributes
    ----------
    name
        The mesh file's stem (``"cup"``), or ``"mesh"`` for a mesh built in memory.
    facets
        Number of facets of the input mesh.
    digest
        First 12 hex digits of the SHA-1 of the vertices (float64) and faces (int64), in input order.
    """

    name: str
    facets: int
    digest: str

    def __str__(self) -> str:
        return f"{self.name!r} ({self.facets} facets)"


def object_key(obj: ObjectModel) -> ObjectKey:
    """The :class:`ObjectKey` of an object model (a hash over its arrays: compute it once per object)."""
    sha = hashlib.sha1(np.ascontiguousarray(obj.vertices, dtype=np.float64).tobytes())
    sha.update(np.ascontiguousarray(obj.faces, dtype=np.int64).tobytes())
    name = obj.source.stem if obj.source is not None else "mesh"
    return ObjectKey(name, obj.facet_count, sha.hexdigest()[:12])


@dataclass(frozen=True, eq=False)
class GraspContact(ValueResult):
    r"""Where a link touches (or is engaged with) the object at the end of a closing: geometry, no force.

    A closing knows where the hand touches, not how hard it can push there: that takes the hand's Jacobians and
    torque limits (:func:`egws.evaluation.bound_contacts`), after which :meth:`to_contact` makes the
    :class:`~egws.contacts.Contact` the quality pipeline takes (the one way from a closing to a contact).

    Attributes
    ----------
    link
        The hand link that touches.
    position
        Closest point on the object surface [m], shape (3,), in the object frame (on facet ``facet``).
    normal
        Inward unit normal (into the object: minus the outward normal of ``facet``), shape (3,); normalised on
        input.
    facet
        Index of the object facet the point lies on (input-file order).
    finger
        Finger that moves the link, or None for the palm and links fixed to it.
    distance
        Gap between the link and the object [m]: half the tolerance for the link that stopped a closing joint,
        in [-tolerance, tolerance] for a link that touched at the start pose, up to the engagement band for an
        engaged link (:mod:`egws.closing.engagement`).
    engagement
        The link's weight :math:`w \in (0, 1]` (:func:`~egws.closing.engagement.engagement` of its gap): the
        fraction of its capacity the evaluation gives the contact; 1 within the tolerance.
    """

    link: str
    position: FloatArray
    normal: FloatArray
    facet: int
    finger: str | None
    distance: float
    engagement: float = 1.0

    def __post_init__(self) -> None:
        # the one normalisation of the normal: every contact, bound and frame made from this value reads it as is
        object.__setattr__(self, "normal", frozen(unit_vector(self.normal, "normal")))

    def to_contact(self, friction: float, max_force: float) -> Contact:
        r"""The contact with a Coulomb coefficient :math:`\mu` and a normal-force bound [N], object frame.

        The contact keeps the link, finger, facet and engagement; ``max_force`` is the bound the link delivers
        (already scaled by the engagement when the caller weights it, as the analyzer does).

        Raises
        ------
        InvalidContact
            A bad friction or force bound.
        """
        return Contact(
            self.position,
            self.normal,
            friction,
            max_force,
            link=self.link,
            finger=self.finger,
            facet=self.facet,
            engagement=self.engagement,
        )


@dataclass(frozen=True, eq=False)
class Grasp(ValueResult):
    """The result of a closing: final configuration, contacts, and why it may not be a grasp.

    Attributes
    ----------
    preshape
        Preshape name.
    palm_pose
        :math:`T_{OP}`: the palm frame's pose in the object frame, shape (4, 4) (rotation and translation [m]).
        What a planner chooses (:meth:`egws.planning.GraspTable.palm_pose`, :meth:`egws.GraspAnalyzer.grasp`'s
        ``pose``) and what the closing keeps fixed.
    q
        Final configuration, shape (nq,) [rad].
    joint_positions
        ``{URDF joint name: value}`` [rad] of ``q``.
    contacts
        One :class:`GraspContact` per touching link, in the hand's geometry order (palm, then finger links).
    reason
        None for a grasp with contacts on at least two bodies (fingers or palm); otherwise why not
        (``"no contact: the hand closed on nothing"``, ...).
    base_pose
        :math:`T_{OB}`: the pose of the hand's root frame (the URDF's root, ``bh_base_link`` for the Barrett) in
        the object frame, shape (4, 4) [m]: the frame of the hand model's joint Jacobians and contact points
        (:meth:`hand_point`). It follows from the two above, :math:`T_{OB} = T_{OP} T_{BP}(q)^{-1}`
        (:meth:`~egws.closing.ClosingScene.base_pose`): read ``palm_pose`` for where the grasp is, ``base_pose``
        to place the hand model.
    finger_stops
        Why each finger stopped: ``"contact"`` (its last free joint was blocked by a link touching the object),
        ``"hand"`` (by a link touching another finger or the palm), ``"joint limits"`` (its last free joint
        reached its limit), ``"idle"`` (it does not close in this preshape) or ``"max_steps"``.
    evaluations
        Distance evaluations used (steps, bisection halvings and the hand sweep's advancements, all fingers).
    object_key
        The object the grasp was closed on (:class:`ObjectKey`), or None when unknown; an analyzer refuses to
        evaluate a grasp closed on another object.
    patches
        The patch contacts: for each touching link, in :attr:`contacts` order, the corners or ends of the region
        where it touches (:mod:`egws.closing.patches`: a segment's two ends, a face's corners, at most four), or
        its closest point alone when it touches at a point. They share the link's finger, and so its joint
        torques under the coupled force model. Empty for a grasp built without them (then :attr:`contacts`).
    near_links
        ``{link: gap [m]}`` of the links that are not contacts (farther than the tolerance) but within
        :data:`~egws.closing.DEFAULT_NEAR` (2 mm) of the object: kept clear, they take no load in Q, while a
        physics engine lets them take some once the object moves by that much (``egws simulate`` reports the same
        links, "within the break distance"). The Barrett knuckles sit at the 1 mm clearance after
        :meth:`~egws.closing.ClosingScene.approach_pose`.
    """

    _proxies = ("joint_positions", "finger_stops", "near_links")

    preshape: str
    palm_pose: FloatArray
    q: FloatArray
    joint_positions: Mapping[str, float]
    contacts: tuple[GraspContact, ...]
    reason: str | None
    base_pose: FloatArray = field(repr=False)
    finger_stops: Mapping[str, str] = field(default_factory=dict)
    evaluations: int = 0
    object_key: ObjectKey | None = None
    patches: tuple[GraspContact, ...] = ()
    near_links: Mapping[str, float] = field(default_factory=dict)

    @property
    def links(self) -> tuple[str, ...]:
        """Links in contact, in :attr:`contacts` order."""
        return tuple(c.link for c in self.contacts)

    @property
    def fingers_in_contact(self) -> tuple[str, ...]:
        """Fingers with at least one contact, in first-contact order."""
        return tuple(dict.fromkeys(c.finger for c in self.contacts if c.finger is not None))

    @property
    def patch_contacts(self) -> tuple[GraspContact, ...]:
        """The patch contacts (:attr:`patches`), or :attr:`contacts` for a grasp without them."""
        return self.patches or self.contacts

    def with_patch_contacts(self) -> Grasp:
        """The grasp with its patch contacts as its :attr:`contacts` (what the coupled force model evaluates)."""
        return dataclasses.replace(self, contacts=self.patch_contacts)

    def hand_point(self, contact: GraspContact) -> FloatArray:
        r"""A contact's position in the hand's root frame [m], shape (3,): :math:`x_B = T_{OB}^{-1} x_O`."""
        inverse = np.linalg.inv(self.base_pose)
        return inverse[:3, :3] @ contact.position + inverse[:3, 3]

    def to_contacts(self, friction: float, max_forces: float | Sequence[float] | FloatArray) -> list[Contact]:
        r"""The contacts with force bounds you choose, as :class:`egws.Contact` (:meth:`GraspContact.to_contact`).

        The analyzer computes the bounds from the hand (:meth:`egws.GraspAnalyzer.evaluate`); this is for
        bounds of your own.

        Parameters
        ----------
        friction
            Coulomb coefficient :math:`\mu \ge 0`, the same at every contact.
        max_forces
            Largest normal force [N] of each contact, one per contact in :attr:`contacts` order (a scalar
            applies to all).

        Raises
        ------
        InvalidInput
            ``max_forces`` does not hold one value per contact; InvalidContact for bad values.
        """
        forces = np.asarray(max_forces, dtype=float)
        n = len(self.contacts)
        if forces.ndim == 0:
            forces = np.full(n, float(forces))
        if forces.shape != (n,):
            raise InvalidInput(f"max_forces must have one value per contact, shape ({n},), got {forces.shape}")
        return [c.to_contact(friction, float(f)) for c, f in zip(self.contacts, forces, strict=True)]


def closing_reason(contacts: Sequence[GraspContact], stops: Mapping[str, str]) -> str | None:
    """Why a closing is not a grasp (fewer than two touching bodies, or max_steps), or None."""
    notes = []
    bodies = {c.finger if c.finger is not None else "palm" for c in contacts}
    if not contacts:
        notes.append("no contact: the hand closed on nothing")
    elif len(bodies) < 2:
        notes.append(
            f"contacts on one body only ({next(iter(bodies))}): a grasp needs two or more of the palm and fingers"
        )
    stuck = [name for name, why in stops.items() if why == "max_steps"]
    if stuck:
        notes.append(f"max_steps reached before finger(s) {', '.join(stuck)} stopped")
    return "; ".join(notes) or None
