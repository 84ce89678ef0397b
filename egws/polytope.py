r"""Convex polytopes that contain the origin: Qhull H-representation within the linear span, gauge, Minkowski sums.

Conventions (as in pypoman): a polytope is :math:`P = \{x : A x \le b\}` with unit rows :math:`A_k` and offsets
:math:`b_k \ge 0` (the origin belongs to every polytope built here). When the generating points do not span the
whole space, :math:`P` is described inside its linear span :math:`\mathrm{span}(U)` with an orthonormal basis
:math:`U`, and any direction leaving the span has scale zero. This is what makes flat or lower-dimensional wrench
sets (two contacts, all contacts on a line...) a documented result instead of a Qhull error (QH6154, QH6214...).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .arrays import FloatArray, frozen
from .exceptions import EgwsError
from .tolerances import TOL

if TYPE_CHECKING:
    from scipy.spatial import ConvexHull

#: Relative tolerance on singular values, offsets and residuals, against the largest point norm.
TOLERANCE = TOL.hull

#: Largest number of ray-facet products formed at once by :meth:`Polytope.scales` (2 MB of float64, which stay in
#: cache: 4,000,000 at once made the bounds of a 200k-facet screening 2.4 times slower).
CHUNK = 250_000


class DegenerateHull(EgwsError):
    """Qhull could not build a hull even inside the points' span (numerically flat input)."""


@dataclass(frozen=True)
class Polytope:
    r"""H-representation of :math:`\mathrm{conv}(\text{points})`, a set that contains the origin.

    Attributes
    ----------
    basis
        Orthonormal basis :math:`U` of the points' linear span, shape (d, k), or ``None`` when k = d.
    A
        Unit outward facet normals in span coordinates, shape (m, k).
    b
        Facet offsets :math:`b_k \ge 0`, shape (m,): :math:`P = \{U y : A y \le b\}`.
    vertices
        Vertices in ambient coordinates, shape (V, d).
    volume
        d-dimensional volume (zero when k < d).
    scale
        Largest norm of the generating points (the unit of the tolerances).
    """

    basis: FloatArray | None
    A: FloatArray
    b: FloatArray
    vertices: FloatArray
    volume: float
    scale: float
    ambient_dim: int

    @property
    def dim(self) -> int:
        """Dimension k of the span."""
        return self.ambient_dim if self.basis is None else int(self.basis.shape[1])

    def contains_origin_strictly(self) -> bool:
        """Whether the origin is an interior point (full dimension and every offset positive)."""
        return self.basis is None and self.A.shape[0] > 0 and bool(self.b.min() > TOLERANCE * self.scale)

    def inscribed_radius(self) -> float:
        r"""Radius of the largest origin-centred ball in :math:`P`, :math:`\min_k b_k` (zero if not interior)."""
        return float(self.b.min()) if self.contains_origin_strictly() else 0.0

    @cached_property
    def _ray_matrices(self) -> tuple[FloatArray, FloatArray]:
        """:math:`(A_k / b_k)^T` for facets off the origin, shape (k, m_open), and :math:`A_k^T` for the others."""
        open_facets = self.b > TOLERANCE * self.scale
        M_open = np.ascontiguousarray((self.A[open_facets] / self.b[open_facets, None]).T)
        return M_open, np.ascontiguousarray(self.A[~open_facets].T)

    def scales(self, directions: FloatArray) -> FloatArray:
        r"""Ray shooting: the largest :math:`s \ge 0` with :math:`s\, d \in P`, for every row :math:`d`.

        .. math::

            s(d) = \frac{1}{\max_k \max(0, A_k U^T d / b_k)},

        ``inf`` where the ray never leaves :math:`P`, 0 where it leaves at once (a component outside the span,
        or a facet through the origin that faces the ray).

        Parameters
        ----------
        directions
            Ray directions in ambient coordinates, shape (N, d).

        Returns
        -------
        numpy.ndarray
            Scales, shape (N,).
        """
        D = np.asarray(directions, dtype=float)
        norms = np.linalg.norm(D, axis=1)
        if self.basis is None:
            Y = D
            off_span = np.zeros(len(D), dtype=bool)
        else:
            Y = D @ self.basis
            off_span = np.linalg.norm(D - Y @ self.basis.T, axis=1) > TOLERANCE * np.maximum(norms, 1e-300)
        if self.A.shape[0] == 0:  # the set is the origin alone
            out = np.where(norms > 0.0, 0.0, np.inf)
            return out
        M_open, M_shut = self._ray_matrices
        worst = np.empty(len(D))
        blocked = np.zeros(len(D), dtype=bool)
        step = max(1, CHUNK // max(1, self.A.shape[0]))  # bounds the (rays, facets) products held in memory
        for lo in range(0, len(D), step):
            part = slice(lo, lo + step)
            worst[part] = (Y[part] @ M_open).max(axis=1, initial=0.0)
            if M_shut.shape[1]:
                blocked[part] = ((Y[part] @ M_shut) > TOLERANCE * norms[part, None]).any(axis=1)
        with np.errstate(divide="ignore"):
            s = np.where(worst > 0.0, 1.0 / worst, np.inf)
        s[blocked | off_span] = 0.0
        return s


def compute_polytope(points: FloatArray, *, include_origin: bool = True) -> Polytope:
    """Convex hull of ``points`` (and the origin) as a :class:`Polytope`.

    Parameters
    ----------
    points
        Generating points, shape (n, d).
    include_origin
        Add the origin to the generators (the wrench sets of egws always contain it).

    Raises
    ------
    DegenerateHull
        Qhull failed even after reduction to the span and a joggled retry.
    """
    P = np.asarray(points, dtype=float)
    d = P.shape[1]
    if not np.all(np.isfinite(P)):
        raise DegenerateHull("the generating points are not finite (a force bound or friction overflowed)")
    if include_origin:
        P = np.vstack([P, np.zeros((1, d))])
    scale = float(np.linalg.norm(P, axis=1).max())
    if scale == 0.0:
        return Polytope(None if d == 0 else np.zeros((d, 0)), np.zeros((0, 0)), np.zeros(0), frozen(P[:1]), 0.0, 1.0, d)
    basis = _span_basis(P, scale)
    k = basis.shape[1]
    Y = P if k == d else P @ basis
    if k == 1:
        y = Y[:, 0]
        A = np.array([[1.0], [-1.0]])
        b = np.array([y.max(), -y.min()])
        vertices = P[[int(np.argmax(y)), int(np.argmin(y))]]
        volume = float(b.sum()) if d == 1 else 0.0
    else:
        hull, joggled = convex_hull(Y)
        # Qhull triangulates non-simplicial facets: keep one row per distinct hyperplane.
        equations = _distinct_rows(hull.equations, np.append(np.ones(k), scale))
        A = equations[:, :-1]
        # A joggled (QJ) hull's offsets belong to the perturbed points: take the exact support of the real ones.
        b = (Y[hull.vertices] @ A.T).max(axis=0) if joggled else -equations[:, -1]
        vertices = P[hull.vertices]
        volume = float(hull.volume) if k == d else 0.0
    return Polytope(
        basis=None if k == d else frozen(basis),
        A=frozen(A),
        b=frozen(np.maximum(b, 0.0)),
        vertices=frozen(vertices),
        volume=volume,
        scale=scale,
        ambient_dim=d,
    )


def minkowski_sum(point_sets: list[FloatArray]) -> FloatArray:
    r"""Vertices of :math:`\mathrm{conv}(S_1) \oplus \dots \oplus \mathrm{conv}(S_k)`, reduced pairwise.

    Summing two sets and keeping only the vertices of the result before adding the next one avoids the
    :math:`\prod_i |S_i|` points of the full enumeration.

    Parameters
    ----------
    point_sets
        Point sets, each of shape (n_i, d).

    Returns
    -------
    numpy.ndarray
        Vertices of the sum, shape (V, d).
    """
    total = np.asarray(point_sets[0], dtype=float)
    for nxt in point_sets[1:]:
        candidates = (total[:, None, :] + np.asarray(nxt, dtype=float)[None, :, :]).reshape(-1, total.shape[1])
        total = _vertices(candidates)
    return _vertices(total)


def _vertices(points: FloatArray) -> FloatArray:
    scale = float(np.linalg.norm(points, axis=1).max())
    if scale == 0.0:
        return points[:1]
    points = np.unique(np.round(points / (TOLERANCE * scale)) * (TOLERANCE * scale), axis=0)
    center = points.mean(axis=0)
    centred = points - center
    basis = _span_basis(centred, scale)  # affine span of the points
    k = basis.shape[1]
    if k == 0:
        return points[:1]
    Y = centred @ basis
    if k == 1:
        return points[[int(np.argmin(Y[:, 0])), int(np.argmax(Y[:, 0]))]]
    return points[convex_hull(Y)[0].vertices]


def _distinct_rows(rows: FloatArray, units: FloatArray) -> FloatArray:
    """Rows of ``rows`` (n, c) without repeats, compared after dividing by ``units`` (c,) and rounding.

    Sorting by one fixed projection puts equal rows side by side; a rare tie between different rows can only
    leave a harmless repeat in place.
    """
    key = np.round(rows / units, 10)
    order = np.argsort(key @ np.sqrt(np.arange(2.0, 2.0 + key.shape[1])), kind="stable")
    ordered = key[order]
    fresh = np.ones(len(order), dtype=bool)
    fresh[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    return rows[np.sort(order[fresh])]


def _span_basis(P: FloatArray, scale: float) -> FloatArray:
    _, sing, vt = np.linalg.svd(P, full_matrices=False)
    k = int(np.sum(sing > TOLERANCE * scale * np.sqrt(len(P))))
    return vt[:k].T if k < P.shape[1] else np.eye(P.shape[1])


def convex_hull(Y: FloatArray) -> tuple[ConvexHull, bool]:
    """Qhull hull of full-dimensional points ``Y`` (n, k) and whether it had to be joggled (one ``QJ`` retry).

    Raises
    ------
    DegenerateHull
        Qhull failed twice.
    """
    from scipy.spatial import ConvexHull, QhullError  # here, not at import: scipy.spatial takes most of a second

    try:
        return ConvexHull(Y), False
    except (QhullError, ValueError):
        pass
    try:
        return ConvexHull(Y, qhull_options="QJ"), True
    except (QhullError, ValueError) as exn:
        first = str(exn).strip().splitlines()[0] if str(exn).strip() else "Qhull error"
        raise DegenerateHull(f"Qhull could not build the hull of {len(Y)} points in {Y.shape[1]}-D: {first}") from exn
