r"""Creases of an object mesh and the normal uncertainty of a contact near one: the coupled model's edge margin.

A contact at a sharp edge or corner of the object has no single normal: a fingertip resting on a box edge pushes
along any direction between the two faces' normals, set by where the link's surface meets the edge, and a motion of
a millimetre rolls it around the edge. The default (coupled) model therefore takes the worst case over the normals
a contact may have. An edge of the mesh is a *crease* when its two facets' outward normals differ by more than
:data:`CREASE_ANGLE` (the tessellation of a smooth surface, such as the shipped cylinder's 12.4 degree sections,
is not a crease); a boundary edge of an open mesh is a crease of 90 degrees. A contact at distance :math:`d` from a
crease whose facet normals make angles :math:`\beta_1, \beta_2` with the contact's own normal gets the normal
uncertainty

.. math::

    \beta = \max_{\text{creases}} \min\bigl(\max(\beta_1, \beta_2),\ \beta_{\text{roll}}\bigr)\, w(d / \rho), \qquad
    w(t) = 1 - (3 t^2 - 2 t^3) \text{ for } t < 1, \quad w(t) = 0 \text{ beyond},

with :math:`\rho` = :data:`CREASE_RADIUS`: full at the crease, none beyond :math:`\rho`, smooth (:math:`C^1`)
between, so that Q stays continuous in the pose. :math:`\beta_{\text{roll}}` = :data:`CREASE_ROLL` bounds how far
the normal turns: a rounded link on an edge keeps its own surface normal, which turns by :math:`\delta / R` as it
rolls by :math:`\delta` (0.5 mm on the physics check's 5 mm probe: 5.7 degrees).

A force within the friction cone (half-angle :math:`\alpha = \arctan \mu`) of *every* normal within
:math:`\beta` of :math:`n` lies within :math:`\alpha - \beta` of :math:`n` (spherical caps are geodesically
convex), so the worst case over those normals is the contact with the narrower cone

.. math:: \mu' = \tan \max(\alpha - \beta, 0)

(:func:`crease_friction`): on a box edge with :math:`\mu = 0.5` (:math:`\alpha` = 26.57 degrees) and the 5 degree
roll, :math:`\mu' = \tan 21.57^\circ = 0.395`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .arrays import FloatArray

if TYPE_CHECKING:
    from .mesh import ObjectModel

__all__ = [
    "CREASE_ANGLE",
    "CREASE_RADIUS",
    "CREASE_ROLL",
    "Creases",
    "crease_friction",
    "creases",
    "normal_uncertainty",
]

#: Dihedral angle above which an edge is a crease [rad] (30 degrees).
CREASE_ANGLE = float(np.radians(30.0))

#: Distance from a crease within which a contact's normal is uncertain [m]: the 2 mm an object moves in the
#: physics check before a grasp counts as broken (docs/physics.md).
CREASE_RADIUS = 2e-3

#: Largest normal uncertainty one crease gives a contact [rad] (5 degrees; see the module docstring).
CREASE_ROLL = float(np.radians(5.0))


class Creases:
    r"""The creases of an object: segments :math:`a_e b_e` [m] and the outward normals of their facets.

    Attributes
    ----------
    start, stop
        Segment end points [m], shape (E, 3) each.
    normals
        Outward unit normals of the two facets of each crease, shape (E, 2, 3) (a boundary edge repeats its
        facet's normal rotated by 90 degrees about the edge, pointing off the mesh).
    """

    def __init__(self, start: FloatArray, stop: FloatArray, normals: FloatArray) -> None:
        self.start, self.stop, self.normals = start, stop, normals
        self._tree: Any = None  # a k-d tree of the segments' midpoints, built on the first :meth:`near`
        self._reach = 0.0

    def __len__(self) -> int:
        return int(self.start.shape[0])

    def near(self, points: FloatArray, radius: float) -> np.ndarray:
        r"""The creases that may pass within ``radius`` [m] of one of ``points`` (k, 3): sorted indices (n,).

        Every crease within ``radius`` is among them: its midpoint lies within ``radius`` plus the longest
        half-length :math:`\max_e |b_e - a_e| / 2` of the point (a k-d tree of the midpoints, built once).
        """
        from scipy.spatial import cKDTree

        if self._tree is None:
            self._tree = cKDTree(0.5 * (self.start + self.stop))
            self._reach = float(0.5 * np.linalg.norm(self.stop - self.start, axis=1).max()) if len(self) else 0.0
        found = self._tree.query_ball_point(np.asarray(points, dtype=float), float(radius) + self._reach)
        return np.unique(np.concatenate([np.asarray(f, dtype=np.intp) for f in found] + [np.zeros(0, np.intp)]))


def creases(obj: ObjectModel, angle: float = CREASE_ANGLE) -> Creases:
    """The creases of ``obj`` (cached on the object for the default angle)."""
    if angle == CREASE_ANGLE:
        return obj.memo(("creases", angle), lambda: _creases(obj, angle))
    return _creases(obj, angle)


def _creases(obj: ObjectModel, angle: float) -> Creases:
    faces = np.asarray(obj.faces)[np.asarray(obj.valid)]
    normals = np.asarray(obj.normals)[np.asarray(obj.valid)]
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(faces)), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, owner = edges[order], owner[order]
    same = np.all(edges[1:] == edges[:-1], axis=1)
    first = np.flatnonzero(same)  # edge i and i + 1 are one shared edge
    pair_normals = np.stack([normals[owner[first]], normals[owner[first + 1]]], axis=1)
    cosines = np.einsum("ex,ex->e", pair_normals[:, 0], pair_normals[:, 1])
    sharp = first[cosines < np.cos(angle)]
    shared = np.zeros(len(edges), dtype=bool)
    shared[first] = shared[first + 1] = True
    boundary = np.flatnonzero(~shared)
    vertices = np.asarray(obj.vertices, dtype=float)
    start = np.concatenate([vertices[edges[sharp, 0]], vertices[edges[boundary, 0]]])
    stop = np.concatenate([vertices[edges[sharp, 1]], vertices[edges[boundary, 1]]])
    own = normals[owner[boundary]]
    along = vertices[edges[boundary, 1]] - vertices[edges[boundary, 0]]
    off = np.cross(along, own)
    off /= np.maximum(np.linalg.norm(off, axis=1, keepdims=True), 1e-300)
    centroid = np.asarray(obj.centroids)[np.asarray(obj.valid)][owner[boundary]]
    off *= np.sign(np.einsum("ex,ex->e", off, vertices[edges[boundary, 0]] - centroid))[:, None]
    boundary_normals = np.stack([own, off], axis=1)
    all_normals = np.concatenate([pair_normals[cosines < np.cos(angle)], boundary_normals]).reshape(-1, 2, 3)
    return Creases(start.reshape(-1, 3), stop.reshape(-1, 3), all_normals)


def _weight(t: FloatArray) -> FloatArray:
    r""":math:`w(t) = 1 - (3 t^2 - 2 t^3)` on :math:`[0, 1]`, 0 beyond."""
    t = np.clip(t, 0.0, 1.0)
    out: FloatArray = 1.0 - t * t * (3.0 - 2.0 * t)
    return out


def normal_uncertainty(
    found: Creases,
    positions: FloatArray,
    normals: FloatArray,
    radius: float = CREASE_RADIUS,
    cap: float = CREASE_ROLL,
) -> FloatArray:
    r"""Each contact's normal uncertainty :math:`\beta` [rad] (module docstring), shape (k,).

    Parameters
    ----------
    found
        The object's creases (:func:`creases`).
    positions
        Contact points on the object [m], shape (k, 3).
    normals
        Inward unit contact normals, shape (k, 3).
    radius
        :math:`\rho` [m].
    cap
        :math:`\beta_{\text{roll}}` [rad], the largest :math:`\beta` of one crease.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = -np.asarray(normals, dtype=float).reshape(-1, 3)  # outward, like the facets'
    if len(found) == 0 or len(p) == 0:
        return np.zeros(len(p))
    near = found.near(p, radius)  # the others are beyond the radius: weight 0
    if near.size == 0:
        return np.zeros(len(p))
    a, b, found_normals = found.start[near], found.stop[near], found.normals[near]
    ab = b - a
    t = np.clip(
        np.einsum("kex,ex->ke", p[:, None, :] - a[None], ab) / np.maximum(np.einsum("ex,ex->e", ab, ab), 1e-300), 0, 1
    )
    closest = a[None] + t[..., None] * ab[None]
    distance = np.linalg.norm(p[:, None, :] - closest, axis=2)  # (k, E)
    cosines = np.clip(np.einsum("kx,efx->kef", n, found_normals), -1.0, 1.0)
    angles = np.minimum(np.arccos(cosines).max(axis=2), cap)  # (k, E)
    out: FloatArray = (angles * _weight(distance / radius)).max(axis=1)
    return out


def crease_friction(friction: float, beta: FloatArray) -> FloatArray:
    r"""The worst-case friction :math:`\mu' = \tan \max(\arctan \mu - \beta, 0)` of each contact, shape (k,).

    A contact of :math:`\beta = 0` (beyond every crease's margin) keeps :math:`\mu` exactly (not its round trip
    through :math:`\tan \arctan`, one unit in the last place off), so the margin leaves those grasps unchanged bit
    for bit.
    """
    mu, b = float(friction), np.asarray(beta, dtype=float)
    out: FloatArray = np.where(b > 0.0, np.tan(np.maximum(np.arctan(mu) - b, 0.0)), mu)
    return out
