r"""What the viewer draws for one evaluated grasp, as plain arrays: built here, sent to the browser by the server.

For a grasp: the object's facets coloured by their resistible push :math:`s_f` [N] on one colour scale
(:class:`ColorScale`; ``nan`` grey, ``inf`` at the top of the scale, the weakest facet and its ties red), the
hand's link meshes at the grasp's configuration, each contact's friction cone (apex on the contact, opening
outward, length proportional to its force bound), the weakest facet's outline and the push :math:`-n_{f^\star}`
ending on it (none when Q = 0), and the numbers of the panel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from matplotlib.colors import LogNorm, Normalize

from ..analyzer import GraspAnalyzer, GraspQuality
from ..arrays import FloatArray
from ..exceptions import EgwsError, InvalidInput
from ..plotting import drawing
from ..plotting.style import ARROW_LENGTH, CMAP, CONTACT_COLOR, NAN_COLOR, WEAK_COLOR
from .geometry import LinkMesh, hand_meshes, visual_geometry

__all__ = ["CMAP", "ColorScale", "ConeView", "GraspView", "WeakestView", "build_view", "facet_colors"]

#: RGB [0, 1] of facets without a force, of the weakest facet and push, and of the contacts (as the pictures).
NAN_RGB = NAN_COLOR[:3]
WEAK_RGB = WEAK_COLOR[:3]
CONTACT_RGB = CONTACT_COLOR[:3]
#: Camera distance [object sizes], elevation [deg] and turn from the weakest facet's normal [deg].
CAMERA_DISTANCE = 2.6
CAMERA_ELEVATION = 30.0
CAMERA_TURN = -50.0
#: Edges of a drawn friction cone [-].
CONE_EDGES = 24


@dataclass(frozen=True)
class ColorScale:
    r"""The colour scale of :math:`s_f` [N]: linear on :math:`[low, high]`, or logarithmic when ``log``.

    The pictures' scale (:func:`egws.plotting.drawing.facet_colors`): set by the finite forces, logarithmic when
    they span more than two decades.

    Attributes
    ----------
    low, high
        Forces [N] at the bottom and top of the scale, :math:`low < high` (:math:`low > 0` when ``log``).
    log
        Logarithmic scale.
    """

    low: float
    high: float
    log: bool

    @classmethod
    def of(cls, norm: Normalize) -> ColorScale:
        """The scale of a matplotlib normalisation (``LogNorm``: logarithmic)."""
        low, high = norm.vmin, norm.vmax
        if low is None or high is None:
            raise InvalidInput("the colour normalisation has no limits")
        return cls(float(low), float(high), isinstance(norm, LogNorm))

    def position(self, values: FloatArray) -> FloatArray:
        """Where each value [N] lies on the scale, in [0, 1] (``inf`` at 1, ``nan`` stays ``nan``)."""
        v = np.clip(np.asarray(values, dtype=float), self.low, self.high)
        if self.log:
            return (np.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (v - self.low) / (self.high - self.low)

    def ticks(self, count: int = 5) -> tuple[float, ...]:
        """``count`` values [N] spread evenly along the scale, bottom first."""
        t = np.linspace(0.0, 1.0, count)
        if self.log:
            return tuple(float(x) for x in np.exp(math.log(self.low) + t * (math.log(self.high) - math.log(self.low))))
        return tuple(float(x) for x in self.low + t * (self.high - self.low))


@dataclass(frozen=True)
class ConeView:
    """A contact as drawn: its point, inward normal, cone mesh and label.

    Attributes
    ----------
    label
        Finger (or link) name and force bound.
    position
        Contact point [m], shape (3,).
    tail
        Start of the normal-force arrow ending on the contact [m], shape (3,).
    vertices, faces
        The cone's triangle fan (apex first) [m], shapes (E + 1, 3) and (E, 3).
    """

    label: str
    position: FloatArray
    tail: FloatArray
    vertices: FloatArray
    faces: np.ndarray


@dataclass(frozen=True)
class WeakestView:
    r"""The weakest facet's outline and the arrow of the weakest push ending on it.

    Attributes
    ----------
    facet
        Its index.
    outline
        The facet's edges [m], shape (3, 2, 3).
    tail, tip
        The push arrow from ``tail`` to ``tip`` (the weakest point) [m], shape (3,) each.
    force
        :math:`s_{f^\star}` = Q [N].
    """

    facet: int
    outline: FloatArray
    tail: FloatArray
    tip: FloatArray
    force: float


@dataclass(frozen=True)
class GraspView:
    """Everything the viewer draws for one evaluated grasp.

    Attributes
    ----------
    label
        The candidate's name in the selector.
    vertices, faces, colors
        The object with one vertex triple per facet (so that each facet has its own colour): shapes (3F, 3) [m],
        (F, 3) and (3F, 3) (RGB in [0, 1]).
    scale
        The colour scale (None when no facet has a force).
    hand
        The hand's link meshes in the object frame.
    hand_geometry
        ``"visual"`` (the URDF's visual meshes) or ``"collision"`` (its collision shapes).
    cones
        The contacts.
    weakest
        The weakest facet and push, or None (Q = 0, or every facet ties).
    numbers
        ``(name, value)`` rows of the panel, as text.
    size
        The object's largest extent [m].
    center
        The object's centre of mass [m], shape (3,).
    camera
        A camera position [m] that looks at ``center`` and sees the weakest facet from the side, shape (3,).
    """

    label: str
    vertices: FloatArray
    faces: np.ndarray
    colors: FloatArray
    scale: ColorScale | None
    hand: tuple[LinkMesh, ...]
    hand_geometry: str
    cones: tuple[ConeView, ...]
    weakest: WeakestView | None
    numbers: tuple[tuple[str, str], ...]
    size: float
    center: FloatArray
    camera: FloatArray


def facet_colors(forces: FloatArray, weak: Sequence[int] = ()) -> tuple[FloatArray, ColorScale | None]:
    """RGB in [0, 1] of each facet, shape (F, 3), and its scale: the pictures' colours, ``weak`` facets red.

    ``nan`` is grey, ``inf`` takes the top of the scale (which the finite forces set).
    """
    rgba, norm = drawing.facet_colors(np.asarray(forces, dtype=float))
    colors = np.array(rgba[:, :3], dtype=float)
    colors[list(weak)] = WEAK_RGB
    return colors, None if norm is None else ColorScale.of(norm)


def build_view(
    evaluation: GraspQuality,
    analyzer: GraspAnalyzer,
    label: str | None = None,
    geometry: tuple[pin.GeometryModel, str] | None = None,
) -> GraspView:
    """Build the view of an evaluated grasp (see the module docstring).

    Parameters
    ----------
    evaluation
        :meth:`egws.analyzer.GraspAnalyzer.evaluate`'s result.
    analyzer
        The analyzer that evaluated it (its hand, object, friction, force model and gravity).
    label
        The candidate's name; default its preshape and Q.
    geometry
        The hand's geometry model to draw and its kind, as :func:`~egws.viewer.geometry.visual_geometry` returns
        them (computed when None; pass it to build several views of one hand).

    Returns
    -------
    GraspView
        The arrays and the numbers.

    Raises
    ------
    InvalidInput
        ``evaluation`` is not a :class:`~egws.analyzer.GraspQuality` or does not fit the analyzer's object.
    """
    if not isinstance(evaluation, GraspQuality):
        raise InvalidInput(
            f"evaluation must be a GraspQuality from GraspAnalyzer.evaluate, got {type(evaluation).__name__}"
        )
    obj = analyzer.object
    quality = evaluation.quality
    forces = np.asarray(quality.facet_forces, dtype=float)
    if forces.shape != (obj.facet_count,):
        raise InvalidInput(
            f"the evaluation has {forces.shape[0]} facet forces but the analyzer's object has {obj.facet_count} facets"
        )
    weak = drawing.weak_facets(quality, forces)
    colors, scale = facet_colors(forces, weak)
    triangles = np.asarray(obj.vertices, dtype=float)[np.asarray(obj.faces)]
    size = float(np.ptp(np.asarray(obj.vertices), axis=0).max())
    model, kind = visual_geometry(analyzer.hand) if geometry is None else geometry
    hand = hand_meshes(analyzer.hand, model, evaluation.grasp.q, evaluation.grasp.base_pose)
    return GraspView(
        label=label or f"{evaluation.grasp.preshape}: Q = {evaluation.q:.4g} N",
        vertices=triangles.reshape(-1, 3),
        faces=np.arange(3 * len(triangles)).reshape(-1, 3),
        colors=np.repeat(colors, 3, axis=0),
        scale=scale,
        hand=tuple(hand),
        hand_geometry=kind,
        cones=_cones(evaluation, ARROW_LENGTH * size),
        weakest=_weakest(evaluation, obj.vertices, obj.faces, obj.normals, weak, ARROW_LENGTH * size),
        numbers=_numbers(evaluation, analyzer),
        size=size,
        center=np.asarray(obj.center_of_mass, dtype=float),
        camera=_camera(np.asarray(obj.center_of_mass, dtype=float), size, obj.normals, weak),
    )


def _camera(center: FloatArray, size: float, normals: FloatArray, weak: Sequence[int]) -> FloatArray:
    r"""A camera :data:`CAMERA_DISTANCE` sizes from the centre, :data:`CAMERA_ELEVATION` above the horizon.

    Its azimuth is the weakest facet's outward normal's turned by :data:`CAMERA_TURN`, so the push arrow is
    seen from the side (a fixed azimuth of -50 deg without a weakest facet).
    """
    azimuth = math.radians(-50.0)
    if weak:
        n = np.asarray(normals[weak[0]], dtype=float)
        if np.linalg.norm(n[:2]) > 1e-6:
            azimuth = math.atan2(n[1], n[0]) + math.radians(CAMERA_TURN)
    e = math.radians(CAMERA_ELEVATION)
    direction = np.array([math.cos(e) * math.cos(azimuth), math.cos(e) * math.sin(azimuth), math.sin(e)])
    return center + CAMERA_DISTANCE * max(size, 1e-3) * direction


def _cones(evaluation: GraspQuality, length: float) -> tuple[ConeView, ...]:
    """Each contact's friction cone outside the object, its apex on the contact; length ~ its force bound."""
    if not evaluation.contacts:
        return ()
    biggest = max(c.max_force for c in evaluation.contacts)
    out = []
    for c in evaluation.contacts:
        scale = length * max(c.max_force / biggest, 0.25)
        rays = c.edge_directions(CONE_EDGES)
        vertices = np.vstack([c.position, c.position - scale * rays])
        ring = np.arange(1, CONE_EDGES + 1)
        faces = np.column_stack([np.zeros(CONE_EDGES, dtype=int), ring, np.roll(ring, -1)])
        name = c.finger or str(c.link).removesuffix("_link")
        out.append(ConeView(f"{name} {c.max_force:.3g} N", c.position, c.position - scale * c.normal, vertices, faces))
    return tuple(out)


def _weakest(
    evaluation: GraspQuality,
    vertices: FloatArray,
    faces: np.ndarray,
    normals: FloatArray,
    weak: Sequence[int],
    length: float,
) -> WeakestView | None:
    r"""The weakest facet's outline and the push :math:`-n_{f^\star}` ending on it; None when nothing is weakest."""
    quality = evaluation.quality
    facet = quality.weakest_facet
    if not weak or facet is None:
        return None
    corners = np.asarray(vertices, dtype=float)[np.asarray(faces)[facet]]
    outline = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
    tip = np.asarray(quality.weakest_point if quality.weakest_point is not None else corners.mean(axis=0), dtype=float)
    push = np.zeros(3) if quality.direction is None else np.asarray(quality.direction[:3], dtype=float)
    if np.linalg.norm(push) < 1e-12:
        push = -np.asarray(normals[facet], dtype=float)
    push = push / np.linalg.norm(push)
    return WeakestView(int(facet), outline, tip - length * push, tip, float(quality.facet_forces[facet]))


def _numbers(evaluation: GraspQuality, analyzer: GraspAnalyzer) -> tuple[tuple[str, str], ...]:
    """The panel's rows: Q, force closure, force model, gravity margin, contacts."""
    quality = evaluation.quality
    # the aggregation bounds the contacts only without joint-torque limits (the paper's model)
    limits = f"torque limits of the {analyzer.torque_model}" if evaluation.limits is not None else analyzer.gws
    rows = [
        ("Q", f"{evaluation.q:.4g} N"),
        ("force closure", "yes" if evaluation.force_closure else f"no: {evaluation.reason or 'not force closure'}"),
        ("force model", f"{analyzer.force_model} ({limits}, {analyzer.method}, friction {analyzer.friction:g})"),
        ("hand", f"{analyzer.hand.name}, preshape {evaluation.grasp.preshape}"),
    ]
    if quality.weakest_facet is not None and evaluation.force_closure:
        rows.append(("weakest facet", f"{quality.weakest_facet} of {quality.facet_count}"))
    try:
        gravity = analyzer.gravity(evaluation)
    except EgwsError as exn:
        rows.append(("allowable mass", f"n/a ({exn})"))
    else:
        rows.append(("allowable mass", f"{gravity.allowable_mass:.4g} kg (gravity -z)"))
        rows.append(("worst-case mass", f"{gravity.worst_allowable_mass:.4g} kg"))
    bounds = ", ".join(f"{c.finger or c.link} {c.max_force:.3g}" for c in evaluation.contacts)
    rows.append(("contact bounds", f"{bounds} N" if bounds else "none"))
    return tuple(rows)
