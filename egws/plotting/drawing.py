"""What a grasp picture draws on its 3-D axes: facet colours, contact cones, the weakest push, the camera, the text."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from ..arrays import FloatArray
from ..contacts import Contact
from ..mesh import ObjectModel
from ..quality import QualityResult
from .canvas import needs_log_scale
from .geometry import direction, faces
from .style import CMAP, CONTACT_COLOR, NAN_COLOR, SEGMENTS, VIEW_OFFSETS, WEAK_COLOR


@dataclass(frozen=True)
class GraspPicture:
    """What a grasp picture shows: the object and its quality, the contacts with their labels, the hand.

    Attributes
    ----------
    obj
        The object, heat-mapped by ``quality.facet_forces``.
    quality
        The quality result on ``obj``.
    contacts
        The contacts drawn (object frame), each with its normal force ~ ``max_force`` [N].
    labels
        One label per contact.
    cones
        Whether to draw each contact's friction cone (of its ``friction``); otherwise its normal force only.
    hand
        The hand's polygons (object frame [m], (n_i, 3) each), or none.
    name
        The grasp's name (for the title).
    info
        First lines of the text box (hand, grasp, binding joints).
    reason
        Why Q = 0, for the line under the title and the text box; None when it is not said.
    """

    obj: ObjectModel
    quality: QualityResult
    contacts: tuple[Contact, ...]
    labels: tuple[str, ...]
    cones: bool
    hand: tuple[FloatArray, ...] = ()
    name: str = ""
    info: tuple[str, ...] = ()
    reason: str | None = None


def short(link: str) -> str:
    """A link name without its ``_link`` suffix, for labels."""
    return link.removesuffix("_link")


def facet_colors(forces: FloatArray, scale: FloatArray | None = None) -> tuple[FloatArray, Normalize | None]:
    """RGBA per facet, shape (F, 4), and the colour scale (None when no facet has a force).

    The scale spans the finite values of ``scale`` (default ``forces``: a decimated drawing colours its triangles
    on the full mesh's scale).
    """
    reference = forces if scale is None else scale
    colors = np.tile(NAN_COLOR, (len(forces), 1))
    known = ~np.isnan(forces)
    finite = reference[np.isfinite(reference)]
    if not known.any():
        return colors, None
    top = float(finite.max()) if finite.size else 1.0
    low = float(finite.min()) if finite.size else 0.0
    norm: Normalize = (
        LogNorm(low, top) if low > 0.0 and needs_log_scale(finite) else Normalize(low, top if top > low else low + 1.0)
    )
    capped = np.minimum(forces[known], top)
    colors[known] = colormaps[CMAP](norm(capped))
    return colors, norm


def weak_facets(quality: QualityResult, forces: FloatArray) -> tuple[int, ...]:
    """Facets drawn as weakest: the weakest and its ties.

    None when Q = 0 (a grasp that is not force closure has no weakest facet: every facet it cannot resist ties at
    zero), and none when every evaluated facet ties.
    """
    if quality.weakest_facet is None or quality.q == 0.0:
        return ()
    ties = quality.weakest_facets or (quality.weakest_facet,)
    if len(ties) >= int(np.count_nonzero(~np.isnan(forces))) > 1:
        return ()
    return ties


def open_grasp_line(quality: QualityResult, reason: str | None) -> str | None:
    """The line under the title of a grasp with Q = 0: ``"not force closure: <reason>"`` (None when Q > 0)."""
    if quality.q > 0.0:
        return None
    why = reason or quality.reason or "Q = 0"
    return why if why.startswith("not force closure") else f"not force closure: {why}"


def summary(picture: GraspPicture, weak: Sequence[int]) -> str:
    """The text box: hand and grasp, Q, the weakest facet (or why there is none), the contacts' force bounds."""
    quality, reason = picture.quality, picture.reason
    lines = list(picture.info)
    lines.append(f"Q       {quality.q:.4g} N")
    if quality.q == 0.0:
        lines.append("no weakest facet (Q = 0)")
    elif weak:
        lines.append(f"weakest facet {quality.weakest_facet}" + (f" (+{len(weak) - 1} tied)" if len(weak) > 1 else ""))
    elif quality.weakest_facet is not None:
        value = quality.facet_forces[quality.weakest_facet]
        lines.append(f"every facet ties at s_f = {value:.3g} N")
    if quality.q > 0.0 and (reason or not quality.force_closure):  # at Q = 0 the line under the title says why
        lines.extend(textwrap.wrap(reason or quality.reason or "not force closure", 44))
    if picture.contacts:
        bounds = (f"{label} {c.max_force:.3g}" for c, label in zip(picture.contacts, picture.labels, strict=True))
        lines.append("f_max   " + ", ".join(bounds) + " N")
    return "\n".join(lines)


def draw_contacts(ax: Axes3D, picture: GraspPicture, length: float, camera: FloatArray) -> list[FloatArray]:
    """Each contact's cone (apex on the contact, opening outward) and normal force; returns the drawn points.

    A contact on a surface facing the camera is drawn over the object; one facing away is drawn under it, so the
    object hides it (the hand is translucent). The cone's edges are :meth:`~egws.contacts.Contact.edge_directions`;
    the arrow's length is ``length`` times the contact's share of the largest ``max_force`` (at least a quarter).
    """
    if not picture.contacts:
        return []
    biggest = max(c.max_force for c in picture.contacts)
    drawn: list[FloatArray] = []
    for c, label in zip(picture.contacts, picture.labels, strict=True):
        z = 3.0 if faces(c.normal, camera) else 0.0
        scale = length * max(c.max_force / biggest, 0.25)
        tail = c.position - scale * c.normal
        if picture.cones and c.friction > 0.0:
            drawn.append(_draw_cone(ax, c.position, c.position - scale * c.edge_directions(SEGMENTS), z))
        force = scale * c.normal
        ax.quiver(*tail, *force, color=CONTACT_COLOR, linewidth=1.8, arrow_length_ratio=0.25, zorder=z + 0.1)
        ax.scatter(*c.position, color="black", s=18, zorder=z + 0.2, depthshade=False)
        ax.text(*tail, f" {label}", color="black", fontsize=9, zorder=z + 0.3)
        drawn.append(tail[None])
    return drawn


def _draw_cone(ax: Axes3D, apex: FloatArray, base: FloatArray, z: float) -> FloatArray:
    """A translucent cone from ``apex`` (3,) to the ring ``base`` (M, 3) [m], with its rim; returns ``base``."""
    ring = [(base[k], base[(k + 1) % len(base)]) for k in range(len(base))]
    cone = Poly3DCollection(
        [np.array([apex, a, b]) for a, b in ring], facecolors=(*CONTACT_COLOR, 0.18), edgecolors="none"
    )
    cone.set_zorder(z)
    ax.add_collection3d(cone, autolim=False)
    rim = Line3DCollection([[a, b] for a, b in ring], colors=[CONTACT_COLOR], linewidths=1)
    rim.set_zorder(z)
    ax.add_collection3d(rim, autolim=False)
    return base


def draw_weakest(
    ax: Axes3D, obj: ObjectModel, quality: QualityResult, facet: int, length: float, camera: FloatArray
) -> FloatArray:
    """Outline of the weakest facet and the arrow of the weakest push ending on it; returns the arrow's tail."""
    corners = np.asarray(obj.vertices)[np.asarray(obj.faces)[facet]]
    loop = np.vstack([corners, corners[:1]])
    ax.plot(*loop.T, color=WEAK_COLOR, linewidth=2.5, zorder=7)
    point = np.asarray(quality.weakest_point if quality.weakest_point is not None else corners.mean(axis=0))
    push = np.zeros(3) if quality.direction is None else np.asarray(quality.direction[:3], dtype=float)
    if np.linalg.norm(push) < 1e-12:
        push = -np.asarray(obj.normals[facet])
    push = push / np.linalg.norm(push)
    tail = point - length * push
    ax.quiver(*tail, *(length * push), color=WEAK_COLOR, linewidth=3.0, arrow_length_ratio=0.22, zorder=8)
    ax.scatter(*point, color=WEAK_COLOR, s=40, zorder=8, depthshade=False, edgecolors="white")
    rightward = float(push @ np.cross([0.0, 0.0, 1.0], camera)) > 0.0  # the tail is on the left of the screen
    label = f" weakest push \n {quality.facet_forces[facet]:.3g} N "
    side = "right" if rightward else "left"
    ax.text(*tail, label, color=WEAK_COLOR, fontsize=10, weight="bold", ha=side, ma=side, va="center", zorder=9)
    return tail[None]


def camera_view(obj: ObjectModel, quality: QualityResult, contacts: Sequence[Contact]) -> tuple[float, float]:
    """Camera (elevation, azimuth) [deg] that sees the weakest facet from the side and the most contacts.

    The elevation follows the facet's normal, 20 to 60 deg above (or, for a facet facing down, below) the horizon;
    the azimuth is the normal's turned by one of :data:`~egws.plotting.style.VIEW_OFFSETS`, the first that sees the
    most contacts. Without a weakest facet (Q = 0) the camera looks from (25, -60) deg.
    """
    if quality.weakest_facet is None or quality.q == 0.0:
        return 25.0, -60.0
    normal = np.asarray(obj.normals[quality.weakest_facet])
    elev = float(np.degrees(np.arcsin(np.clip(normal[2], -1.0, 1.0))))
    elev = math.copysign(min(max(abs(elev), 20.0), 60.0), elev if abs(elev) > 45.0 else 1.0)
    horizontal = normal[:2] if np.linalg.norm(normal[:2]) > 1e-6 else np.array([1.0, -1.0])
    base = float(np.degrees(np.arctan2(horizontal[1], horizontal[0])))
    seen = [sum(faces(c.normal, direction(elev, base + offset)) for c in contacts) for offset in VIEW_OFFSETS]
    return elev, base + VIEW_OFFSETS[int(np.argmax(seen))]
