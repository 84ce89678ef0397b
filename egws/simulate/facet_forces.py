r"""Exact cone forces of a large mesh's facets, solved only where a load selection reads them.

Above :data:`~egws.backends.conic.MAX_EXACT_FACETS` facets the physics check cannot solve every facet's exact
cone force :math:`s_f` (about 0.1 ms each). :func:`selection_forces` fills, for each exact-cone force model, the
forces :func:`~egws.simulate.loads.select_facets` reads, so that it picks the facets the full solve would:

- ``"weakest"``: each model's weakest facet and its ties (:mod:`egws.backends.screening`, exact over every facet);
- ``"faces"``: on each side of the object, the coupled model's weakest facet among the facets of that side (the
  same screening over that side's rays);
- a count :math:`K`: the farthest-point picks of :func:`~egws.simulate.loads.select_facets` over every facet's
  unit wrench, each pick solved as it is made (a facet whose force is not finite and positive is passed over, as
  the full selection never considers it).

Every value filled is an exact solve; the others stay ``nan``. Each filled set holds the true minimum of the set
the selection takes a minimum over, and the true farthest point of each spread step, so the selection equals the
full one (up to the solver's accuracy on ties). The facets chosen are then solved under every model, for the loads'
predictions. A grasp that is not force closure solves no ray (its facet forces are ``nan``) and gets no facet load.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..arrays import SIGNED_AXES, FloatArray
from ..backends.conic import CONIC
from ..contacts import Contact
from ..limits import ForceLimits
from ..mesh import ObjectModel
from ..shooting import QualityProblem, build_quality_problem
from .loads import PRIMARY, SIDE_ANGLE, check_selection, select_facets

__all__ = ["RayForces", "selection_forces", "spread_picks", "unit_wrenches"]


class RayForces:
    r"""One exact-cone force model's facet forces :math:`s_f` [N], solved on demand; :attr:`values` shape (F,).

    Parameters
    ----------
    obj
        The object.
    contacts
        The grasp's contacts under this model.
    gws
        The aggregation (``"l1"``, ``"linf"``) where ``limits`` is None.
    limits
        The shared force limits of the coupled model, or None.
    """

    def __init__(self, obj: ObjectModel, contacts: Sequence[Contact], gws: str, limits: ForceLimits | None) -> None:
        self.problem: QualityProblem = build_quality_problem(
            obj, list(contacts), gws=gws, method="conic", limits=limits
        )
        self.values = np.full(obj.facet_count, np.nan)
        self._solved = np.zeros(obj.facet_count, dtype=bool)

    @property
    def rows(self) -> np.ndarray:
        """The facets rays are shot from (the valid facets), shape (R,)."""
        return np.asarray(self.problem.rows)

    def solve(self, facets: np.ndarray) -> FloatArray:
        """Exact :math:`s_f` [N] of ``facets`` (n,), solved once each; returns their values (n,)."""
        facets = np.asarray(facets, dtype=int).reshape(-1)
        todo = np.unique(facets[~self._solved[facets]])
        if todo.size:
            p = self.problem
            outcome = CONIC.shoot(CONIC.build(p.space, p.wrenches[todo], p.limits, all_facets=True))
            self.values[todo], self._solved[todo] = outcome.scales, True
        return np.asarray(self.values[facets], dtype=float)

    def screen(self, facets: np.ndarray) -> None:
        """Solve the facets of ``facets`` (n,) that can be their weakest (screened, exact); the others stay unsolved.

        Not force closure: nothing is solved.
        """
        facets = np.asarray(facets, dtype=int).reshape(-1)
        if facets.size == 0:
            return
        p = self.problem
        outcome = CONIC.shoot(CONIC.build(p.space, p.wrenches[facets], p.limits, all_facets=False))
        done = ~np.isnan(outcome.scales)
        self.values[facets[done]], self._solved[facets[done]] = outcome.scales[done], True


def unit_wrenches(obj: ObjectModel, facets: np.ndarray, length: float) -> FloatArray:
    r"""Unit wrenches of pushes on ``facets`` (n,), :math:`[-n_f; (c_f - c) \times (-n_f) / L]` normalised, (n, 6)."""
    push = -np.asarray(obj.normals)[facets]
    torque = np.cross(np.asarray(obj.centroids)[facets] - np.asarray(obj.center_of_mass), push) / length
    w = np.hstack([push, torque])
    return np.asarray(w / np.linalg.norm(w, axis=1, keepdims=True), dtype=float)


def spread_picks(obj: ObjectModel, forces: RayForces, first: int, count: int) -> list[int]:
    r"""Farthest-point picks of the unit wrenches of every facet with a finite positive force, from ``first``.

    Each candidate is solved when it becomes the farthest; one whose force is not finite and positive is passed
    over. The picks (at most ``count``) are those of :func:`~egws.simulate.loads.select_facets` on every facet's
    force.
    """
    rows = forces.rows
    scaled = unit_wrenches(obj, rows, obj.default_torque_length())
    start = int(np.flatnonzero(rows == first)[0])
    picks = [start]
    distance = np.linalg.norm(scaled - scaled[start], axis=1)
    distance[start] = -np.inf
    while len(picks) < count and np.isfinite(distance).any():
        index = int(np.argmax(distance))
        value = float(forces.solve(rows[[index]])[0])
        if not (np.isfinite(value) and value > 0.0):
            distance[index] = -np.inf
            continue
        picks.append(index)
        distance = np.minimum(distance, np.linalg.norm(scaled - scaled[index], axis=1))
        distance[picks] = -np.inf
    return [int(r) for r in rows[picks]]


def selection_forces(
    obj: ObjectModel, models: Mapping[str, RayForces], known: Mapping[str, FloatArray], loads: str | int
) -> dict[str, FloatArray]:
    """Force model -> facet forces [N] (F,) holding every value ``select_facets(obj, ..., loads)`` reads.

    ``models`` are the exact-cone models solved on demand (the coupled one, :data:`~egws.simulate.loads.PRIMARY`,
    among them); ``known`` the models whose forces are already computed (the hull backend's). See the module
    docstring.
    """
    loads = check_selection(loads)
    parts = loads.split("+") if isinstance(loads, str) and "+" in loads else [loads]
    primary = models[PRIMARY]
    primary.screen(primary.rows)
    for part in parts:
        _fill(obj, models, check_selection(part))
    values = {name: forces.values for name, forces in models.items()} | dict(known)
    chosen = np.array([facet for facet, _ in select_facets(obj, values, loads)], dtype=int)
    for forces in models.values():
        forces.solve(chosen)
    out = {name: forces.values.copy() for name, forces in models.items()}
    return out | {name: np.asarray(values) for name, values in known.items()}


def _fill(obj: ObjectModel, models: Mapping[str, RayForces], part: str | int) -> None:
    """Solve what one selection ``part`` (``"weakest"``, ``"faces"``, ``"none"`` or a count) reads."""
    primary = models[PRIMARY]
    if part == "weakest":
        for forces in models.values():
            forces.screen(forces.rows)
    elif part == "faces":
        normals = np.asarray(obj.normals)[primary.rows]
        for axis in SIGNED_AXES.values():
            primary.screen(primary.rows[normals @ np.asarray(axis, dtype=float) >= np.cos(SIDE_ANGLE)])
    elif isinstance(part, int):
        finite = np.flatnonzero(np.isfinite(primary.values) & (primary.values > 0.0))
        if finite.size:
            spread_picks(obj, primary, int(finite[np.argmin(primary.values[finite])]), part)
