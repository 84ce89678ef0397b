"""Grasp closing simulation: palm poses, preshapes, fingers closing on an object mesh, and the contacts found."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import coal
import numpy as np
import pinocchio as pin
import trimesh

from .arrays import FloatArray, as_vector, frozen, unit_vector
from .contacts import Contact, tangent_basis
from .exceptions import InvalidInput, LinkNotFound
from .hand import BARRETT_DISTAL_RATIO, BARRETT_PAPER_GRASPS, BARRETT_SPREAD_PRESHAPES, Hand
from .mesh import MeshLike, ObjectModel, load_object

__all__ = [
    "BARRETT_GRASP_PRESHAPES",
    "DEFAULT_CLEARANCE",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_STANDOFF",
    "DEFAULT_STEP",
    "DEFAULT_TOLERANCE",
    "ClosingScene",
    "FingerClosing",
    "Grasp",
    "GraspContact",
    "Preshape",
    "barrett_preshape",
    "check_pose",
    "close_grasp",
    "flexion_preshape",
    "hand_pose",
    "preshape_names",
    "resolve_preshape",
    "standoff_pose",
]

#: Nominal closing step: the increment [rad] of the fastest closing joint of a finger near the object.
DEFAULT_STEP = math.radians(0.5)

#: Contact tolerance [m]: a link touches when its distance to the object lies in (0, tolerance]; no link of a
#: closing finger ever ends closer than 0, and a link placed at the start pose may touch down to -tolerance.
DEFAULT_TOLERANCE = 1e-4

#: Largest number of distance evaluations (steps and bisection halvings) per finger.
DEFAULT_MAX_STEPS = 2000

#: Default gap [m] between the palm surface and the object's supporting plane in :func:`standoff_pose`; it
#: clears the Barrett knuckles, whose housings rise about 0.012 m in front of the palm surface.
DEFAULT_STANDOFF = 0.015

#: Default gap [m] between the nearest hand geometry and the object in :meth:`ClosingScene.approach_pose`.
DEFAULT_CLEARANCE = 1e-3

#: The paper's grasp names (and the cylindrical grasp) mapped onto the Barrett preshapes of
#: :data:`egws.hand.BARRETT_SPREAD_PRESHAPES`.
BARRETT_GRASP_PRESHAPES: dict[str, str] = {**BARRETT_PAPER_GRASPS, "cylindrical": "two_opp_one"}

#: Name of the hand-independent preshape of :func:`flexion_preshape`.
FLEXION = "flexion"

_ORTHONORMAL_TOL = 1e-6
_MAX_BISECTIONS = 60
_MAX_APPROACH_ITERATIONS = 200
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


# ------------------------------------------------------------------------------------------------ poses


def check_pose(pose: FloatArray | Sequence[Sequence[float]], name: str = "pose") -> FloatArray:
    r"""Validate a homogeneous transform and return it as a read-only (4, 4) float array.

    The matrix must be :math:`T = \begin{bmatrix} R & p \\ 0 & 1 \end{bmatrix}` with :math:`R^T R = I` (to
    1e-6 per entry) and :math:`\det R = +1`; :math:`p` is in [m].

    Parameters
    ----------
    pose
        The matrix, shape (4, 4).
    name
        Name used in error messages.

    Returns
    -------
    numpy.ndarray
        Read-only copy, shape (4, 4).

    Raises
    ------
    InvalidInput
        Wrong shape, a NaN or infinite entry, a last row other than [0, 0, 0, 1], a rotation block that is not
        orthonormal, or one with determinant -1 (a reflection).
    """
    try:
        T = np.asarray(pose, dtype=float)
    except (TypeError, ValueError) as exn:
        raise InvalidInput(f"{name} must be a (4, 4) homogeneous matrix, got {pose!r}") from exn
    if T.shape != (4, 4):
        raise InvalidInput(f"{name} must be a (4, 4) homogeneous matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        bad = [tuple(int(i) for i in ij) for ij in np.argwhere(~np.isfinite(T))]
        raise InvalidInput(f"{name} must be finite, got NaN or inf at (row, column) {bad}")
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), rtol=0.0, atol=1e-12):
        raise InvalidInput(f"{name}: the last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    error = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if error > _ORTHONORMAL_TOL:
        raise InvalidInput(
            f"{name}: the rotation block is not orthonormal (max |R^T R - I| = {error:.3g} > {_ORTHONORMAL_TOL:g})"
        )
    det = float(np.linalg.det(R))
    if det < 0.0:
        raise InvalidInput(f"{name}: the rotation block has determinant {det:.6g}; a rotation needs +1 (reflection)")
    return frozen(T)


def hand_pose(
    position: FloatArray | Sequence[float], approach: FloatArray | Sequence[float], roll: float = 0.0
) -> FloatArray:
    r"""Pose of the hand's palm frame in the object frame, from a position, an approach direction and a roll.

    The palm frame's z axis is the unit approach direction :math:`a`: the direction in which the hand moves
    toward the object, out of the palm (a hand above the object that moves down has :math:`a = (0, 0, -1)`).
    At zero roll the x axis is :math:`t_1`, the projection onto the plane normal to :math:`a` of the coordinate
    axis least aligned with :math:`a` (x on ties; :func:`egws.contacts.tangent_basis`), and
    :math:`t_2 = a \times t_1`. The roll :math:`\rho` turns the frame about :math:`a`:

    .. math::

        x = \cos\rho\, t_1 + \sin\rho\, t_2, \qquad y = a \times x, \qquad z = a,
        \qquad T = \begin{bmatrix} x & y & z & p \\ 0 & 0 & 0 & 1 \end{bmatrix}.

    Examples: :math:`a = (0, 0, -1)` gives :math:`x = (1, 0, 0)`, :math:`y = (0, -1, 0)` at zero roll;
    :math:`a = (-1, 0, 0)` gives :math:`x = (0, 1, 0)`, :math:`y = (0, 0, -1)`.

    Parameters
    ----------
    position
        Origin :math:`p` of the palm frame [m], shape (3,).
    approach
        Approach direction, shape (3,), any non-zero length (normalised).
    roll
        Rotation :math:`\rho` about the approach direction [rad].

    Returns
    -------
    numpy.ndarray
        Homogeneous transform object <- palm, shape (4, 4), read-only.

    Raises
    ------
    InvalidInput
        Wrong shape or non-finite values, a zero approach vector or a non-finite roll.
    """
    p = as_vector(position, "position", error=InvalidInput)
    a = unit_vector(approach, "approach", error=InvalidInput)
    rho = _finite(roll, "roll")
    t1, t2 = tangent_basis(a)
    x = math.cos(rho) * t1 + math.sin(rho) * t2
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(a, x), a, p
    return frozen(T)


def standoff_pose(
    obj: MeshLike,
    approach: FloatArray | Sequence[float],
    roll: float = 0.0,
    standoff: float = DEFAULT_STANDOFF,
) -> FloatArray:
    r"""Palm pose on the line through the centre of mass, with the palm surface ``standoff`` off the object.

    With :math:`c` the centre of mass, :math:`a` the unit approach and :math:`v_i` the vertices, the support
    :math:`h = \max_i (v_i - c) \cdot (-a)` is the distance from :math:`c` to the object's supporting plane
    facing the hand, and the palm origin is

    .. math:: p = c - (h + s)\, a,

    so the palm plane (normal :math:`a` through :math:`p`) lies :math:`s` = ``standoff`` in front of that
    plane. Only the palm plane is considered: hand parts in front of it (the Barrett knuckles rise about
    0.012 m, the Allegro fingers lie along its palm frame's z axis) need a larger ``standoff``, or
    :meth:`ClosingScene.approach_pose`, which slides the actual collision geometry up to the object.

    Parameters
    ----------
    obj
        The object (a path, a trimesh or an :class:`~egws.mesh.ObjectModel`).
    approach
        Approach direction in the object frame, shape (3,): ``(0, 0, -1)`` puts the hand above the object.
    roll
        Roll about the approach direction [rad], as in :func:`hand_pose`.
    standoff
        Gap :math:`s` [m] between the palm plane and the object's supporting plane; may be negative.

    Returns
    -------
    numpy.ndarray
        Palm pose in the object frame, shape (4, 4).

    Raises
    ------
    InvalidInput
        Bad approach, roll or standoff (see :func:`hand_pose`); InvalidMesh for a bad mesh.
    """
    model = load_object(obj)
    a = unit_vector(approach, "approach", error=InvalidInput)
    s = _finite(standoff, "standoff")
    c = np.asarray(model.center_of_mass)
    h = float(np.max((np.asarray(model.vertices) - c) @ -a))
    return hand_pose(c - (h + s) * a, a, roll)


# ------------------------------------------------------------------------------------------------ preshapes


@dataclass(frozen=True)
class FingerClosing:
    r"""How one finger closes: its closing joints move together, driven by one motor angle :math:`t` [rad].

    Joint :math:`j` moves by :math:`\dot q_j = r_j \dot t` while it is free; the sign of the rate :math:`r_j`
    is the closing direction (+ toward the upper limit). A joint stops at its limit in that direction, or when
    a link it moves touches the object; the other joints of the finger carry on at their own rates (the
    Barrett TorqueSwitch: distal rate 1/3, still turning after the proximal link is blocked).

    Parameters
    ----------
    finger
        Finger name (:attr:`egws.hand.Finger.name`).
    joints
        Closing joints of the finger, in chain order.
    rates
        Rate :math:`r_j` of each joint (dimensionless, non-zero), same length as ``joints``.
    """

    finger: str
    joints: tuple[str, ...]
    rates: tuple[float, ...]

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        rates = tuple(float(r) for r in self.rates)
        if not joints:
            raise InvalidInput(f"finger {self.finger!r}: a closing needs at least one joint")
        if len(rates) != len(joints):
            raise InvalidInput(
                f"finger {self.finger!r}: one rate per joint is needed, got {len(rates)} for {len(joints)} joints"
            )
        if not all(math.isfinite(r) and r != 0.0 for r in rates):
            raise InvalidInput(f"finger {self.finger!r}: rates must be finite and non-zero, got {list(rates)}")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "rates", rates)


@dataclass(frozen=True)
class Preshape:
    r"""A preformed grasp: start joint values and the fingers that close.

    Joints not named in ``start`` start at :meth:`egws.hand.Hand.neutral`. Fingers not in ``closing`` stay at
    their start values (idle); their links still give contacts when they touch the object at the start pose.

    Parameters
    ----------
    name
        Preshape name, reported in :attr:`Grasp.preshape`.
    spread
        Spread angle of the Barrett F1 and F2 [rad], or None for a hand without a spread preshape.
    start
        Start values ``{joint: value}`` [rad] (spread joints, a thumb's opposition joint, ...).
    closing
        One :class:`FingerClosing` per closing finger.
    description
        What the preshape is for.
    """

    name: str
    spread: float | None
    start: Mapping[str, float]
    closing: tuple[FingerClosing, ...]
    description: str = ""

    def __post_init__(self) -> None:
        start = {str(k): _finite(v, f"start value of joint {k!r}") for k, v in dict(self.start).items()}
        closing = tuple(self.closing)
        fingers = [c.finger for c in closing]
        if len(set(fingers)) != len(fingers):
            raise InvalidInput(f"preshape {self.name!r}: a finger appears twice in closing: {fingers}")
        object.__setattr__(self, "start", MappingProxyType(start))
        object.__setattr__(self, "closing", closing)

    def key(self) -> tuple[object, ...]:
        """Hashable identity of the preshape (name, start values, closing), for caches."""
        return (self.name, self.spread, tuple(sorted(self.start.items())), self.closing)


def _barrett_finger(k: int) -> FingerClosing:
    """Barrett finger ``fk``: proximal at rate 1, distal at :data:`~egws.hand.BARRETT_DISTAL_RATIO`."""
    return FingerClosing(f"f{k}", (f"f{k}_proximal", f"f{k}_distal"), (1.0, BARRETT_DISTAL_RATIO))


def barrett_preshape(name: str) -> Preshape:
    r"""The Barrett BH8 preshape of a grasp name: ``"pinch"``, ``"spherical"`` or ``"cylindrical"``.

    =============== ============== ====== ==================================================================
    grasp           BH8 preshape   spread fingers that close
    =============== ============== ====== ==================================================================
    ``pinch``       ``t_shape``    90 deg F1, F2, F3: F1 and F2 face each other, F3 closes across them
    ``spherical``   ``circle``     60 deg F1, F2, F3, 120 deg apart
    ``cylindrical`` ``two_opp_one`` 0 deg F1, F2 side by side, opposing F3
    =============== ============== ====== ==================================================================

    Both spread joints start at the spread angle, every flexion joint at 0; each finger drives its proximal joint
    at rate 1 and its distal joint at 1/3 (:data:`~egws.hand.BARRETT_DISTAL_RATIO`). Two point contacts can
    never hold an object (it spins about the line through them), so the pinch closes F3 too: the paper's pinch
    grasps are force closure. For a two-finger pinch, build a :class:`Preshape` with F3 left out of ``closing``.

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


def flexion_preshape(
    hand: Hand,
    *,
    start: Mapping[str, float] | None = None,
    closing: Mapping[str, Sequence[str] | Mapping[str, float]] | None = None,
    name: str = FLEXION,
) -> Preshape:
    """A hand-independent preshape: every flexion joint of every finger closes at rate +1.

    By default a finger's flexion joints are all its joints except the first when it has three or more (that
    first joint being its abduction or spread joint, as on the Barrett F1/F2 and every Allegro finger); they
    close toward their upper limits. Pass ``closing`` to choose them.

    Parameters
    ----------
    hand
        The hand whose fingers close.
    start
        Start joint values [rad]; others start at :meth:`Hand.neutral` (for the Allegro thumb, set
        ``joint_12.0`` near its upper limit to oppose the fingers).
    closing
        ``{finger: [joints]}`` (rate +1 each) or ``{finger: {joint: rate}}`` (sign = direction), for the
        fingers that close; the others stay idle. Default: every finger, as above.
    name
        Preshape name.

    Returns
    -------
    Preshape
        The preshape (``spread`` None).
    """
    if closing is None:
        spec: dict[str, Mapping[str, float]] = {
            f.name: dict.fromkeys(f.joint_names[1:] if f.n_joints >= 3 else f.joint_names, 1.0) for f in hand.fingers
        }
    else:
        spec = {
            finger: dict(joints) if isinstance(joints, Mapping) else dict.fromkeys(joints, 1.0)
            for finger, joints in closing.items()
        }
    return Preshape(
        name=name,
        spread=None,
        start=dict(start or {}),
        closing=tuple(FingerClosing(f, tuple(js), tuple(js.values())) for f, js in spec.items()),
        description="every flexion joint closes toward its upper limit",
    )


def preshape_names() -> tuple[str, ...]:
    """Preshape names :func:`resolve_preshape` accepts: the Barrett grasps and ``"flexion"``."""
    return (*BARRETT_GRASP_PRESHAPES, FLEXION)


def resolve_preshape(hand: Hand, preshape: str | Preshape) -> Preshape:
    """Return ``preshape`` itself, or the preshape of a name for ``hand``.

    Parameters
    ----------
    hand
        The hand (used by ``"flexion"``).
    preshape
        A :class:`Preshape`, a Barrett grasp name (:data:`BARRETT_GRASP_PRESHAPES`) or ``"flexion"``.

    Returns
    -------
    Preshape
        The preshape.

    Raises
    ------
    InvalidInput
        Unknown name; the message lists the valid names.
    """
    if isinstance(preshape, Preshape):
        return preshape
    if not isinstance(preshape, str):
        raise InvalidInput(f"preshape must be a name or a Preshape, got {type(preshape).__name__}")
    if preshape == FLEXION:
        return flexion_preshape(hand)
    if preshape in BARRETT_GRASP_PRESHAPES:
        return barrett_preshape(preshape)
    raise InvalidInput(f"unknown preshape {preshape!r}; valid names: {', '.join(preshape_names())}")


# ------------------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class GraspContact:
    """A link touching the object at the end of a closing.

    Attributes
    ----------
    link
        The hand link that touches.
    position
        Closest point on the object surface [m], shape (3,), in the object frame (on facet ``facet``).
    normal
        Inward unit normal (into the object: minus the outward normal of ``facet``), shape (3,).
    facet
        Index of the object facet the point lies on (input-file order).
    finger
        Finger that moves the link, or None for the palm and links fixed to it.
    distance
        Gap between the link and the object [m]: in (0, tolerance] for a closing link, in [-tolerance,
        tolerance] for a link that touched at the start pose.
    """

    link: str
    position: FloatArray
    normal: FloatArray
    facet: int
    finger: str | None
    distance: float


@dataclass(frozen=True)
class Grasp:
    """The result of a closing: final configuration, contacts, and why it may not be a grasp.

    Attributes
    ----------
    preshape
        Preshape name.
    pose
        Palm pose in the object frame, shape (4, 4).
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
        Pose of the hand's root frame (the URDF's "world", ``bh_base_link`` for the Barrett) in the object
        frame, shape (4, 4).
    finger_stops
        Why each finger stopped: ``"contact"`` (its last free joint was blocked by a touching link),
        ``"joint limits"`` (its last free joint reached its limit), ``"idle"`` (it does not close in this
        preshape) or ``"max_steps"``.
    evaluations
        Distance evaluations used (steps and bisection halvings, all fingers).
    """

    preshape: str
    pose: FloatArray
    q: FloatArray
    joint_positions: Mapping[str, float]
    contacts: tuple[GraspContact, ...]
    reason: str | None
    base_pose: FloatArray = field(repr=False)
    finger_stops: Mapping[str, str] = field(default_factory=dict)
    evaluations: int = 0

    @property
    def links(self) -> tuple[str, ...]:
        """Links in contact, in :attr:`contacts` order."""
        return tuple(c.link for c in self.contacts)

    @property
    def fingers_in_contact(self) -> tuple[str, ...]:
        """Fingers with at least one contact, in first-contact order."""
        return tuple(dict.fromkeys(c.finger for c in self.contacts if c.finger is not None))

    def hand_point(self, contact: GraspContact) -> FloatArray:
        """A contact's position in the hand's root frame [m], shape (3,), for :meth:`Hand.contact_jacobian`."""
        inverse = np.linalg.inv(self.base_pose)
        return inverse[:3, :3] @ contact.position + inverse[:3, 3]

    def to_contacts(self, friction: float, max_forces: float | Sequence[float] | FloatArray) -> list[Contact]:
        r"""The contacts as :class:`egws.Contact` values for the quality pipeline.

        Parameters
        ----------
        friction
            Coulomb coefficient :math:`\mu \ge 0`, the same at every contact.
        max_forces
            Largest normal force [N] of each contact, one per contact in :attr:`contacts` order (a scalar
            applies to all).

        Returns
        -------
        list of Contact
            Position, inward normal, friction, max_force and link of each contact (object frame).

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
        return [
            Contact(c.position, c.normal, friction, float(f), link=c.link)
            for c, f in zip(self.contacts, forces, strict=True)
        ]


# ------------------------------------------------------------------------------------------------ the scene


@dataclass(frozen=True)
class _FingerPlan:
    """A closing finger, prepared: configuration indices, rates, limits and the geometries it moves."""

    name: str
    q_index: np.ndarray  # (n,) indices in q of the closing joints
    rates: np.ndarray  # (n,) signed rates
    target: np.ndarray  # (n,) limit in the closing direction
    geoms: np.ndarray  # (G,) geometry indices moved by at least one closing joint
    moves: np.ndarray  # (G, n) closing joint j moves geometry g
    lever: np.ndarray  # (G, n) bound on the speed [m/rad] of geometry g per unit speed of joint j


@dataclass(frozen=True)
class _Plan:
    """A preshape prepared for one hand: start configuration, closing fingers, idle fingers."""

    preshape: Preshape
    q0: np.ndarray
    base_in_palm: np.ndarray  # (4, 4) pose of the hand's root frame in the palm frame at q0
    fingers: tuple[_FingerPlan, ...]
    idle: tuple[str, ...]


class ClosingScene:
    r"""A hand and an object ready for closing simulations: the object's coal BVH and the hand's geometry.

    Build one per (hand, object) pair and reuse it across poses and preshapes: the BVH (a few ms for the
    paper's meshes) and each prepared preshape are built once. The object frame is the world frame; for a
    palm pose :math:`T_{OP}` the hand's root frame is placed at :math:`T_{OB} = T_{OP} T_{BP}^{-1}`, with
    :math:`T_{BP}` the palm frame in the root frame at the start configuration. Finger-finger and finger-palm
    collisions are not checked. Not thread-safe (it owns one Pinocchio data and one coal request).

    Parameters
    ----------
    hand
        The hand; its collision geometry (``hand.geometry``) is read, never modified.
    obj
        The object: a path, a trimesh or an :class:`~egws.mesh.ObjectModel`. Zero-area facets are left out
        of the BVH.
    """

    def __init__(self, hand: Hand, obj: MeshLike) -> None:
        self._hand = hand
        self._obj = load_object(obj)
        self._model = hand.model
        self._data = hand.model.createData()
        self._gmodel = hand.geometry
        self._gdata = pin.GeometryData(hand.geometry)
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        self._plans: dict[tuple[object, ...], _Plan] = {}

        valid = np.flatnonzero(np.asarray(self._obj.valid))
        self._facet_of_triangle = valid
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(valid), len(self._obj.vertices))
        bvh.addVertices(np.asarray(self._obj.vertices, dtype=float))
        bvh.addTriangles(np.asarray(self._obj.faces)[valid])
        bvh.endModel()
        self._bvh = bvh
        self._triangles = np.asarray(self._obj.vertices)[np.asarray(self._obj.faces)]
        self._bounds = (np.min(self._obj.vertices, axis=0), np.max(self._obj.vertices, axis=0))
        # valid facets around each vertex (coincident vertices merged), as CSR arrays
        _, merged = np.unique(np.round(np.asarray(self._obj.vertices), 12), axis=0, return_inverse=True)
        self._merged_vertex = merged.reshape(-1)
        corners = self._merged_vertex[np.asarray(self._obj.faces)[valid]].reshape(-1)
        order = np.argsort(corners, kind="stable")
        self._vertex_facets = np.repeat(valid, 3)[order]
        self._vertex_start = np.searchsorted(corners[order], np.arange(self._merged_vertex.max() + 2))

        geoms = hand.geometry.geometryObjects
        self._shapes = [g.geometry for g in geoms]
        self._geom_joint = np.array([g.parentJoint for g in geoms], dtype=int)
        self._geom_link = tuple(hand.model.frames[g.parentFrame].name for g in geoms)
        self._geom_finger = tuple(None if (f := hand.finger_of(link)) is None else f.name for link in self._geom_link)
        local, radii = [], []
        for g in geoms:
            shape = g.geometry.clone()  # computeLocalAABB writes into the shape: keep the hand's untouched
            shape.computeLocalAABB()
            local.append(np.asarray(shape.aabb_center, dtype=float))
            radii.append(float(shape.aabb_radius))
        self._local_centre = np.array(local)  # (K, 3) bounding-sphere centre in the geometry frame
        self._joint_centre = np.array([g.placement.act(c) for g, c in zip(geoms, local, strict=True)])  # joint frame
        self._radius = np.array(radii)  # (K,) bounding-sphere radius [m]

    # ------------------------------------------------------------------------------------ properties

    @property
    def hand(self) -> Hand:
        """The hand."""
        return self._hand

    @property
    def obj(self) -> ObjectModel:
        """The object model."""
        return self._obj

    # ------------------------------------------------------------------------------------ public queries

    def start_configuration(self, preshape: str | Preshape) -> FloatArray:
        """Start configuration of a preshape, shape (nq,) [rad].

        Raises
        ------
        InvalidInput
            Unknown preshape, or one that does not fit the hand (unknown joint or finger, value out of limits).
        """
        return self._plan(preshape).q0.copy()

    def base_pose(self, pose: FloatArray | Sequence[Sequence[float]], q: FloatArray | None = None) -> FloatArray:
        r"""Pose :math:`T_{OB} = T_{OP} T_{BP}(q)^{-1}` of the hand's root frame for a palm pose, shape (4, 4).

        Parameters
        ----------
        pose
            Palm pose :math:`T_{OP}` in the object frame, shape (4, 4).
        q
            Configuration (nq,) at which the palm frame is read; default :meth:`Hand.neutral`.
        """
        T = check_pose(pose)
        q = self._hand.neutral() if q is None else q
        return frozen(T @ np.linalg.inv(self._hand.frame_pose(self._hand.palm_frame, q)))

    def link_distances(
        self, q: FloatArray | Sequence[float], pose: FloatArray | Sequence[Sequence[float]]
    ) -> dict[str, float]:
        """Smallest distance [m] from each link with collision geometry to the object (negative: intersecting).

        Parameters
        ----------
        q
            Configuration, shape (nq,).
        pose
            Palm pose in the object frame, shape (4, 4).

        Returns
        -------
        dict
            ``{link: distance}`` in geometry order. A link entirely inside the object has a positive distance
            (to the surface): the BVH is a surface.
        """
        q = np.asarray(q, dtype=float)
        place = self._object_placement(self.base_pose(pose, q))
        d = self._distances(np.arange(len(self._shapes)), q, place)
        out: dict[str, float] = {}
        for k, link in enumerate(self._geom_link):
            out[link] = min(out.get(link, math.inf), float(d[k]))
        return out

    def approach_pose(
        self,
        preshape: str | Preshape,
        approach: FloatArray | Sequence[float],
        roll: float = 0.0,
        *,
        clearance: float = DEFAULT_CLEARANCE,
    ) -> FloatArray:
        r"""Palm pose on the line through the centre of mass where the hand, preshaped, just clears the object.

        The hand, in the preshape's start configuration and oriented by :func:`hand_pose`, starts far out on
        the line :math:`p(s) = c - s\,a` and slides toward the object by conservative advancement: with
        :math:`m(s)` the smallest distance from any collision geometry to the object, a translation by
        :math:`\delta` along :math:`a` shortens every distance by at most :math:`\delta`, so
        :math:`s \leftarrow s - (m(s) - \epsilon)` never overshoots and converges to the first pose with
        :math:`m = \epsilon` = ``clearance``.

        Parameters
        ----------
        preshape
            Preshape (its start configuration is used).
        approach
            Approach direction in the object frame, shape (3,).
        roll
            Roll about the approach direction [rad].
        clearance
            Gap :math:`\epsilon \ge 0` [m] left between the nearest hand geometry and the object. A value
            below the closing tolerance makes the nearest links touch from the start.

        Returns
        -------
        numpy.ndarray
            Palm pose in the object frame, shape (4, 4).

        Raises
        ------
        InvalidInput
            Bad arguments, or the hand slides along the whole line without meeting the object.
        """
        plan = self._plan(preshape)
        a = unit_vector(approach, "approach", error=InvalidInput)
        eps = _finite(clearance, "clearance")
        if eps < 0.0:
            raise InvalidInput(f"clearance must be >= 0, got {eps}")
        c = np.asarray(self._obj.center_of_mass)
        vertices = np.asarray(self._obj.vertices)
        palm = np.linalg.inv(plan.base_in_palm)[:3, 3]  # palm origin in the root frame
        self._forward(plan.q0)
        reach = max(
            float(np.linalg.norm(np.asarray(self._gdata.oMg[k].translation) - palm))
            + float(np.linalg.norm(self._local_centre[k]))
            + float(self._radius[k])
            for k in range(len(self._shapes))
        )
        support = float(np.max((vertices - c) @ -a))
        s = support + reach + eps + 0.01
        s_end = -float(np.max((vertices - c) @ a)) - reach
        every = np.arange(len(self._shapes))
        for _ in range(_MAX_APPROACH_ITERATIONS):
            pose = hand_pose(c - s * a, a, roll)
            gap = float(np.min(self._distances(every, plan.q0, self._object_placement(pose @ plan.base_in_palm))))
            gap -= eps
            if gap <= max(1e-7, 1e-3 * eps):
                return pose
            s -= gap
            if s < s_end:
                raise InvalidInput(f"the hand slides past the object along approach {a.tolist()} without touching it")
        raise InvalidInput(
            f"the approach along {a.tolist()} did not settle within {_MAX_APPROACH_ITERATIONS} distance queries "
            f"(last gap {gap:.3g} m); pass an explicit pose"
        )

    def close(
        self,
        preshape: str | Preshape,
        pose: FloatArray | Sequence[Sequence[float]],
        *,
        step: float = DEFAULT_STEP,
        tolerance: float = DEFAULT_TOLERANCE,
        max_steps: int = DEFAULT_MAX_STEPS,
    ) -> Grasp:
        r"""Close the hand from a preshape at a palm pose until its links touch the object.

        Fingers close one after the other and independently (finger-finger collisions are ignored). For a
        finger with closing joints :math:`j` (rates :math:`r_j`, free set :math:`F`), one step advances the motor
        angle by :math:`\Delta t` and each free joint by :math:`r_j \Delta t`, with

        .. math::

            \Delta t = \min\Bigl(\Delta t_{\lim},\ \max\bigl(\Delta t_{\mathrm{CA}},\
            \frac{h}{\max_{j \in F} |r_j|}\bigr)\Bigr), \qquad
            \Delta t_{\mathrm{CA}} = \min_g \frac{d_g - \tau / 2}{\sum_{j \in F} |r_j| L_{gj}},

        where :math:`h` = ``step``, :math:`\tau` = ``tolerance``, :math:`d_g` the distance of a moving geometry
        :math:`g` to the object, :math:`L_{gj}` a configuration-independent bound on the distance from
        joint :math:`j`'s axis to any point of :math:`g` (so the conservative-advancement step
        :math:`\Delta t_{\mathrm{CA}}` can never reach the object) and :math:`\Delta t_{\lim}` the step that
        brings the first free joint to its limit. Far from the object the hand thus moves in large safe
        steps, near it in steps of :math:`h`. A step after which a link lies in :math:`(0, \tau]` is
        accepted; one that brings a link to :math:`\le 0` is bisected (linear interpolation of the joints)
        until the closest link lies in :math:`(0, \tau]`. A touching link freezes every closing joint that
        moves it; the others carry on (Barrett: a blocked proximal link stops the proximal joint and the
        distal joint keeps closing alone, the TorqueSwitch; a touching distal link stops the finger). A joint
        also stops at its limit. The finger stops when no joint is free.

        Parameters
        ----------
        preshape
            A :class:`Preshape` or a name (:func:`preshape_names`).
        pose
            Palm pose in the object frame, shape (4, 4) (:func:`hand_pose`, :func:`standoff_pose`,
            :meth:`approach_pose`).
        step
            Nominal step :math:`h` [rad] of the fastest free joint near the object, > 0.
        tolerance
            Contact tolerance :math:`\tau` [m], > 0.
        max_steps
            Largest number of distance evaluations per finger.

        Returns
        -------
        Grasp
            The final configuration and contacts; ``reason`` is set when fewer than two bodies touch.

        Raises
        ------
        InvalidInput
            A bad pose, step, tolerance or preshape, or a hand that intersects the object at the start pose
            (a link closer than ``-tolerance`` or a collision geometry inside the object).
        """
        plan = self._plan(preshape)
        T_OP = check_pose(pose)
        h = _finite(step, "step")
        tol = _finite(tolerance, "tolerance")
        if h <= 0.0 or tol <= 0.0:
            raise InvalidInput(f"step and tolerance must be > 0, got step={h}, tolerance={tol}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer) or max_steps < 1:
            raise InvalidInput(f"max_steps must be an integer >= 1, got {max_steps!r}")

        q = plan.q0.copy()
        T_OB = frozen(T_OP @ plan.base_in_palm)
        place = self._object_placement(T_OB)
        dist = self._check_start(q, place, T_OB, tol)

        stops = dict.fromkeys(plan.idle, "idle")
        evaluations = 0
        for finger in plan.fingers:
            stops[finger.name], used = self._close_finger(finger, q, place, h, tol, int(max_steps), dist)
            evaluations += used
        stops = {f.name: stops[f.name] for f in self._hand.fingers if f.name in stops}

        contacts = self._contacts(q, place, T_OB, tol, dist)
        return Grasp(
            preshape=plan.preshape.name,
            pose=T_OP,
            q=frozen(q),
            joint_positions=MappingProxyType(self._hand.q_to_dict(q)),
            contacts=contacts,
            reason=_reason(contacts, stops),
            base_pose=T_OB,
            finger_stops=MappingProxyType(stops),
            evaluations=evaluations,
        )

    # ------------------------------------------------------------------------------------ closing

    def _close_finger(
        self,
        f: _FingerPlan,
        q: np.ndarray,
        place: pin.SE3,
        h: float,
        tol: float,
        max_steps: int,
        dist: np.ndarray,
    ) -> tuple[str, int]:
        """Close one finger in place in ``q`` (and its distances in ``dist``); why it stopped, evaluations used."""
        theta = q[f.q_index].copy()
        free = np.where(f.rates > 0.0, theta < f.target, theta > f.target)
        d = dist[f.geoms]
        evaluations = 0
        free &= ~f.moves[d <= tol].any(axis=0)
        cause = "joint limits"
        while free.any():
            if evaluations >= max_steps:
                cause = "max_steps"
                break
            moving = np.flatnonzero(f.moves[:, free].any(axis=1))
            r = np.where(free, f.rates, 0.0)
            speed = np.abs(r)
            to_limit = np.full(len(r), np.inf)
            to_limit[free] = (f.target[free] - theta[free]) / r[free]
            dt_ca = float(np.min((d[moving] - 0.5 * tol) / (f.lever[moving] @ speed)))
            dt = min(float(np.min(to_limit)), max(dt_ca, h / float(speed.max())))
            at_limit = free & (to_limit <= dt)
            new = theta + r * dt
            new[at_limit] = f.target[at_limit]
            d_new = self._finger_distances(f, moving, new, q, place)
            evaluations += 1
            bisected = float(np.min(d_new)) <= 0.0
            if bisected:
                new, d_new, used = self._bisect(f, moving, theta, new, q, place, tol)
                evaluations += used
                at_limit[:] = False
            theta = new
            d[moving] = d_new
            touching = f.moves[d <= tol].any(axis=0) & free
            if bisected and not touching.any():  # the distance jumped over (0, tol]: stop at the last clear state
                touching = f.moves[moving[int(np.argmin(d_new))]] & free
            free &= ~touching & ~at_limit
            if touching.any():
                cause = "contact"
            elif at_limit.any():
                cause = "joint limits"
        q[f.q_index] = theta
        dist[f.geoms] = d
        return cause, evaluations

    def _bisect(
        self,
        f: _FingerPlan,
        moving: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        q: np.ndarray,
        place: pin.SE3,
        tol: float,
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Halve the step ``lo -> hi`` (clear at ``lo``, intersecting at ``hi``) until the closest link is in (0, tol].

        Returns the joint values, the distances of the moving geometries there and the evaluations used. When
        the distance jumps over the band (which a continuous distance cannot do), the last clear state ``lo``
        is returned; the caller then freezes the closest geometry there as if it touched.
        """
        for used in range(1, _MAX_BISECTIONS + 1):
            mid = 0.5 * (lo + hi)
            d_mid = self._finger_distances(f, moving, mid, q, place)
            closest = float(np.min(d_mid))
            if 0.0 < closest <= tol:
                return mid, d_mid, used
            if closest > tol:
                lo = mid
            else:
                hi = mid
        return lo, self._finger_distances(f, moving, lo, q, place), _MAX_BISECTIONS + 1

    def _finger_distances(
        self, f: _FingerPlan, moving: np.ndarray, values: np.ndarray, q: np.ndarray, place: pin.SE3
    ) -> np.ndarray:
        """Set the finger's closing joints to ``values`` in ``q``; distances of its moving geometries."""
        q[f.q_index] = values
        return self._distances(f.geoms[moving], q, place)

    def _check_start(self, q: np.ndarray, place: pin.SE3, T_OB: FloatArray, tol: float) -> np.ndarray:
        """Distances (K,) of every collision geometry at the start; InvalidInput if one intersects the object.

        A geometry intersects when its distance is below ``-tol``, or when it lies entirely inside the object:
        its bounding-sphere centre inside the object's bounding box and of winding number above 1/2.
        """
        every = np.arange(len(self._shapes))
        d = self._distances(every, q, place)
        deep = [(self._geom_link[k], float(d[k])) for k in every if d[k] < -tol]
        if not deep:
            centres = np.array([self._gdata.oMg[k].act(self._local_centre[k]) for k in every.tolist()])
            centres = centres @ T_OB[:3, :3].T + T_OB[:3, 3]
            lower, upper = self._bounds
            candidates = every[np.all((centres >= lower) & (centres <= upper), axis=1)]
            inside = _winding_numbers(centres[candidates], self._triangles[self._facet_of_triangle]) > 0.5
            deep = [(self._geom_link[int(k)], float(d[int(k)])) for k in candidates[inside]]
            if not deep:
                return d
            where = "inside the object"
        else:
            where = f"deeper than the tolerance {tol:g} m"
        links = ", ".join(f"{link} (distance {dist:.4g} m)" for link, dist in deep)
        raise InvalidInput(
            f"the hand intersects the object at the start pose: {links} {where}; move the palm back along the "
            "approach (ClosingScene.approach_pose finds a clear pose)"
        )

    def _contacts(
        self, q: np.ndarray, place: pin.SE3, T_OB: FloatArray, tol: float, d: np.ndarray
    ) -> tuple[GraspContact, ...]:
        """Contacts of every link within ``tol`` of the object at ``q`` (closest geometry of each link).

        ``d`` holds the distances (K,) of every collision geometry at ``q``.
        """
        every = np.arange(len(self._shapes))
        self._forward(q)
        best: dict[str, int] = {}
        for k in every[d <= tol]:
            link = self._geom_link[int(k)]
            if link not in best or d[k] < d[best[link]]:
                best[link] = int(k)
        out = []
        for link, k in best.items():
            self._result.clear()
            coal.distance(self._bvh, place, self._shapes[k], self._gdata.oMg[k], self._request, self._result)
            point = T_OB[:3, :3] @ np.asarray(self._result.getNearestPoint1()) + T_OB[:3, 3]
            outward = T_OB[:3, :3] @ np.asarray(self._result.normal)  # from the object toward the link
            facet, point = self._contact_facet(int(self._facet_of_triangle[self._result.b1]), point, outward)
            out.append(
                GraspContact(
                    link=link,
                    position=frozen(point),
                    normal=frozen(-np.asarray(self._obj.normals[facet])),
                    facet=facet,
                    finger=self._geom_finger[k],
                    distance=float(d[k]),
                )
            )
        return tuple(out)

    def _contact_facet(self, facet: int, point: FloatArray, outward: FloatArray) -> tuple[int, FloatArray]:
        """The facet a contact lies on, and the point projected onto it.

        coal reports one triangle; when the closest point lies on an edge or a vertex, every facet meeting
        there holds it, and the one whose outward normal is closest to the separation direction ``outward``
        is chosen (for a link lying flat over a face near its edge: the face, not the side).
        """
        merged = self._merged_vertex[np.asarray(self._obj.faces[facet])]
        candidates = np.unique(
            np.concatenate([self._vertex_facets[self._vertex_start[v] : self._vertex_start[v + 1]] for v in merged])
        )
        projected = trimesh.triangles.closest_point(self._triangles[candidates], np.tile(point, (len(candidates), 1)))
        gap = np.linalg.norm(projected - point, axis=1)
        holding = gap <= gap.min() + 1e-9
        score = np.where(holding, np.asarray(self._obj.normals)[candidates] @ outward, -np.inf)
        best = int(np.argmax(score))
        return int(candidates[best]), projected[best]

    # ------------------------------------------------------------------------------------ internals

    def _forward(self, q: np.ndarray) -> None:
        """Joint and collision-geometry placements (in the hand's root frame) for ``q``."""
        pin.forwardKinematics(self._model, self._data, q)
        pin.updateGeometryPlacements(self._model, self._data, self._gmodel, self._gdata)

    def _distances(self, geoms: np.ndarray, q: np.ndarray, place: pin.SE3) -> np.ndarray:
        """Distances [m] from collision geometries to the object (negative when intersecting), shape (len,)."""
        self._forward(q)
        out = np.empty(len(geoms))
        request, result, bvh, oMg = self._request, self._result, self._bvh, self._gdata.oMg
        for i, k in enumerate(geoms.tolist()):
            result.clear()
            out[i] = coal.distance(bvh, place, self._shapes[k], oMg[k], request, result)
        return out

    def _object_placement(self, T_OB: FloatArray) -> pin.SE3:
        """Placement of the object in the hand's root frame, :math:`T_{BO} = T_{OB}^{-1}`."""
        return pin.SE3(np.asarray(T_OB, dtype=float)).inverse()

    def _plan(self, preshape: str | Preshape) -> _Plan:
        """Validate a preshape against the hand and prepare its closing (cached by preshape)."""
        shape = resolve_preshape(self._hand, preshape)
        key = shape.key()
        if key not in self._plans:
            self._plans[key] = self._prepare(shape)
        return self._plans[key]

    def _prepare(self, shape: Preshape) -> _Plan:
        """Build the :class:`_Plan` of a preshape (see :meth:`_plan`)."""
        hand = self._hand
        fingers = {f.name: f for f in hand.fingers}
        try:
            q0 = hand.q_from_dict(shape.start)
        except LinkNotFound as exn:
            raise InvalidInput(f"preshape {shape.name!r} does not fit hand {hand.name!r}: {exn}") from exn
        outside = hand.joints_outside_limits(q0)
        if outside:
            values = {j: round(hand.q_to_dict(q0)[j], 6) for j in outside}
            raise InvalidInput(f"preshape {shape.name!r}: start values outside the joint limits: {values}")
        plans = []
        for closing in shape.closing:
            if closing.finger not in fingers:
                raise InvalidInput(
                    f"preshape {shape.name!r} closes finger {closing.finger!r}, which hand {hand.name!r} lacks; "
                    f"fingers: {', '.join(fingers)}"
                )
            plans.append(self._prepare_finger(shape.name, closing, fingers[closing.finger].joint_names, q0))
        closed = {c.finger for c in shape.closing}
        return _Plan(
            preshape=shape,
            q0=frozen(q0),
            base_in_palm=frozen(np.linalg.inv(hand.frame_pose(hand.palm_frame, q0))),
            fingers=tuple(plans),
            idle=tuple(f for f in fingers if f not in closed),
        )

    def _prepare_finger(
        self, name: str, closing: FingerClosing, finger_joints: Sequence[str], q0: np.ndarray
    ) -> _FingerPlan:
        """Indices, limits, moved geometries and speed bounds of one closing finger."""
        model = self._model
        joint_ids, q_index = [], []
        for joint in closing.joints:
            if joint not in finger_joints:
                raise InvalidInput(
                    f"preshape {name!r}: joint {joint!r} is not a joint of finger {closing.finger!r} "
                    f"({', '.join(finger_joints)})"
                )
            j = int(model.getJointId(joint))
            kind = model.joints[j].shortname()
            if kind not in _REVOLUTE | _PRISMATIC:
                raise InvalidInput(
                    f"preshape {name!r}: closing joint {joint!r} is of type {kind}; only bounded revolute and "
                    "prismatic joints can close"
                )
            joint_ids.append(j)
            q_index.append(int(model.idx_qs[j]))
        q_idx = np.array(q_index)
        rates = np.array(closing.rates)
        target = np.where(rates > 0.0, self._hand.q_upper[q_idx], self._hand.q_lower[q_idx])
        if not np.all(np.isfinite(target)):
            raise InvalidInput(f"preshape {name!r}: closing joints of {closing.finger!r} need finite limits")
        supports = [set(model.supports[int(p)]) for p in self._geom_joint]
        geoms = np.array([k for k, sup in enumerate(supports) if sup & set(joint_ids)], dtype=int)
        moves = np.array([[j in supports[k] for j in joint_ids] for k in geoms], dtype=bool).reshape(-1, len(joint_ids))
        lever = np.array([[self._lever(int(k), j) for j in joint_ids] for k in geoms]).reshape(-1, len(joint_ids))
        return _FingerPlan(closing.finger, q_idx, rates, target, geoms, moves, lever)

    def _lever(self, k: int, joint: int) -> float:
        r"""Bound on the speed [m/rad] of any point of geometry ``k`` per unit speed of ``joint`` (0 if not moved).

        For a revolute joint, the lever arm of a point :math:`x` is at most :math:`|x - o_j|`, and along the
        chain :math:`j = i_0, i_1, \dots, i_m` (the geometry's parent joint) the joint origins are rigidly
        linked: :math:`|x - o_j| \le \sum_{l \ge 1} |o_{i_l} - o_{i_{l-1}}| + |c_k - o_{i_m}| + \rho_k`, with
        :math:`c_k, \rho_k` the bounding sphere; prismatic joints on the path add their largest travel.
        A prismatic closing joint moves every point at its own speed (1).
        """
        model = self._model
        path = [int(i) for i in model.supports[int(self._geom_joint[k])]]
        if joint not in path:
            return 0.0
        if model.joints[joint].shortname() in _PRISMATIC:
            return 1.0
        arm = float(np.linalg.norm(self._joint_centre[k])) + float(self._radius[k])
        for i in path[path.index(joint) :]:
            if i != joint:
                arm += float(np.linalg.norm(model.jointPlacements[i].translation))
            if model.joints[i].shortname() in _PRISMATIC:
                qi = int(model.idx_qs[i])
                arm += max(abs(float(model.lowerPositionLimit[qi])), abs(float(model.upperPositionLimit[qi])))
        return arm


def close_grasp(
    hand: Hand,
    obj: MeshLike,
    preshape: str | Preshape,
    pose: FloatArray | Sequence[Sequence[float]],
    *,
    step: float = DEFAULT_STEP,
    tolerance: float = DEFAULT_TOLERANCE,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> Grasp:
    """Close ``hand`` on ``obj`` from a preshape at a palm pose (one-shot :meth:`ClosingScene.close`).

    This builds the object's BVH on every call; to close many grasps on one object, build a
    :class:`ClosingScene` once and call its :meth:`~ClosingScene.close`.

    Parameters
    ----------
    hand
        The hand.
    obj
        The object (path, trimesh or :class:`~egws.mesh.ObjectModel`); its frame is the world frame.
    preshape
        A :class:`Preshape` or a name (:func:`preshape_names`).
    pose
        Palm pose in the object frame, shape (4, 4).
    step, tolerance, max_steps
        See :meth:`ClosingScene.close`.

    Returns
    -------
    Grasp
        The closed grasp.
    """
    return ClosingScene(hand, obj).close(preshape, pose, step=step, tolerance=tolerance, max_steps=max_steps)


# ------------------------------------------------------------------------------------------------ helpers


def _reason(contacts: tuple[GraspContact, ...], stops: Mapping[str, str]) -> str | None:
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


def _finite(value: float, name: str) -> float:
    """A finite float; InvalidInput otherwise."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exn:
        raise InvalidInput(f"{name} must be a number, got {value!r}") from exn
    if not math.isfinite(x):
        raise InvalidInput(f"{name} must be finite, got {x}")
    return x


def _winding_numbers(points: FloatArray, triangles: FloatArray) -> FloatArray:
    r"""Generalised winding numbers of points with respect to a triangle mesh, shape (P,).

    .. math::

        w(x) = \frac{1}{4\pi} \sum_f \Omega_f(x), \qquad
        \tan\frac{\Omega_f}{2} = \frac{a \cdot (b \times c)}
        {|a||b||c| + (a \cdot b)|c| + (b \cdot c)|a| + (c \cdot a)|b|},

    with :math:`a, b, c` the vertices of facet :math:`f` minus :math:`x` (van Oosterom and Strackee): about 1
    inside a closed outward mesh, 0 outside.
    """
    if len(points) == 0:
        return np.zeros(0)
    rel = triangles[None, :, :, :] - points[:, None, None, :]  # (P, F, 3, 3)
    a, b, c = rel[..., 0, :], rel[..., 1, :], rel[..., 2, :]
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    det = _dot(a, np.cross(b, c))
    denom = la * lb * lc + _dot(a, b) * lc + _dot(b, c) * la + _dot(c, a) * lb
    return np.sum(2.0 * np.arctan2(det, denom), axis=1) / (4.0 * np.pi)


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    """Row-wise dot product of two (P, F, 3) arrays, shape (P, F)."""
    return np.einsum("pfi,pfi->pf", u, v)
