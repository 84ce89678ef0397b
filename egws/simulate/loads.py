r"""The loads of a physics check: pushes on facets and gravity, which ones, and what each force model predicts.

A push on facet :math:`f` is the force :math:`s\,(-n_f)` at its centroid :math:`c_f`, the unit wrench
:math:`w_f = [-n_f;\ (c_f - c) \times (-n_f)]` about the centre of mass :math:`c` (egws's task wrench); gravity is
:math:`s\,\hat g` at :math:`c`, :math:`w = [\hat g; 0]`, with :math:`s = m g` [N]. Each force model predicts the
largest :math:`s` its grasp wrench space holds: its facet force :math:`s_f`, or :math:`g\, m_{\max}(\hat g)` for
gravity.

Which facets (:func:`select_facets`): ``"weakest"`` the weakest facet of each force model; ``"faces"`` on each side
of the object (outward normal within 30 degrees of :math:`\pm x, \pm y, \pm z`) its weakest facet; an integer K the
coupled weakest facet and K - 1 more spread out by farthest-point sampling of the unit wrenches.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import SIGNED_AXES, FloatArray, frozen
from ..exceptions import InvalidInput
from ..mesh import ObjectModel

#: Force models whose prediction each load reports: name -> what it is.
FORCE_MODELS: dict[str, str] = {
    "coupled": "coupled: contacts of a finger share its joint torques (exact cones)",
    "paper_l1": "paper: one bound per contact (eq. 4), l1 aggregation, pyramid hull",
    "paper_linf": "paper: one bound per contact (eq. 4), linf aggregation, exact cones",
}

#: The model the bracket starts from, and whose weakest facets the faces and K selections use.
PRIMARY = "coupled"

#: Facets within this angle of an axis belong to that side of the object [rad].
SIDE_ANGLE = np.radians(30.0)

_AXES = SIGNED_AXES


@dataclass(frozen=True)
class Load:
    """One load of the check.

    Attributes
    ----------
    label
        ``"facet 399 (weakest coupled)"``, ``"gravity -z"``...
    kind
        ``"facet"`` or ``"gravity"``.
    facet
        Facet index for a push, else ``None``.
    point
        Where the force acts, in the object frame [m], shape (3,).
    direction
        Unit force direction, shape (3,).
    wrench
        Unit wrench about the centre of mass [N; N*m], shape (6,).
    predicted
        Force model -> its predicted largest force [N] (``inf`` unbounded, ``nan`` not computed).
    """

    label: str
    kind: str
    facet: int | None
    point: FloatArray
    direction: FloatArray
    wrench: FloatArray
    predicted: Mapping[str, float]


def facet_load(obj: ObjectModel, facet: int, why: str, forces: Mapping[str, FloatArray]) -> Load:
    """The push on ``facet``, with each model's facet force from ``forces`` (model -> (F,) [N])."""
    push = -np.asarray(obj.normals[facet], dtype=float)
    point = np.asarray(obj.centroids[facet], dtype=float)
    wrench = np.r_[push, np.cross(point - obj.center_of_mass, push)]
    predicted = {name: float(values[facet]) for name, values in forces.items()}
    return Load(f"facet {facet} ({why})", "facet", int(facet), frozen(point), frozen(push), frozen(wrench), predicted)


def gravity_load(obj: ObjectModel, direction: FloatArray, predicted: Mapping[str, float], label: str) -> Load:
    r"""Gravity along ``direction`` (unit, object frame) at the centre of mass, with each model's :math:`g m_{\max}`."""
    g = np.asarray(direction, dtype=float)
    point = np.asarray(obj.center_of_mass, dtype=float)
    return Load(label, "gravity", None, frozen(point), frozen(g), frozen(np.r_[g, 0.0, 0.0, 0.0]), dict(predicted))


def check_selection(loads: str | int) -> str | int:
    """``"weakest"``, ``"faces"``, ``"none"``, a count K >= 1 (an integer or its digits), or several joined by ``+``."""
    if isinstance(loads, str) and "+" in loads:
        for part in loads.split("+"):
            check_selection(part)
        return loads
    if isinstance(loads, str) and loads.isdigit():
        loads = int(loads)
    if isinstance(loads, int) and not isinstance(loads, bool):
        if loads < 1:
            raise InvalidInput(f"loads must be 'weakest', 'faces', 'none' or a count K >= 1, got {loads}")
        return loads
    if loads not in ("weakest", "faces", "none"):
        raise InvalidInput(f"loads must be 'weakest', 'faces', 'none' or a count K >= 1, got {loads!r}")
    return loads


def _finite(values: FloatArray) -> np.ndarray:
    return np.flatnonzero(np.isfinite(values) & (values > 0.0))


def select_facets(obj: ObjectModel, forces: Mapping[str, FloatArray], loads: str | int) -> list[tuple[int, str]]:
    """The facets to push and why, as ``(facet, reason)`` pairs without repeats (see the module docstring)."""
    loads = check_selection(loads)
    if isinstance(loads, str) and "+" in loads:
        merged: dict[int, str] = {}
        for part in loads.split("+"):
            for facet, why in select_facets(obj, forces, part):
                merged.setdefault(facet, why)
        return list(merged.items())
    primary = np.asarray(forces[PRIMARY])
    usable = _finite(primary)
    if loads == "none" or usable.size == 0:
        return []
    if loads == "weakest":
        return _weakest_facets(forces)
    if loads == "faces":
        return _side_facets(obj, primary, usable)
    return _spread_facets(obj, primary, usable, int(loads))


def _weakest_facets(forces: Mapping[str, FloatArray]) -> list[tuple[int, str]]:
    """The weakest facet of each force model, named by the models that share it."""
    chosen: dict[int, str] = {}
    for name, values in forces.items():
        ok = _finite(np.asarray(values))
        if ok.size:
            facet = int(ok[np.argmin(np.asarray(values)[ok])])
            chosen[facet] = f"{chosen[facet]}, {name}" if facet in chosen else f"weakest {name}"
    return list(chosen.items())


def _side_facets(obj: ObjectModel, primary: FloatArray, usable: np.ndarray) -> list[tuple[int, str]]:
    """On each side of the object (outward normal within :data:`SIDE_ANGLE` of a signed axis), its weakest facet."""
    chosen: dict[int, str] = {}
    for side, axis in _AXES.items():
        on_side = usable[np.asarray(obj.normals)[usable] @ np.asarray(axis) >= np.cos(SIDE_ANGLE)]
        if on_side.size:
            chosen.setdefault(int(on_side[np.argmin(primary[on_side])]), f"weakest on {side}")
    return list(chosen.items())


def _spread_facets(obj: ObjectModel, primary: FloatArray, usable: np.ndarray, count: int) -> list[tuple[int, str]]:
    """The weakest facet and ``count - 1`` more by farthest-point sampling of the scaled unit wrenches."""
    length = obj.default_torque_length()
    scaled = np.array([_unit_wrench(obj, f, length) for f in usable])
    picks = [int(np.argmin(primary[usable]))]
    distance = np.linalg.norm(scaled - scaled[picks[0]], axis=1)
    while len(picks) < min(count, usable.size):
        picks.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(scaled - scaled[picks[-1]], axis=1))
    chosen: dict[int, str] = {}
    for rank, index in enumerate(picks):
        chosen.setdefault(int(usable[index]), "weakest coupled" if rank == 0 else f"spread {rank}")
    return list(chosen.items())


def _unit_wrench(obj: ObjectModel, facet: int, length: float) -> FloatArray:
    push = -np.asarray(obj.normals[facet])
    torque = np.cross(np.asarray(obj.centroids[facet]) - obj.center_of_mass, push) / length
    w = np.r_[push, torque]
    return np.asarray(w / np.linalg.norm(w), dtype=float)


def ratios(predicted: Mapping[str, float], simulated: float) -> dict[str, float]:
    """Simulated / predicted force per model (``nan`` where either is not a positive finite number)."""
    out = {}
    for name, value in predicted.items():
        ok = np.isfinite(value) and value > 0.0 and np.isfinite(simulated)
        out[name] = float(simulated / value) if ok else float("nan")
    return out


def load_dict(load: Load) -> dict[str, Any]:
    """JSON-ready description of a load."""
    return {
        "label": load.label,
        "kind": load.kind,
        "facet": load.facet,
        "point": load.point.tolist(),
        "direction": load.direction.tolist(),
        "predicted": {k: (v if np.isfinite(v) else None) for k, v in load.predicted.items()},
    }
