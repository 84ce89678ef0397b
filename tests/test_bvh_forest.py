"""The forest of chunk BVHs of a large mesh: the distances, facets and grasps of one BVH, fewer triangles built."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

import egws
from egws.closing.forest import BVHForest, chunk_triangles
from egws.closing.target import ObjectCollision, merge_coincident
from egws.objects import object_path


def test_chunks_partition_the_triangles_into_small_compact_sets() -> None:
    """Every triangle lies in exactly one chunk of at most ``size``; each cut halves, so 1000 -> 16 chunks of 62-63."""
    centroids = np.random.default_rng(3).normal(size=(1000, 3))
    chunks = chunk_triangles(centroids, 64)
    assert np.array_equal(np.sort(np.concatenate(chunks)), np.arange(1000))
    assert len(chunks) == 16 and {len(c) for c in chunks} <= {62, 63}


def test_merge_coincident_is_numpys_unique_rows() -> None:
    """Oracle: the inverse of ``np.unique(np.round(v, 12), axis=0)``, with -0.0 and 0.0 one coordinate."""
    v = np.random.default_rng(4).integers(0, 3, (500, 3)) * 0.1
    v[:50] *= -1.0  # -0.0 where the value is 0
    expected = np.unique(np.round(v, 12), axis=0, return_inverse=True)[1].reshape(-1)
    assert np.array_equal(merge_coincident(v), expected)
    assert merge_coincident(np.zeros((0, 3))).shape == (0,)


@pytest.fixture(scope="module")
def cup():
    """The cup (non-convex, 1740 facets) as one BVH and as a forest of chunks of at most 256 facets (8 chunks)."""
    obj = egws.load_object(object_path("cup"))
    valid = np.flatnonzero(obj.valid)
    one = ObjectCollision(obj)
    forest = BVHForest(np.asarray(obj.vertices), np.asarray(obj.faces)[valid], size=256)
    return obj, valid, one, forest


def test_forest_distances_are_the_single_bvhs(cup) -> None:
    """Random placements of a box and a capsule near and inside the cup: apart, the same distance as coal on one
    BVH (1e-12 m) and the same nearest point, on the triangle reported; intersecting, a negative distance.

    Oracle: ``coal.distance`` against one BVH of every facet.
    """
    obj, valid, one, forest = cup
    rng = np.random.default_rng(5)
    request = coal.DistanceRequest()
    lower, upper = np.min(obj.vertices, axis=0), np.max(obj.vertices, axis=0)
    for shape, radius in ((coal.Box(0.01, 0.02, 0.005), 0.0115), (coal.Capsule(0.005, 0.03), 0.02)):
        for _ in range(40):
            centre = rng.uniform(lower - 0.02, upper + 0.02)
            placement = pin.SE3(pin.exp3(rng.normal(size=3)), centre)
            place = pin.SE3.Identity()
            expected = coal.DistanceResult()
            d_one = coal.distance(one.bvh, place, shape, placement, request, expected)
            d, result, triangle = forest.distance(place, shape, placement, request, centre, radius)
            if d_one >= 0.0:
                assert d == pytest.approx(d_one, abs=1e-12)
            else:  # intersecting: the depth of some intersecting triangle, in either
                assert d < 0.0
            if d_one > 0.0:  # the same nearest point, on the triangle reported
                point = np.asarray(result.getNearestPoint1())
                np.testing.assert_allclose(point, expected.getNearestPoint1(), atol=1e-9)
                corners = np.asarray(obj.vertices)[np.asarray(obj.faces)[valid[triangle]]]
                normal = np.asarray(obj.normals)[valid[triangle]]
                assert abs((point - corners[0]) @ normal) < 1e-9
    assert len(forest.chunks) == 8 and 0 < forest.built <= 8


def test_a_grasp_on_the_forest_is_the_grasp_on_one_bvh(monkeypatch: pytest.MonkeyPatch) -> None:
    """The cup's reproduce grasp with the forest forced on (a threshold of 0 facets, chunks of 512): the same
    contacts (1e-9 m) and Q (relative 1e-9) as with one BVH."""
    import egws.closing.forest as forest
    import egws.closing.target as target
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose

    case = next(c for c in CASES if c.object == "cup")

    def grasp():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", egws.EgwsWarning)
            analyzer = egws.GraspAnalyzer(
                egws.barrett_hand(torque_limits=TORQUE_LIMIT), object_path(case.object), friction=FRICTION
            )
            return analyzer, analyzer.grasp(case.grasp, case_pose(analyzer, case))

    _, expected = grasp()
    monkeypatch.setattr(target, "FOREST_FACETS", 0)
    monkeypatch.setattr(forest, "CHUNK_TRIANGLES", 512)
    analyzer, got = grasp()
    assert analyzer.scene._collision.target.forest is not None
    assert got.q == pytest.approx(expected.q, rel=1e-9)
    assert len(got.contacts) == len(expected.contacts)
    for a, b in zip(got.contacts, expected.contacts, strict=True):
        assert a.link == b.link and a.facet == b.facet
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)


def test_the_centroid_tree_finds_the_triangles_of_the_full_test(cup, monkeypatch: pytest.MonkeyPatch) -> None:
    """Slab points and closest points of the cup with the k-d tree forced on: equal to testing every triangle.

    Oracle: the same calls with the tree off (the cup is below :data:`TREE_TRIANGLES`).
    """
    import egws.closing.target as target

    obj, _, one, _ = cup
    rng = np.random.default_rng(6)
    points = np.asarray(obj.centroids)[rng.choice(obj.facet_count, 12)] + rng.normal(0.0, 0.004, (12, 3))
    bounds = rng.uniform(0.0, 0.01, 12)
    normal = np.array([0.0, 0.6, 0.8])
    expected = [one.slab_points(points[0], normal, 0.01, 0.002), one.closest_points(points, bounds, normal)]
    monkeypatch.setattr(target, "TREE_TRIANGLES", 0)
    tree = ObjectCollision(obj)
    got = [tree.slab_points(points[0], normal, 0.01, 0.002), tree.closest_points(points, bounds, normal)]
    assert tree._tree is not None and len(expected[0]) > 0
    np.testing.assert_array_equal(got[0], expected[0])
    for a, b in zip(got[1], expected[1], strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_large_object_shares_the_centroid_tree_of_its_surface_data(cup, monkeypatch: pytest.MonkeyPatch) -> None:
    """Above both sizes, the collision queries use :func:`egws.proximity.surface_data`'s tree of the same
    centroids (one tree per object) and find what testing every triangle finds."""
    import egws.closing.target as target
    import egws.proximity as proximity
    from egws.caching import IdentityCache

    obj, _, one, _ = cup
    rng = np.random.default_rng(7)
    points = np.asarray(obj.centroids)[rng.choice(obj.facet_count, 12)] + rng.normal(0.0, 0.004, (12, 3))
    bounds = rng.uniform(0.0, 0.01, 12)
    normal = np.array([0.0, 0.6, 0.8])
    expected = one.closest_points(points, bounds, normal)
    monkeypatch.setattr(target, "TREE_TRIANGLES", 0)
    monkeypatch.setattr(proximity, "LOCAL_FACETS", 0)
    monkeypatch.setattr(proximity, "_SURFACES", IdentityCache(proximity.CACHE_SIZE))
    shared = ObjectCollision(obj)
    got = shared.closest_points(points, bounds, normal)
    assert shared._tree is not None and shared._tree is proximity.surface_data(obj).tree
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


def test_normal_uncertainty_reads_only_the_creases_within_the_radius() -> None:
    """The box's crease uncertainty at random points: equal to the formula over every crease written out here.

    Oracle: :math:`\\beta = \\max_e \\min(\\max_j \\arccos(n \\cdot n_{e,j}), \\beta_{roll})\\, w(d_e / \\rho)` over all
    creases, with :math:`w(t) = 1 - 3t^2 + 2t^3` on [0, 1] and 0 beyond.
    """
    from egws.creases import CREASE_RADIUS, CREASE_ROLL, creases, normal_uncertainty

    obj = egws.load_object(object_path("box"))
    found = creases(obj)
    rng = np.random.default_rng(7)
    facets = rng.choice(obj.facet_count, 40)
    points = np.asarray(obj.centroids)[facets] + rng.normal(0.0, 0.003, (40, 3))
    normals = -np.asarray(obj.normals)[facets]
    radius = CREASE_RADIUS
    expected = np.zeros(40)
    for k in range(40):
        for a, b, pair in zip(found.start, found.stop, found.normals, strict=True):
            t = np.clip((points[k] - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
            s = min(np.linalg.norm(points[k] - (a + t * (b - a))) / radius, 1.0)
            angle = min(max(np.arccos(np.clip(-normals[k] @ n, -1.0, 1.0)) for n in pair), CREASE_ROLL)
            expected[k] = max(expected[k], angle * (1.0 - s * s * (3.0 - 2.0 * s)))
    got = normal_uncertainty(found, points, normals)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert (got == 0.0).any() and (got > 0.0).any()
    assert len(found.near(points[:1], 1e-9)) < len(found)
