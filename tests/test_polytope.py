"""Polytopes: H-representations, inscribed radius, volume and ray scales of hand-derivable sets; Minkowski sums."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from egws.polytope import compute_polytope, minkowski_sum

C = 0.7
SQ6 = math.sqrt(6.0)


def e(j: int, d: int = 6) -> np.ndarray:
    out = np.zeros(d)
    out[j] = 1.0
    return out


def orthonormal(seed: int, d: int = 6) -> np.ndarray:
    """A seeded random orthogonal matrix, shape (d, d)."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(d, d)))
    return q * np.sign(np.diag(r))


def same_rows(A: np.ndarray, B: np.ndarray, tol: float = 1e-7) -> bool:
    """Whether A and B hold the same set of rows (each row of one within ``tol`` of a row of the other)."""
    if len(A) != len(B):
        return False
    dist = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
    return bool(dist.min(axis=1).max() < tol and dist.min(axis=0).max() < tol)


# --- full-dimensional sets ------------------------------------------------------------------------------------


def test_cube() -> None:
    r"""The cube :math:`[-c, c]^6`: 12 facets :math:`\pm x_j \le c`, inscribed radius :math:`c`, volume
    :math:`(2c)^6`. Its gauge is :math:`\|d\|_\infty / c`, so :math:`s(d) = c / \|d\|_\infty`."""
    P = compute_polytope(C * np.array(list(itertools.product([-1.0, 1.0], repeat=6))))
    assert P.dim == 6 and P.basis is None
    assert P.A.shape == (12, 6)
    np.testing.assert_allclose(P.b, C, rtol=1e-12)
    assert P.contains_origin_strictly()
    assert P.inscribed_radius() == pytest.approx(C, rel=1e-12)
    assert P.volume == pytest.approx((2 * C) ** 6, rel=1e-9)
    assert len(P.vertices) == 64
    directions = np.array([e(0), -e(3), np.ones(6), np.ones(6) / SQ6, [1, 2, 0, 0, 0, 0], 0.5 * e(5), np.zeros(6)])
    expected = [C, C, C, C * SQ6, C / 2, 2 * C, np.inf]
    np.testing.assert_allclose(P.scales(directions), expected, rtol=1e-12)


def test_cross_polytope() -> None:
    r""":math:`\mathrm{conv}(\pm c e_j)`: 64 facets :math:`\sigma \cdot x \le c` with :math:`\sigma \in \{\pm 1\}^6`,
    i.e. unit normals :math:`\sigma / \sqrt 6` and offsets :math:`c / \sqrt 6` (the inscribed radius); volume
    :math:`(2c)^6 / 6!`. Its gauge is :math:`\|d\|_1 / c`, so :math:`s(d) = c / \|d\|_1`."""
    P = compute_polytope(C * np.vstack([np.eye(6), -np.eye(6)]))
    assert P.A.shape == (64, 6)
    np.testing.assert_allclose(np.abs(P.A), 1 / SQ6, rtol=1e-12)
    np.testing.assert_allclose(P.b, C / SQ6, rtol=1e-12)
    assert P.inscribed_radius() == pytest.approx(C / SQ6, rel=1e-12)
    assert P.volume == pytest.approx((2 * C) ** 6 / 720, rel=1e-9)
    directions = np.array([e(0), -e(2), np.ones(6), np.ones(6) / SQ6, [1, -1, 0, 0, 0, 0], 3 * e(4)])
    expected = [C, C, C / 6, C / SQ6, C / 2, C / 3]
    np.testing.assert_allclose(P.scales(directions), expected, rtol=1e-12)


def test_scales_are_invariant_under_rotation() -> None:
    """Rotating the points and the rays together leaves every scale unchanged (the cross-polytope, rotated)."""
    R = orthonormal(3)
    P = compute_polytope(C * np.vstack([np.eye(6), -np.eye(6)]) @ R.T)
    D = np.random.default_rng(4).normal(size=(50, 6))
    expected = C / np.abs(D).sum(axis=1)
    np.testing.assert_allclose(P.scales(D @ R.T), expected, rtol=1e-10)


# --- lower-dimensional sets -----------------------------------------------------------------------------------


def test_three_dimensional_cube_inside_r6() -> None:
    r"""The cube :math:`[-c, c]^3` in the span of three orthonormal columns :math:`U` of a rotation: inside the span
    :math:`s(U y) = c / \|y\|_\infty`; any component along the complement gives 0. No Qhull error."""
    Q = orthonormal(7)
    U, W = Q[:, :3], Q[:, 3:]
    P = compute_polytope(C * np.array(list(itertools.product([-1.0, 1.0], repeat=3))) @ U.T)
    assert P.dim == 3 and P.basis is not None and P.basis.shape == (6, 3)
    np.testing.assert_allclose(P.basis @ P.basis.T, U @ U.T, atol=1e-12)  # same span
    assert not P.contains_origin_strictly()
    assert P.inscribed_radius() == 0.0
    assert P.volume == 0.0
    inside = np.array([[1, 0, 0], [1, 1, 0], [2, 1, 0], [0.5, -0.5, 0.25]]) @ U.T
    np.testing.assert_allclose(P.scales(inside), [C, C, C / 2, 2 * C], rtol=1e-10)
    leaving = np.vstack([W.T, U[:, 0] + 0.1 * W[:, 1], -W[:, 2] + U[:, 1]])
    np.testing.assert_array_equal(P.scales(leaving), 0.0)


def test_five_dimensional_cross_polytope_inside_r6() -> None:
    """Qhull runs in the 5-D span: :math:`s = c / \\|y\\|_1` inside, 0 along the sixth axis."""
    points = C * np.vstack([np.eye(6)[:5], -np.eye(6)[:5]])
    P = compute_polytope(points)
    assert P.dim == 5
    np.testing.assert_allclose(P.scales(np.array([e(0), [1, 1, 0, 0, 0, 0], [0, 0, 0, 0, 2, 0]])), [C, C / 2, C / 2])
    np.testing.assert_array_equal(P.scales(np.array([e(5), e(0) + 1e-3 * e(5)])), 0.0)


def test_segment() -> None:
    """The segment from -v to 2v (v a unit vector): s(v) = 2, s(-v) = 1, s(4v) = 1/2, 0 off the line."""
    Q = orthonormal(11)
    v, w = Q[:, 0], Q[:, 1]
    P = compute_polytope(np.array([2 * v, -v]))
    assert P.dim == 1
    assert P.volume == 0.0 and P.inscribed_radius() == 0.0
    np.testing.assert_allclose(P.scales(np.array([v, -v, 4 * v])), [2.0, 1.0, 0.5], rtol=1e-12)
    np.testing.assert_array_equal(P.scales(np.array([w, v + 0.01 * w])), 0.0)


def test_segment_from_the_origin() -> None:
    """conv{0, 3 e1}: the origin is an end point, so s(e1) = 3 and s(-e1) = 0."""
    P = compute_polytope(np.array([3 * e(0)]))
    np.testing.assert_allclose(P.scales(np.array([e(0), -e(0), e(1)])), [3.0, 0.0, 0.0])


def test_origin_alone() -> None:
    P = compute_polytope(np.zeros((3, 6)))
    assert P.dim == 0
    assert not P.contains_origin_strictly()
    assert P.inscribed_radius() == 0.0 and P.volume == 0.0
    np.testing.assert_array_equal(P.scales(np.array([e(0), -np.ones(6), np.zeros(6)])), [0.0, 0.0, np.inf])


def test_origin_on_a_facet() -> None:
    r"""The box :math:`[0, c] \times [-c, c]^5` has the origin on its facet :math:`x_1 = 0`: rays with
    :math:`d_1 < 0` leave at once (scale 0); rays along the facet or into the box have the finite scale
    :math:`c / \|d\|_\infty`."""
    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    corners[:, 0] = (corners[:, 0] + 1) / 2
    P = compute_polytope(C * corners)
    assert P.dim == 6
    assert not P.contains_origin_strictly()
    assert P.inscribed_radius() == 0.0
    assert P.volume == pytest.approx(C * (2 * C) ** 5, rel=1e-9)
    out = np.array([-e(0), -e(0) + e(1), -1e-3 * e(0) + e(2)])
    np.testing.assert_array_equal(P.scales(out), 0.0)
    inward = np.array([e(0), e(1), -e(4), e(0) - e(1), [0, 1, 2, 0, 0, 0]])
    np.testing.assert_allclose(P.scales(inward), [C, C, C, C, C / 2], rtol=1e-12)


# --- Minkowski sums -------------------------------------------------------------------------------------------


def brute_force_sum(point_sets: list[np.ndarray], coordinates: np.ndarray | None = None) -> np.ndarray:
    """Hull vertices of every sum of one point per set (the full enumeration), optionally in a sub-basis."""
    sums = np.array([np.sum(choice, axis=0) for choice in itertools.product(*point_sets)])
    Y = sums if coordinates is None else sums @ coordinates
    return sums[ConvexHull(Y).vertices]


def test_minkowski_sum_of_a_square_and_a_segment() -> None:
    """{0, 1}^2 plus the segment from 0 to (2, 0) is the rectangle [0, 3] x [0, 1]."""
    square = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)
    segment = np.array([[0, 0], [2, 0]], float)
    assert same_rows(minkowski_sum([square, segment]), np.array([[0, 0], [3, 0], [0, 1], [3, 1]], float))


@pytest.mark.parametrize(("count", "size", "dim"), [(2, 6, 3), (3, 5, 3), (3, 4, 4), (3, 5, 6)])
@pytest.mark.parametrize("seed", [0, 1])
def test_minkowski_sum_matches_brute_force(count: int, size: int, dim: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    sets = [rng.normal(size=(size, dim)) for _ in range(count)]
    if dim == 6:  # pyramids as in the linf GWS: the origin and a few edges
        sets = [np.vstack([np.zeros((1, dim)), s]) for s in sets]
    assert same_rows(minkowski_sum(sets), brute_force_sum(sets))


def test_minkowski_sum_of_flat_sets() -> None:
    """Sets in the plane z = 1 of R^3 (a flat sum in the plane z = 3): the vertices are still found."""
    rng = np.random.default_rng(5)
    sets = [np.column_stack([rng.normal(size=(5, 2)), np.ones(5)]) for _ in range(3)]
    expected = brute_force_sum(sets, coordinates=np.eye(3)[:, :2])
    got = minkowski_sum(sets)
    np.testing.assert_allclose(got[:, 2], 3.0)
    assert same_rows(got, expected)


def test_minkowski_sum_of_one_set_is_its_hull() -> None:
    rng = np.random.default_rng(6)
    points = rng.normal(size=(30, 3))
    assert same_rows(minkowski_sum([points]), points[ConvexHull(points).vertices])
    translated = minkowski_sum([points, np.array([[1.0, 2.0, 3.0]])])
    assert same_rows(translated, points[ConvexHull(points).vertices] + [1.0, 2.0, 3.0])
