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
from .mesh import ObjectModel
from .polytope import DegenerateHull, convex_hull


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
    """Build the task wrench space of ``obj`` about ``reference`` [m], shape (3,)."""
    push = -np.asarray(obj.normals)
    torque = np.cross(np.asarray(obj.centroids) - reference, push)
    wrenches = np.hstack([push, torque])
    wrenches[~obj.valid] = 0.0
    return TaskWrenchSpace(frozen(wrenches), obj.valid, frozen(reference))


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
