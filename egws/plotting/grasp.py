"""Pictures of a grasp: the object heat-mapped by its facet forces, the hand, the contact cones, the weakest push."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..arrays import FloatArray
from ..contacts import Contact
from ..exceptions import InvalidInput
from ..mesh import MeshLike, load_object
from ..quality import QualityResult
from .canvas import check_output, figure, save
from .decimate import drawn_triangles
from .drawing import (
    GraspPicture,
    camera_view,
    draw_contacts,
    draw_weakest,
    facet_colors,
    open_grasp_line,
    short,
    summary,
    weak_facets,
)
from .geometry import direction, pad, polygon_normal
from .hand import hand_polygons
from .style import ARROW_LENGTH, CMAP, DEFAULT_DPI, FIGSIZE, HAND_COLOR, HAND_MARGIN, OPEN_COLOR, WEAK_COLOR

if TYPE_CHECKING:
    from ..analyzer import GraspQuality
    from ..explain.binding import Binding
    from ..hand import Hand


def render_grasp(
    hand: Hand,
    obj: MeshLike,
    result: GraspQuality,
    path: str | Path,
    *,
    friction: float | None = None,
    name: str | None = None,
    title: str | None = None,
    view: tuple[float, float] | None = None,
    dpi: int = DEFAULT_DPI,
    binding: Binding | None = None,
) -> Path:
    """Draw a closed grasp: the heat-mapped object, the hand at the grasp, the contact cones and the weakest push.

    A grasp that is not force closure (Q = 0) has no weakest facet: nothing is red, and a line under the title
    says ``not force closure: <reason>``.

    Parameters
    ----------
    hand
        The hand that closed (its collision boxes, cylinders, spheres and capsules are drawn; other shapes are
        left out).
    obj
        The object the grasp was evaluated on (path, trimesh or :class:`~egws.mesh.ObjectModel`).
    result
        :meth:`egws.analyzer.GraspAnalyzer.evaluate`'s result.
    path
        Output file; the format follows the suffix (``.png``, ``.svg``, ``.pdf``...).
    friction
        Coulomb coefficient of the contacts (the analyzer's ``friction``), to draw their friction cones; without
        it each contact gets its normal force only.
    name
        Grasp name in the text box; default the grasp's preshape.
    title, view, dpi
        As in :func:`render_quality`.
    binding
        What binds at the weakest facet (:func:`egws.explain.binding.weakest_binding`): the sliding contacts are
        labelled ``sliding`` and the joints at a torque limit listed in the text box.

    Returns
    -------
    Path
        The picture's path.

    Raises
    ------
    InvalidInput
        ``result`` is not a :class:`~egws.analyzer.GraspQuality`, it does not fit the mesh, or ``path`` cannot be
        written.
    """
    from ..analyzer import GraspQuality

    if not isinstance(result, GraspQuality):
        raise InvalidInput(
            "result must be a GraspQuality from GraspAnalyzer.evaluate, got "
            f"{type(result).__name__} (use render_quality for a QualityResult and contacts)"
        )
    sliding = set() if binding is None else set(binding.sliding_contacts)
    labels = tuple(
        (c.finger or short(str(c.link))) + (" sliding" * (k in sliding)) for k, c in enumerate(result.contacts)
    )
    contacts = result.contacts if friction is None else tuple(replace(c, friction=friction) for c in result.contacts)
    grasp = result.grasp
    label = name or grasp.preshape
    info = [f"hand    {hand.name}", f"grasp   {label}"]
    if binding is not None and binding.binding_joints:
        info.append("binding " + ", ".join(f"{joint} ({side})" for joint, side in binding.binding_joints))
    picture = GraspPicture(
        load_object(obj),
        result.quality,
        contacts,
        labels,
        cones=friction is not None,
        hand=tuple(hand_polygons(hand, grasp.q, grasp.base_pose)),
        name=label,
        info=tuple(info),
        reason=result.reason if result.q == 0.0 else None,
    )
    return _render(picture, path, title, view, dpi)


def render_quality(
    obj: MeshLike,
    quality: QualityResult,
    contacts: Sequence[Contact],
    path: str | Path,
    *,
    name: str | None = None,
    title: str | None = None,
    view: tuple[float, float] | None = None,
    dpi: int = DEFAULT_DPI,
) -> Path:
    r"""Draw a quality result without a hand: the heat-mapped object, the contacts' cones and the weakest push.

    Facet :math:`f` is coloured by :math:`s_f` [N] (``inf`` shown as the largest finite value, ``nan`` grey); the
    weakest facet is red, with an arrow along the push :math:`-n_{f^\star}` (the first three components of
    ``quality.direction``) ending on it. Each contact's linearised friction cone is drawn outside the object with
    its apex at the contact, so that its edges point into the object like the finger's forces; its length is
    proportional to ``max_force``. When Q = 0 (not force closure) no facet is red and no push is drawn, and a line
    under the title gives the reason.

    Parameters
    ----------
    obj
        The object (path, trimesh or :class:`~egws.mesh.ObjectModel`).
    quality
        :func:`~egws.quality.grasp_quality`'s result on that object.
    contacts
        The contacts it was computed from.
    path
        Output file; the format follows the suffix (``.png``, ``.svg``, ``.pdf``...).
    name
        Grasp name in the text box.
    title
        Figure title; default the mesh file's stem and the grasp name.
    view
        ``(elevation, azimuth)`` [deg] of the camera; default one that faces the weakest facet from above.
    dpi
        Resolution [dots per inch].

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InvalidInput
        ``quality`` does not fit the mesh, a contact is not a :class:`~egws.contacts.Contact`, or ``path``
        cannot be written.
    """
    if not isinstance(quality, QualityResult):
        raise InvalidInput(f"quality must be a QualityResult, got {type(quality).__name__}")
    items = list(contacts)
    for k, c in enumerate(items):
        if not isinstance(c, Contact):
            raise InvalidInput(f"contact {k} must be an egws.Contact, got {type(c).__name__}")
    labels = tuple(short(c.link) if c.link else f"c{k}" for k, c in enumerate(items))
    info = (f"grasp   {name}",) if name else ()
    picture = GraspPicture(
        load_object(obj), quality, tuple(items), labels, cones=True, name=name or "", info=info, reason=quality.reason
    )
    return _render(picture, path, title, view, dpi)


def _render(
    picture: GraspPicture, path: str | Path, title: str | None, view: tuple[float, float] | None, dpi: int
) -> Path:
    """Draw ``picture`` to ``path``: the shaded surfaces, the contacts and the weakest push, the frame, the text."""
    out = check_output(path, dpi)
    obj, quality = picture.obj, picture.quality
    forces = np.asarray(quality.facet_forces, dtype=float)
    if forces.shape != (obj.facet_count,):
        raise InvalidInput(
            f"quality.facet_forces must have one value per facet, shape ({obj.facet_count},), got {forces.shape}"
        )
    elev, azim = camera_view(obj, quality, picture.contacts) if view is None else (float(view[0]), float(view[1]))
    camera = direction(elev, azim)
    weak = weak_facets(quality, forces)

    fig = figure(FIGSIZE)
    ax: Axes3D = fig.add_subplot(projection="3d", computed_zorder=False)
    fig.subplots_adjust(left=0.0, right=0.9, bottom=0.0, top=0.93)
    norm = _draw_surfaces(ax, picture, forces, weak, camera)
    size = float(np.ptp(obj.vertices, axis=0).max())
    extent = [np.asarray(obj.vertices)]
    extent.extend(draw_contacts(ax, picture, ARROW_LENGTH * size, camera))
    if weak and quality.weakest_facet is not None:
        extent.append(draw_weakest(ax, obj, quality, quality.weakest_facet, ARROW_LENGTH * size, camera))
    _frame(ax, picture, np.vstack(extent), size)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    _annotate(fig, ax, picture, norm, weak, title)
    return save(fig, out, dpi)


def _draw_surfaces(
    ax: Axes3D, picture: GraspPicture, forces: FloatArray, weak: Sequence[int], camera: FloatArray
) -> Normalize | None:
    """The object's facets coloured by ``forces`` (F,) [N], the weakest red, and the hand, lit from the camera.

    Returns the colour scale (None when no facet has a force).
    """
    light = camera + np.array([0.0, 0.0, 0.6])
    light /= np.linalg.norm(light)
    drawn = drawn_triangles(picture.obj, forces)  # every facet, or a decimated mesh for a large one
    colors, norm = facet_colors(drawn.forces, forces)
    weak_groups = drawn.group[list(weak)]
    colors[weak_groups[weak_groups >= 0]] = WEAK_COLOR
    colors[:, :3] *= (0.55 + 0.45 * np.clip(drawn.normals @ light, 0.0, 1.0))[:, None]
    hand = picture.hand
    hand_colors = np.tile(HAND_COLOR, (len(hand), 1))
    if hand:
        shade = np.abs(np.array([polygon_normal(p) for p in hand]) @ light)
        hand_colors[:, :3] *= (0.6 + 0.4 * shade)[:, None]
    edges = np.vstack([colors, np.tile((0.25, 0.25, 0.3, 0.35), (len(hand), 1))])  # own colour: no seams
    widths = np.concatenate([np.full(len(drawn.triangles), 0.3), np.full(len(hand), 0.5)])
    surfaces = Poly3DCollection(
        pad([*drawn.triangles, *hand]), facecolors=np.vstack([colors, hand_colors]), edgecolors=edges, linewidths=widths
    )
    surfaces.set_zorder(1)
    ax.add_collection3d(surfaces, autolim=False)  # the limits are set by _frame
    return norm


def _frame(ax: Axes3D, picture: GraspPicture, points: FloatArray, size: float) -> None:
    """Axis limits around ``points`` (n, 3) [m] and the hand near them, equal scales, orthographic projection.

    Hand parts farther than :data:`~egws.plotting.style.HAND_MARGIN` object sizes (the palm's back, the wrist)
    leave the frame; a hand that touches nothing is shown whole.
    """
    low, high = points.min(axis=0), points.max(axis=0)
    if picture.hand:
        margin = HAND_MARGIN * size if picture.contacts else np.inf
        near = np.clip(np.vstack(picture.hand), low - margin, high + margin)
        low, high = np.minimum(low, near.min(axis=0)), np.maximum(high, near.max(axis=0))
    border = 0.04 * float((high - low).max())
    ax.set(
        xlim=(low[0] - border, high[0] + border),
        ylim=(low[1] - border, high[1] + border),
        zlim=(low[2] - border, high[2] + border),
    )
    ax.set_box_aspect(tuple(high - low + 2 * border), zoom=1.0)
    ax.set_proj_type("ortho")


def _annotate(
    fig: Figure, ax: Axes3D, picture: GraspPicture, norm: Normalize | None, weak: Sequence[int], title: str | None
) -> None:
    """The colour bar (with Q marked), the title, the line under it for Q = 0, and the text box."""
    quality = picture.quality
    if norm is not None:
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=CMAP), ax=ax, shrink=0.6, pad=0.0, fraction=0.04)
        bar.set_label(r"resistible push $s_f$ [N]")
        if quality.q > 0.0:
            bar.ax.axhline(quality.q, color=WEAK_COLOR, linewidth=2.0)
    source = picture.obj.source
    stem = source.stem if source is not None else "object"
    name = picture.name
    fig.suptitle(title if title is not None else f"{stem}: {name}" if name else stem, fontsize=13)
    subtitle = open_grasp_line(quality, picture.reason)
    if subtitle is not None:
        fig.text(0.5, 0.935, "\n".join(textwrap.wrap(subtitle, 90)), ha="center", va="top", color=OPEN_COLOR)
    fig.text(
        0.02,
        0.92 if subtitle is None else 0.88,
        summary(picture, weak),
        fontsize=9,
        va="top",
        family="monospace",
        bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "0.6", "alpha": 0.9},
    )
