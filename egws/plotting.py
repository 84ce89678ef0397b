"""Headless pictures (matplotlib Agg): an object heat-mapped by its facet forces with the hand and contacts, Q bars."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from .analyzer import GraspQuality
from .arrays import FloatArray
from .contacts import Contact
from .exceptions import InvalidInput
from .hand import Hand
from .mesh import MeshLike, ObjectModel, load_object
from .quality import QualityResult

#: Figure size [in] and resolution [dots per inch] of the grasp pictures.
FIGSIZE = (8.0, 6.0)
DEFAULT_DPI = 110
#: Colour map of the facet forces: reversed viridis, so weak facets are yellow and strong ones purple.
CMAP = "viridis_r"
#: Colours of facets without a force (zero-area or not evaluated), of the weakest facet and of the hand.
NAN_COLOR = (0.72, 0.72, 0.72, 1.0)
WEAK_COLOR = (0.9, 0.0, 0.0, 1.0)
HAND_COLOR = (0.55, 0.57, 0.62, 0.22)
CONTACT_COLOR = (0.85, 0.15, 0.75)
#: Facet forces spanning more than this ratio get a logarithmic colour scale (and the bar chart a log axis).
LOG_SPAN = 100.0
#: Length [object sizes] of the weakest push arrow and of the largest contact cone.
ARROW_LENGTH = 0.45
#: How far [object sizes] beyond the object (and its contact cones) the frame extends to show the hand.
HAND_MARGIN = 0.3
#: Azimuths [deg] between the default camera and the weakest facet's normal, in order of preference: the push
#: arrow is seen from the side.
VIEW_OFFSETS = (50.0, -50.0, 35.0, -35.0, 65.0, -65.0)
#: Segments of the circles of drawn cylinders, capsules, cones and spheres.
SEGMENTS = 18


@dataclass(frozen=True)
class _Marker:
    """A contact as drawn: point [m], inward normal, force bound [N], friction (None: unknown) and label."""

    position: FloatArray
    normal: FloatArray
    max_force: float
    friction: float | None
    label: str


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
) -> Path:
    """Draw a closed grasp: the heat-mapped object, the hand at the grasp, the contact cones and the weakest push.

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
    if not isinstance(result, GraspQuality):
        raise InvalidInput(
            "result must be a GraspQuality from GraspAnalyzer.evaluate, got "
            f"{type(result).__name__} (use render_quality for a QualityResult and contacts)"
        )
    markers = [
        _Marker(c.position, c.normal, c.max_force, friction, c.finger or _short(c.link)) for c in result.contacts
    ]
    grasp = result.grasp
    polygons = hand_polygons(hand, grasp.q, grasp.base_pose)
    label = name or grasp.preshape
    reason = result.reason if result.q == 0.0 else None
    info = [f"hand    {hand.name}", f"grasp   {label}"]
    return _render(load_object(obj), result.quality, markers, polygons, label, info, reason, path, title, view, dpi)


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
    proportional to ``max_force``.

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
    markers = [
        _Marker(c.position, c.normal, c.max_force, c.friction, _short(c.link) if c.link else f"c{k}")
        for k, c in enumerate(items)
    ]
    info = [f"grasp   {name}"] if name else []
    return _render(load_object(obj), quality, markers, [], name or "", info, quality.reason, path, title, view, dpi)


def hand_polygons(hand: Hand, q: FloatArray | Sequence[float], base_pose: FloatArray) -> list[FloatArray]:
    r"""Surface polygons of the hand's collision geometry at ``q``, in the object frame.

    Geometry :math:`g` is placed at :math:`T_{OB}\, {}^{B}T_g(q)`, with :math:`T_{OB}` the hand root's pose in the
    object frame (:attr:`egws.closing.Grasp.base_pose`). The hand's own ``data`` and ``geometry_data`` are left
    untouched.

    Parameters
    ----------
    hand
        The hand.
    q
        Configuration, shape (nq,) [rad].
    base_pose
        :math:`T_{OB}`, shape (4, 4).

    Returns
    -------
    list of ndarray
        One (k, 3) array of vertices [m] per polygon; shapes other than boxes, cylinders, spheres, capsules and
        cones give none.
    """
    config = np.asarray(q, dtype=float)
    T_OB = np.asarray(base_pose, dtype=float)
    if config.shape != (hand.nq,):
        raise InvalidInput(f"q must have shape ({hand.nq},), got {config.shape}")
    if T_OB.shape != (4, 4):
        raise InvalidInput(f"base_pose must have shape (4, 4), got {T_OB.shape}")
    data = hand.model.createData()
    gdata = pin.GeometryData(hand.geometry)
    pin.updateGeometryPlacements(hand.model, data, hand.geometry, gdata, config)
    out: list[FloatArray] = []
    for k, geometry in enumerate(hand.geometry.geometryObjects):
        T = T_OB @ gdata.oMg[k].homogeneous
        out.extend(poly @ T[:3, :3].T + T[:3, 3] for poly in _shape_polygons(geometry.geometry))
    return out


def plot_q_comparison(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    title: str = "Q: egws vs the paper",
    dpi: int = DEFAULT_DPI,
) -> Path:
    """Grouped bar chart of Q [N] per case, egws against the paper.

    The y axis is logarithmic when the positive values span more than :data:`LOG_SPAN` (two decades); every bar
    carries its value, and a case without a paper value shows "n/a".

    Parameters
    ----------
    rows
        One mapping per case with keys ``"label"`` (str), ``"q"`` (ours [N]) and ``"paper_q"`` ([N] or None).
    title
        Chart title.
    path, dpi
        As in :func:`render_quality`.

    Returns
    -------
    Path
        ``path``, written.

    Raises
    ------
    InvalidInput
        No rows, a row without a label or with a Q that is not a finite number >= 0, or ``path`` cannot be
        written.
    """
    out = _check_output(path, dpi)
    labels, ours, paper = _comparison_rows(rows)
    values = [v for v in (*ours, *paper) if v is not None and v > 0.0]
    log = needs_log_scale(values)
    fig = _figure((max(6.0, 1.3 * len(labels) + 2.0), 4.5))
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.38
    floor = min(values) / 3.0 if log else 0.0
    for offset, series, label, color in ((-0.5, ours, "egws", "tab:blue"), (0.5, paper, "paper", "tab:orange")):
        for xk, value in zip(x + offset * width, series, strict=True):
            if value is None:
                ax.text(xk, floor, "n/a", ha="center", va="bottom", color="0.4", fontsize=9)
                continue
            height = value if not log or value > 0.0 else floor
            ax.bar(xk, height - floor, width, bottom=floor, color=color, label=label)
            ax.text(xk, height, f"{value:.3g}", ha="center", va="bottom", fontsize=9)
            label = "_nolegend_"
    if log:
        ax.set_yscale("log")
        ax.set_ylim(floor, max(values) * 3.0)
    else:
        ax.set_ylim(0.0, 1.15 * max(values, default=1.0))
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_xticks(x, labels, rotation=20 if len(labels) > 4 else 0, ha="right" if len(labels) > 4 else "center")
    ax.set_ylabel("Q [N]" + (" (log scale)" if log else ""))
    ax.set_title(title)
    ax.legend(loc="upper left", frameon=False)
    ax.spines[["top", "right"]].set_visible(False)
    fig.tight_layout()
    return _save(fig, out, dpi)


def needs_log_scale(values: Iterable[float | None]) -> bool:
    r"""Whether positive values span more than :data:`LOG_SPAN` (two decades): :math:`\max v / \min v > 100`.

    ``None``, zero, negative and non-finite values are ignored.
    """
    positive = [float(v) for v in values if v is not None and math.isfinite(v) and v > 0.0]
    return bool(positive) and max(positive) / min(positive) > LOG_SPAN


# ------------------------------------------------------------------------------------------------ internals


def _short(link: str) -> str:
    """A link name without its ``_link`` suffix, for labels."""
    return link.removesuffix("_link")


def _figure(size: tuple[float, float]) -> Figure:
    """A figure with its own Agg canvas: no pyplot, no display, nothing shared between calls."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _check_output(path: str | Path, dpi: int) -> Path:
    """``path`` as a Path with a picture suffix matplotlib writes, after checking ``dpi`` > 0."""
    if isinstance(dpi, bool) or not isinstance(dpi, int | np.integer) or dpi <= 0:
        raise InvalidInput(f"dpi must be a positive integer, got {dpi!r}")
    out = Path(path)
    kinds = FigureCanvasAgg.get_supported_filetypes()
    if out.suffix.lstrip(".").lower() not in kinds:
        raise InvalidInput(
            f"{out}: the suffix must name a picture format ({', '.join(sorted(kinds))}), got {out.suffix!r}"
        )
    return out


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as exn:
        raise InvalidInput(f"cannot write the picture to {path}: {exn.strerror or exn}") from exn
    return path


def _comparison_rows(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[float], list[float | None]]:
    items = list(rows)
    if not items:
        raise InvalidInput("rows must hold at least one case, got none")
    labels: list[str] = []
    ours: list[float] = []
    paper: list[float | None] = []
    for k, row in enumerate(items):
        if not isinstance(row, Mapping) or "label" not in row or "q" not in row:
            raise InvalidInput(f"row {k} must be a mapping with keys label, q, paper_q, got {row!r}")
        labels.append(str(row["label"]))
        ours.append(_q_value(row["q"], f"row {k} ({row['label']}): q"))
        value = row.get("paper_q")
        paper.append(None if value is None else _q_value(value, f"row {k} ({row['label']}): paper_q"))
    return labels, ours, paper


def _q_value(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidInput(f"{what} must be a number [N], got {value!r}")
    if not math.isfinite(value) or value < 0.0:
        raise InvalidInput(f"{what} must be finite and >= 0 [N], got {value!r}")
    return float(value)


def _render(
    obj: ObjectModel,
    quality: QualityResult,
    markers: Sequence[_Marker],
    hand: Sequence[FloatArray],
    name: str,
    info: Sequence[str],
    reason: str | None,
    path: str | Path,
    title: str | None,
    view: tuple[float, float] | None,
    dpi: int,
) -> Path:
    out = _check_output(path, dpi)
    forces = np.asarray(quality.facet_forces, dtype=float)
    if forces.shape != (obj.facet_count,):
        raise InvalidInput(
            f"quality.facet_forces must have one value per facet, shape ({obj.facet_count},), got {forces.shape}"
        )
    elev, azim = _view(obj, quality, markers) if view is None else (float(view[0]), float(view[1]))
    camera = _direction(elev, azim)
    light = camera + np.array([0.0, 0.0, 0.6])
    light /= np.linalg.norm(light)

    colors, norm = _facet_colors(forces)
    weak = _weak_facets(quality, forces)
    colors[list(weak)] = WEAK_COLOR
    triangles = np.asarray(obj.vertices)[np.asarray(obj.faces)]
    colors[:, :3] *= (0.55 + 0.45 * np.clip(np.asarray(obj.normals) @ light, 0.0, 1.0))[:, None]
    hand_colors = np.tile(HAND_COLOR, (len(hand), 1))
    if hand:
        shade = np.abs(np.array([_polygon_normal(p) for p in hand]) @ light)
        hand_colors[:, :3] *= (0.6 + 0.4 * shade)[:, None]
    edges = np.vstack([colors, np.tile((0.25, 0.25, 0.3, 0.35), (len(hand), 1))])  # own colour: no seams
    widths = np.concatenate([np.full(len(triangles), 0.3), np.full(len(hand), 0.5)])

    fig = _figure(FIGSIZE)
    ax: Axes3D = fig.add_subplot(projection="3d", computed_zorder=False)
    fig.subplots_adjust(left=0.0, right=0.9, bottom=0.0, top=0.93)
    surfaces = Poly3DCollection(
        _pad([*triangles, *hand]), facecolors=np.vstack([colors, hand_colors]), edgecolors=edges, linewidths=widths
    )
    surfaces.set_zorder(1)
    ax.add_collection3d(surfaces, autolim=False)  # the limits are set below
    size = float(np.ptp(obj.vertices, axis=0).max())
    extent = [np.asarray(obj.vertices)]
    extent.extend(_draw_contacts(ax, markers, ARROW_LENGTH * size, camera))
    if weak and quality.weakest_facet is not None:
        extent.append(_draw_weakest(ax, obj, quality, quality.weakest_facet, ARROW_LENGTH * size, camera))

    points = np.vstack(extent)
    low, high = points.min(axis=0), points.max(axis=0)
    if hand:  # show the hand near the object; farther parts (the palm's back, the wrist) leave the frame
        margin = HAND_MARGIN * size if markers else np.inf  # a hand that touches nothing is shown whole
        near = np.clip(np.vstack(hand), low - margin, high + margin)
        low, high = np.minimum(low, near.min(axis=0)), np.maximum(high, near.max(axis=0))
    pad = 0.04 * float((high - low).max())
    ax.set(xlim=(low[0] - pad, high[0] + pad), ylim=(low[1] - pad, high[1] + pad), zlim=(low[2] - pad, high[2] + pad))
    ax.set_box_aspect(tuple(high - low + 2 * pad), zoom=1.0)
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()

    if norm is not None:
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=CMAP), ax=ax, shrink=0.6, pad=0.0, fraction=0.04)
        bar.set_label(r"resistible push $s_f$ [N]")
        if quality.q > 0.0:
            bar.ax.axhline(quality.q, color=WEAK_COLOR, linewidth=2.0)
    stem = obj.source.stem if obj.source is not None else "object"
    fig.suptitle(title if title is not None else f"{stem}: {name}" if name else stem, fontsize=13)
    fig.text(
        0.02,
        0.92,
        _summary(quality, weak, markers, info, reason),
        fontsize=9,
        va="top",
        family="monospace",
        bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "0.6", "alpha": 0.9},
    )
    return _save(fig, out, dpi)


def _facet_colors(forces: FloatArray) -> tuple[FloatArray, Normalize | None]:
    """RGBA per facet, shape (F, 4), and the colour scale (None when no facet has a force)."""
    colors = np.tile(NAN_COLOR, (len(forces), 1))
    known = ~np.isnan(forces)
    finite = forces[np.isfinite(forces)]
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


def _weak_facets(quality: QualityResult, forces: FloatArray) -> tuple[int, ...]:
    """Facets drawn as weakest: the weakest and its ties, none when every evaluated facet ties (all zero, say)."""
    if quality.weakest_facet is None:
        return ()
    ties = quality.weakest_facets or (quality.weakest_facet,)
    if len(ties) >= int(np.count_nonzero(~np.isnan(forces))) > 1:
        return ()
    return ties


def _summary(
    quality: QualityResult, weak: Sequence[int], markers: Sequence[_Marker], info: Sequence[str], reason: str | None
) -> str:
    lines = list(info)
    lines.append(f"Q       {quality.q:.4g} N")
    if weak:
        lines.append(f"weakest facet {quality.weakest_facet}" + (f" (+{len(weak) - 1} tied)" if len(weak) > 1 else ""))
    elif quality.weakest_facet is not None:
        value = quality.facet_forces[quality.weakest_facet]
        lines.append(f"every facet ties at s_f = {value:.3g} N")
    if reason or not quality.force_closure:
        lines.extend(textwrap.wrap(reason or quality.reason or "not force closure", 44))
    if markers:
        lines.append("f_max   " + ", ".join(f"{m.label} {m.max_force:.3g}" for m in markers) + " N")
    return "\n".join(lines)


def _draw_contacts(ax: Axes3D, markers: Sequence[_Marker], length: float, camera: FloatArray) -> list[FloatArray]:
    """Each contact's cone (apex on the contact, opening outward) and normal force; returns the drawn points.

    A contact on a surface facing the camera is drawn over the object; one facing away is drawn under it, so the
    object hides it (the hand is translucent).
    """
    if not markers:
        return []
    biggest = max(m.max_force for m in markers)
    drawn: list[FloatArray] = []
    for m in markers:
        z = 3.0 if _faces(m.normal, camera) else 0.0
        scale = length * max(m.max_force / biggest, 0.25)
        tail = m.position - scale * m.normal
        if m.friction is not None and m.friction > 0.0:
            contact = Contact(m.position, m.normal, m.friction, 1.0)
            rays = contact.pyramid_edges(SEGMENTS)
            rays /= np.linalg.norm(rays, axis=1, keepdims=True)
            base = m.position - scale * rays
            fans = [np.array([m.position, base[k], base[(k + 1) % len(base)]]) for k in range(len(base))]
            cone = Poly3DCollection(fans, facecolors=(*CONTACT_COLOR, 0.18), edgecolors="none")
            cone.set_zorder(z)
            ax.add_collection3d(cone, autolim=False)
            rim = Line3DCollection(
                [[base[k], base[(k + 1) % len(base)]] for k in range(len(base))], colors=[CONTACT_COLOR], linewidths=1
            )
            rim.set_zorder(z)
            ax.add_collection3d(rim, autolim=False)
            drawn.append(base)
        force = scale * m.normal
        ax.quiver(*tail, *force, color=CONTACT_COLOR, linewidth=1.8, arrow_length_ratio=0.25, zorder=z + 0.1)
        ax.scatter(*m.position, color="black", s=18, zorder=z + 0.2, depthshade=False)
        ax.text(*tail, f" {m.label}", color="black", fontsize=9, zorder=z + 0.3)
        drawn.append(tail[None])
    return drawn


def _draw_weakest(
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


def _view(obj: ObjectModel, quality: QualityResult, markers: Sequence[_Marker]) -> tuple[float, float]:
    """Camera (elevation, azimuth) [deg] that sees the weakest facet from the side and the most contacts.

    The elevation follows the facet's normal, 20 to 60 deg above (or, for a facet facing down, below) the horizon;
    the azimuth is the normal's turned by one of :data:`VIEW_OFFSETS`, the first that sees the most contacts.
    """
    if quality.weakest_facet is None:
        return 25.0, -60.0
    normal = np.asarray(obj.normals[quality.weakest_facet])
    elev = float(np.degrees(np.arcsin(np.clip(normal[2], -1.0, 1.0))))
    elev = math.copysign(min(max(abs(elev), 20.0), 60.0), elev if abs(elev) > 45.0 else 1.0)
    horizontal = normal[:2] if np.linalg.norm(normal[:2]) > 1e-6 else np.array([1.0, -1.0])
    base = float(np.degrees(np.arctan2(horizontal[1], horizontal[0])))
    seen = [sum(_faces(m.normal, _direction(elev, base + offset)) for m in markers) for offset in VIEW_OFFSETS]
    return elev, base + VIEW_OFFSETS[int(np.argmax(seen))]


def _faces(inward: FloatArray, camera: FloatArray) -> bool:
    """Whether a surface with this inward normal faces the camera (seen from outside)."""
    return float(np.dot(inward, camera)) < 0.0


def _direction(elev: float, azim: float) -> FloatArray:
    """Unit vector from the scene toward a camera at ``(elev, azim)`` [deg]."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _pad(polygons: Sequence[FloatArray]) -> np.ma.MaskedArray:
    """Polygons as one masked (N, K, 3) array: shorter ones padded with their last vertex, masked out.

    matplotlib 3.11 pads a ragged list with uninitialised memory and autoscales on it (overflow, NaN limits); the
    mask keeps the padding out of the depth sort.
    """
    size = max(len(p) for p in polygons)
    data = np.stack([np.vstack([p, np.repeat(p[-1:], size - len(p), axis=0)]) for p in polygons])
    mask = np.arange(size)[None, :, None] >= np.array([len(p) for p in polygons])[:, None, None]
    return np.ma.MaskedArray(data, mask=np.broadcast_to(mask, data.shape))


def _polygon_normal(polygon: FloatArray) -> FloatArray:
    """Unit normal of a planar polygon (Newell's method), shape (3,)."""
    n = np.cross(polygon, np.roll(polygon, -1, axis=0)).sum(axis=0)
    length = float(np.linalg.norm(n))
    return n / length if length > 0.0 else n


def _shape_polygons(shape: Any) -> list[FloatArray]:
    """Surface polygons of a coal shape in its own frame (cylinders, capsules and cones along z)."""
    if isinstance(shape, coal.Box):
        h = np.asarray(shape.halfSide, dtype=float)
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * h
        quads = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
        return [corners[list(q)] for q in quads]
    if isinstance(shape, coal.Sphere):
        return _sphere(shape.radius, np.zeros(3))
    if isinstance(shape, coal.Ellipsoid):
        return [p * np.asarray(shape.radii, dtype=float) for p in _sphere(1.0, np.zeros(3))]
    if isinstance(shape, coal.Capsule):
        r, h = shape.radius, shape.halfLength
        ends = _sphere(r, np.array([0.0, 0.0, h])) + _sphere(r, np.array([0.0, 0.0, -h]))
        return _revolution([r, r], [-h, h], caps=False) + ends
    if isinstance(shape, coal.Cylinder):
        return _revolution([shape.radius, shape.radius], [-shape.halfLength, shape.halfLength], caps=True)
    if isinstance(shape, coal.Cone):
        return _revolution([shape.radius, 0.0], [-shape.halfLength, shape.halfLength], caps=True)
    return []


def _revolution(radii: Sequence[float], heights: Sequence[float], *, caps: bool) -> list[FloatArray]:
    """Side quads of a surface of revolution about z between two circles, and their disc caps if ``caps``."""
    theta = 2.0 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    ring = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(SEGMENTS)])
    lower = ring * radii[0] + [0.0, 0.0, heights[0]]
    upper = ring * radii[1] + [0.0, 0.0, heights[1]]
    nxt = np.roll(np.arange(SEGMENTS), -1)
    out = [np.array([lower[k], lower[nxt[k]], upper[nxt[k]], upper[k]]) for k in range(SEGMENTS)]
    if caps:
        out += [circle for circle, r in ((lower, radii[0]), (upper, radii[1])) if r > 0.0]
    return out


def _sphere(radius: float, center: FloatArray) -> list[FloatArray]:
    """Quads of a latitude-longitude sphere."""
    theta = 2.0 * np.pi * np.arange(SEGMENTS + 1) / SEGMENTS
    phi = np.linspace(-np.pi / 2, np.pi / 2, SEGMENTS // 2 + 1)
    grid = radius * np.stack(
        [np.cos(phi)[:, None] * np.cos(theta), np.cos(phi)[:, None] * np.sin(theta), np.sin(phi)[:, None] + 0 * theta],
        axis=-1,
    )
    grid += center
    return [
        np.array([grid[i, j], grid[i, j + 1], grid[i + 1, j + 1], grid[i + 1, j]])
        for i in range(len(phi) - 1)
        for j in range(SEGMENTS)
    ]
