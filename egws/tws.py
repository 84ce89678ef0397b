r"""Task wrench space: the unit force pushing into every facet of the object mesh (the paper's OWS as TWS).

For a facet :math:`f` with outward unit normal :math:`n_f` and centroid :math:`c_f` [m], a unit force pushing into
the surface exerts about the reference point :math:`r` the wrench

.. math::

    w_f = \begin{bmatrix} -n_f \\ (c_f - r) \times (-n_f) \end{bmatrix} \quad [\text{N};\ \text{N*m}].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arrays import FloatArray, frozen
from .gws import torque_scaling
from .mesh import ObjectModel
from .polytope import DegenerateHull, convex_hull

#: Pruning is skipped when the centred, torque-scaled task wrenches have a relative singular value below this
#: (dimensionless): such a nearly flat set (a sphere about its centre: 0.0035 at 5120 facets) makes every facet a hull
#: vertex and Qhull's 6-D hull slow (26 s at 5120 facets). The shipped objects are above 0.04.
PRUNE_FLATNESS = 0.02

#: Pruning is skipped when this fraction of sampled support directions hit distinct facets (most would be kept).
PRUNE_DISTINCT = 0.9

#: Number of seeded random directions sampled for that estimate.
PRUNE_SAMPLES = 128

#: Pruning is skipped above this many facets: the 6-D hull would take too long to pay off.
PRUNE_MAX_FACETS = 20_000


@dataclass(frozen=True)
class TaskWrenchSpace:
    """Unit facet wrenches of an object about a reference point.

    Attributes
    ----------
    wrenches
        :math:`w_f` per facet [N; N*m], shape (F, 6); zero rows for zero-area facets.
    valid
        Facets that carry a wrench, shape (F,).
    reference
        Reference point :math:`r` [m], shape (3,).
    """

    wrenches: FloatArray
    valid: np.ndarray
    reference: FloatArray

    @property
    def facet_count(self) -> int:
        """Number of facets, zero-area ones included."""
        return int(self.wrenches.shape[0])

    def direction(self, facet: int) -> FloatArray:
        r"""Unit wrench direction :math:`w_f / \|w_f\|` of one facet (the paper's X Y Z Rx Ry Rz), shape (6,)."""
        w = self.wrenches[facet]
        norm = float(np.linalg.norm(w))
        return w / norm if norm > 0.0 else np.zeros(6)


def task_wrench_space(obj: ObjectModel, reference: FloatArray) -> TaskWrenchSpace:
    """The task wrench space of ``obj`` about ``reference`` [m], shape (3,) (cached on the object)."""
    ref = np.asarray(reference, dtype=float)
    return obj.memo(("tws", ref.tobytes()), lambda: _task_wrench_space(obj, ref))


def scaled_wrenches(obj: ObjectModel, reference: FloatArray, length: float) -> FloatArray:
    r"""The task wrenches about ``reference`` [m] torque-scaled by ``length`` [m], :math:`D_L w_f`, shape (F, 6).

    Read-only and cached on the object, as the wrenches are (:func:`~egws.gws.torque_scaling`): a plan's every
    candidate shoots the same rays, and the copy of a 200k-facet object's costs milliseconds.
    """
    ref = np.asarray(reference, dtype=float)
    return obj.memo(
        ("scaled tws", ref.tobytes(), float(length)),
        lambda: frozen(task_wrench_space(obj, ref).wrenches * torque_scaling(length)),
    )


def _task_wrench_space(obj: ObjectModel, reference: FloatArray) -> TaskWrenchSpace:
    push = -np.asarray(obj.normals)
    torque = np.cross(np.asarray(obj.centroids) - reference, push)
    wrenches = np.hstack([push, torque])
    wrenches[~obj.valid] = 0.0
    return TaskWrenchSpace(frozen(wrenches), obj.valid, frozen(reference))


@dataclass(frozen=True)
class Pruning:
    """The facets ``prune=True`` evaluates, and why pruning was skipped or gave little.

    Attributes
    ----------
    rows
        Facet indices to evaluate, shape (n,), read-only.
    note
        A sentence for the result's notes, or ``None``.
    """

    rows: np.ndarray
    note: str | None


def prune_facets(obj: ObjectModel, reference: FloatArray) -> Pruning:
    """The TWS hull vertices of ``obj`` about ``reference`` (:func:`hull_facets`), guarded and cached on the object.

    The vertex set does not change under the torque scaling (a linear map), so it depends on the object and the
    reference point only and is computed once per pair. It is skipped (every valid facet kept, with a note) when the
    hull would keep most facets or be too costly: more than :data:`PRUNE_MAX_FACETS` facets, a nearly flat wrench
    set (:data:`PRUNE_FLATNESS`), or sampled support directions that nearly all hit distinct facets
    (:data:`PRUNE_DISTINCT`).
    """
    ref = np.asarray(reference, dtype=float)
    return obj.memo(("prune", ref.tobytes()), lambda: _prune(obj, ref))


def _prune(obj: ObjectModel, reference: FloatArray) -> Pruning:
    tws = task_wrench_space(obj, reference)
    candidates = np.flatnonzero(tws.valid)
    length = obj.default_torque_length(reference)
    W = tws.wrenches[candidates] * np.r_[np.ones(3), np.full(3, 1.0 / length)]
    n = len(candidates)
    skip = "prune skipped, every facet evaluated:"
    if n > PRUNE_MAX_FACETS:
        return Pruning(frozen(candidates, np.int64), f"{skip} {n} facets, more than the {PRUNE_MAX_FACETS} it pays for")
    sing = np.linalg.svd(W - W.mean(axis=0), compute_uv=False)
    flatness = float(sing[-1] / sing[0]) if sing[0] > 0.0 else 0.0
    if flatness < PRUNE_FLATNESS:
        return Pruning(
            frozen(candidates, np.int64),
            f"{skip} the task wrenches are nearly flat (relative thickness {flatness:.2g}), so nearly every facet is "
            "a hull vertex and the 6-D hull would be slow",
        )
    samples = min(PRUNE_SAMPLES, n)
    U = np.random.default_rng(0).normal(size=(6, samples))
    distinct = len(np.unique(np.argmax(W @ U, axis=0)))
    if distinct >= PRUNE_DISTINCT * samples and samples >= 16:
        return Pruning(
            frozen(candidates, np.int64),
            f"{skip} {distinct} of {samples} sampled directions are supported by distinct facets, so most facets "
            "are hull vertices",
        )
    rows = candidates[hull_facets(W, np.ones(n, dtype=bool))]
    note = None if 2 * len(rows) <= n else f"prune kept {len(rows)} of {n} facets"
    return Pruning(frozen(rows, np.int64), note)


def hull_facets(wrenches: FloatArray, valid: np.ndarray) -> np.ndarray:
    r"""Indices of the facets whose wrench is a vertex of the TWS hull (the paper's steps 2 and 3).

    The scale :math:`s(w) = 1 / \gamma_{\mathrm{GWS}}(-w)` is the reciprocal of a convex function of :math:`w`, so
    its minimum over the facets is attained at a vertex of :math:`\mathrm{conv}\{w_f\}`: Q only needs these.
    Coincident wrenches all stay in the set. When the TWS is flat (a Qhull failure), every valid facet is kept.

    Parameters
    ----------
    wrenches
        Facet wrenches in the units used for the hull, shape (F, 6).
    valid
        Facets to consider, shape (F,).
    """
    candidates = np.flatnonzero(valid)
    try:
        hull, _ = convex_hull(wrenches[candidates])
    except DegenerateHull:
        return candidates
    _, same = np.unique(wrenches[candidates], axis=0, return_inverse=True)  # facets with equal wrenches
    keep = np.isin(same, same[hull.vertices])
    return candidates[keep]
