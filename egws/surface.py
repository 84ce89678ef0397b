r"""Contacts against the object's surface: each contact must lie on it and its normal must point into the object.

A wrong contact does not fail downstream: a point 1 m away from a 6 cm box, a contact normal pointing out of the
object, or a mesh in millimetres with contacts in metres all give a plausible, wrong Q. :func:`check_contacts`
refuses them before any wrench is built.

For a contact at :math:`p` [m] the closest point of the surface is

.. math::

    q^\star = \arg\min_{q \in \bigcup_f T_f} \|p - q\|, \qquad d = \|p - q^\star\| \quad [\text{m}],

over the triangles :math:`T_f` of positive area. The contact is on the surface when :math:`d \le \varepsilon`, the
tolerance [m] (default :data:`RELATIVE_TOLERANCE` times the object's size :math:`L`, the diagonal of its bounding
box). Its inward normal :math:`n` must satisfy

.. math::

    n \cdot m < 0, \qquad m = \sum_{f : d_f \le d + \delta} \alpha_f\, n_f,

where :math:`n_f` is the outward normal of facet :math:`f`, :math:`d_f` its distance to :math:`p`, and
:math:`\alpha_f` the angle [rad] the facet spans around its own closest point (:math:`2\pi` inside the facet,
:math:`\pi` on an edge, the facet's corner angle on a vertex): :math:`m` is the angle-weighted pseudo-normal of
Baerentzen and Aanaes (2005), so on a face it is the face's normal, on an edge the sum of the two faces' normals
and on a vertex the angle-weighted sum of the facets meeting there. Every direction of the (negated) normal cone
of a convex edge or vertex passes the test, and every such direction reversed fails it. :math:`\delta` is
:data:`RELATIVE_SNAP` times :math:`L`: facets that close to the nearest count as meeting at the contact.

A contact that names the facet :math:`f` it lies on (a closing's contacts do) is checked on that facet alone: when
it lies within :math:`\varepsilon` of :math:`T_f` and its normal is :math:`-n_f`, it is on the surface (its
distance to the surface is at most that to :math:`T_f`) and its normal points into the object through
:math:`T_f`, which the search would confirm (:math:`-n_f \cdot m < 0` wherever :math:`T_f` meets a face, an
edge or a vertex that is not a knife edge); a contact that fails this is searched as any other.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from .arrays import FloatArray
from .contacts import Contact
from .contacts import check_contacts as check_contact_items
from .exceptions import EgwsWarning, InvalidContact, InvalidInput
from .mesh import ObjectModel, load_object
from .proximity import RELATIVE_SNAP, SurfacePoints, closest_on_triangles, closest_points, object_size, surface_data
from .tolerances import TOL
from .validation import positive_scalar

__all__ = [
    "RELATIVE_SNAP",
    "RELATIVE_TOLERANCE",
    "SurfacePoints",
    "check_contacts",
    "closest_points",
    "object_size",
]

#: Default surface tolerance as a fraction of the object's size :math:`L` (bounding-box diagonal) (dimensionless):
#: 1 % of :math:`L` is 1.3 mm on the paper's 6 x 6 x 10 cm box, five times the chord error of its 29-section
#: cylinder and a quarter of the cup's 5 mm wall.
RELATIVE_TOLERANCE = 1e-2

#: ``|n . m|`` below this (unit vectors) means the contact normal is tangent to the surface (dimensionless).
TANGENT_TOLERANCE = TOL.orthonormal

#: Unit mix-ups recognised, as (factor, object's unit, contacts' unit): the contact positions times ``factor``
#: lie on the surface when the object is in ``object's unit`` and the contacts in ``contacts' unit``.
UNIT_MIXUPS: tuple[tuple[float, str, str], ...] = (
    (1000.0, "millimetres", "metres"),
    (1e-3, "metres", "millimetres"),
    (100.0, "centimetres", "metres"),
    (1e-2, "metres", "centimetres"),
)

#: Factors of :data:`UNIT_MIXUPS` also suspected when the contacts are not on the rescaled surface but their RMS
#: distance from the origin is within a factor 3 of the rescaled object's (a contact 1 m off a 6 cm box is not).
SUSPECTED_FACTORS = (1000.0, 1e-3)


def _vec(v: FloatArray) -> str:
    return "(" + ", ".join(f"{x + 0.0:.6g}" for x in v) + ")"  # + 0.0 prints -0.0 as 0


def _listed(indices: np.ndarray, singular: str, plural: str) -> str:
    """``"contact 3 is"`` or ``"contacts 1, 2 are"``: the contacts named, with the verb for their count."""
    if indices.size == 1:
        return f"contact {int(indices[0])} {singular}"
    return f"contacts {', '.join(str(int(i)) for i in indices)} {plural}"


def _unit_mixup(obj: ObjectModel, positions: FloatArray, tolerance: float) -> str:
    """Why every contact may be off the surface: a unit mix-up, or ``""`` if none is recognised."""
    surf = surface_data(obj)
    for factor, object_unit, contact_unit in UNIT_MIXUPS:
        if np.all(closest_points(obj, positions * factor).distances <= tolerance):
            return (
                f"the object looks like it is in {object_unit} and the contacts in {contact_unit} (the contact "
                f"positions times {factor:g} lie on its surface): give both in metres"
            )
    spread = float(np.sqrt(np.mean((positions * positions).sum(axis=1))))
    for factor, object_unit, contact_unit in UNIT_MIXUPS:
        ratio = spread * factor / surf.spread if surf.spread > 0.0 else 0.0
        if factor in SUSPECTED_FACTORS and 1.0 / 3.0 <= ratio <= 3.0:
            return (
                f"the object looks like it is in {object_unit} and the contacts in {contact_unit} (the contacts "
                f"lie about {factor:g} times too {'close to' if factor > 1 else 'far from'} the origin): give both "
                "in metres"
            )
    return ""


def _off_surface_message(
    obj: ObjectModel, positions: FloatArray, found: SurfacePoints, off: np.ndarray, tolerance: float
) -> str:
    surf = surface_data(obj)
    k = int(off[0])
    side = "outside" if found.outside[k] else "inside"
    distance = float(found.distances[k])
    relative = distance / surf.size
    message = (
        f"contact {k} at {_vec(positions[k])} m is {distance:.4g} m {side} the object's surface "
        f"({relative:.3g} x its size {surf.size:.4g} m), more than the surface tolerance {tolerance:.4g} m"
    )
    if off.size > 1:
        message += f"; {_listed(off[1:], 'is', 'are')} off it too"
    if off.size == positions.shape[0]:
        mixup = _unit_mixup(obj, positions, tolerance)
        if mixup:
            message += f"; {mixup}"
    return message


def _on_their_facets(obj: ObjectModel, items: Sequence[Contact], facets: Sequence[int | None], eps: float) -> bool:
    """Whether every contact lies within ``eps`` [m] of its named facet (of positive area) with its inward normal."""
    if len(facets) != len(items) or any(f is None or not 0 <= int(f) < obj.facet_count for f in facets):
        return False
    index = np.asarray(facets, dtype=int)  # every entry checked to be a facet index above
    if not np.all(np.asarray(obj.valid)[index]):
        return False
    positions = np.array([c.position for c in items])
    normals = np.array([c.normal for c in items])
    nearest, _, _ = closest_on_triangles(obj, positions, index)
    near = np.linalg.norm(positions - nearest, axis=1) <= eps
    inward = np.einsum("ij,ij->i", normals, -np.asarray(obj.normals)[index]) >= 1.0 - TOL.orthonormal
    return bool(np.all(near & inward))


def check_contacts(
    obj: ObjectModel,
    contacts: tuple[Contact, ...],
    *,
    tolerance: float | None = None,
    flip_normals: bool = False,
    facets: Sequence[int | None] | None = None,
) -> tuple[tuple[Contact, ...], tuple[str, ...]]:
    r"""Check that every contact lies on the object's surface with its normal pointing into the object.

    Parameters
    ----------
    obj
        The object (an :class:`~egws.mesh.ObjectModel`, or anything :func:`~egws.mesh.load_object` reads).
    contacts
        The contacts, positions [m] in the object's frame, normals inward.
    tolerance
        Largest distance :math:`\varepsilon` [m] of a contact from the surface; ``None`` for
        :data:`RELATIVE_TOLERANCE` times the object's size :math:`L` (its bounding-box diagonal).
    flip_normals
        Reverse a normal that points out of the object (:math:`n \cdot m > 0`) instead of refusing it; each flip
        is returned as a note and issued as an :class:`~egws.exceptions.EgwsWarning`.
    facets
        The input facet each contact lies on, where known (``None`` entries for the others), one per contact:
        when every contact is within the tolerance of its facet with that facet's inward normal, no search is
        needed (see the module docstring); otherwise every contact is searched.

    Returns
    -------
    contacts, notes
        The contacts (those flipped replaced by copies with :math:`-n`) and one note per flipped normal
        (``"contact 2: normal flipped to point into the object"``).

    Raises
    ------
    InvalidContact
        A contact is farther than :math:`\varepsilon` from the surface (the message names it, its position, its
        distance in m and in multiples of :math:`L`, and the tolerance; a unit mix-up of the object and the
        contacts is named), a normal is tangent to the surface, or a normal points out of the object and
        ``flip_normals`` is false.
    InvalidInput
        ``tolerance`` is negative or not finite.
    """
    obj = load_object(obj)
    items = check_contact_items(contacts)
    surf = surface_data(obj)
    eps = (
        RELATIVE_TOLERANCE * surf.size
        if tolerance is None
        else positive_scalar(tolerance, "surface tolerance", InvalidInput, allow_zero=True, unit="m")
    )
    positions = np.array([c.position for c in items])
    if facets is not None and _on_their_facets(obj, items, facets, eps):
        return items, ()
    found = closest_points(obj, positions)
    off = np.flatnonzero(found.distances > eps)
    if off.size:
        raise InvalidContact(_off_surface_message(obj, positions, found, off, eps))
    normals = np.array([c.normal for c in items])
    cosines = np.einsum("ij,ij->i", normals, found.pseudo_normals)
    defined = np.linalg.norm(found.pseudo_normals, axis=1) > 0.0
    tangent = np.flatnonzero(defined & (np.abs(cosines) <= TANGENT_TOLERANCE))
    if tangent.size:
        k = int(tangent[0])
        raise InvalidContact(
            f"contact {k}: normal {_vec(normals[k])} is tangent to the surface at {_vec(found.points[k])} m "
            f"(outward surface normal {_vec(found.pseudo_normals[k])}); a contact normal points into the object"
        )
    flipped = np.flatnonzero(defined & (cosines > TANGENT_TOLERANCE))
    if flipped.size and not flip_normals:
        k = int(flipped[0])
        others = f"; {_listed(flipped[1:], 'points', 'point')} out too" if flipped.size > 1 else ""
        raise InvalidContact(
            f"contact {k}: normal {_vec(normals[k])} points out of the object at {_vec(found.points[k])} m "
            f"(outward surface normal {_vec(found.pseudo_normals[k])}, cosine {cosines[k]:+.3g}); contact normals "
            f"point into the object (flip_normals=True reverses them){others}"
        )
    notes = [
        f"contact {k}: normal not checked, the facets meeting at {_vec(found.points[k])} m face opposite ways"
        for k in np.flatnonzero(~defined)
    ]
    result = list(items)
    for j in flipped.tolist():
        result[j] = replace(items[j], normal=-items[j].normal)
        note = f"contact {j}: normal flipped to point into the object"
        warnings.warn(note, EgwsWarning, stacklevel=2)
        notes.append(note)
    return tuple(result), tuple(notes)
