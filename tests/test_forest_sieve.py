"""The sieve of a large mesh's forest: coal's distances from a few triangles, the same as the chunks' BVHs give."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

import egws
import egws.closing.forest as forest_module
from egws.closing.fields import field_of, gradients, plane_bounds
from egws.closing.target import FOREST_FACETS, ObjectCollision

SHAPES = (coal.Box(0.02, 0.012, 0.03), coal.Cylinder(0.0095, 0.023), coal.Capsule(0.006, 0.02), coal.Sphere(0.008))


def _blob(rings: int) -> trimesh.Trimesh:
    """A UV sphere of about ``4 rings^2`` facets on the arbitrary object's semi-axes, egg-deformed, with 0.2 mm of
    seeded radial noise: a scan-like surface, as the large-mesh benchmark's."""
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[rings, rings])
    u = np.asarray(sphere.vertices) / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    egg = 1.0 + 0.10 * u[:, 0] + 0.06 * u[:, 0] * u[:, 1]
    points = np.asarray(egws.objects.ARBITRARY_SEMI_AXES) * u * egg[:, None]
    points += u * np.random.default_rng(0).normal(0.0, 2e-4, len(u))[:, None]
    return trimesh.Trimesh(points, sphere.faces, process=False)


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    """A 59,760-facet blob written as OBJ (above FOREST_FACETS: the collision is a forest), and its collision."""
    path = tmp_path_factory.mktemp("sieve") / "blob.obj"
    path.write_text(egws.objects.obj_text(_blob(122)), encoding="ascii")
    obj = egws.load_object(path)
    collision = ObjectCollision(obj)
    assert obj.facet_count > FOREST_FACETS and collision.forest is not None
    return path, obj, collision


def _extent(shape: coal.ShapeBase, u: np.ndarray) -> float:
    r"""The support :math:`\max_{y \in S} y \cdot u` [m] of a shape centred at its origin along the unit ``u``."""
    if isinstance(shape, coal.Box):
        return float(np.abs(u) @ np.asarray(shape.halfSide))
    if isinstance(shape, coal.Cylinder):
        return shape.radius * float(np.hypot(u[0], u[1])) + shape.halfLength * abs(float(u[2]))
    if isinstance(shape, coal.Capsule):
        return shape.radius + shape.halfLength * abs(float(u[2]))
    return float(shape.radius)


def _placements(obj, shape: coal.ShapeBase, rng: np.random.Generator, count: int) -> list[pin.SE3]:
    """Random orientations over random surface points, the shape's lowest point (along the facet's normal) from
    1 mm below the facet's plane to 6 mm above it, half of them 0.2 to 0.8 mm above."""
    out = []
    for k, f in enumerate(rng.choice(obj.facet_count, count).tolist()):
        rotation = pin.exp3(rng.normal(size=3))
        normal = np.asarray(obj.normals[f])
        height = rng.uniform(2e-4, 8e-4) if k % 2 == 0 else rng.uniform(-1e-3, 6e-3)
        lift = _extent(shape, rotation.T @ -normal) + height
        out.append(pin.SE3(rotation, np.asarray(obj.centroids[f]) + lift * normal))
    return out


def _moved(placements: list[pin.SE3], rng: np.random.Generator) -> list[pin.SE3]:
    """Each placement followed by two small motions of it (up to 0.05 mm and 1e-3 rad: the sieve's last triangles
    are reused, :data:`~egws.closing.forest.MOTION_MARGIN`) and one of 0.3 mm (sieved afresh)."""
    out = []
    for placement in placements:
        out.append(placement)
        for size in (1e-5, 5e-5, 3e-4):
            step = pin.exp6(np.r_[rng.normal(size=3) * size / np.sqrt(3.0), rng.normal(size=3) * size * 20.0 / 3.0])
            out.append(placement * step)
    return out


def _bounding_sphere(shape: coal.ShapeBase) -> tuple[np.ndarray, float]:
    """Centre (3,) in the shape's frame and radius [m] of its local box's sphere, as the hand's collision uses."""
    clone = shape.clone()
    clone.computeLocalAABB()
    return np.asarray(clone.aabb_center), float(clone.aabb_radius)


def test_sieved_distances_are_the_chunk_bvhs(large, monkeypatch: pytest.MonkeyPatch) -> None:
    """Random placements of a box, cylinder, capsule and sphere over the blob (touching, within 1 mm and up to 6 mm
    off, and intersecting), each moved a little three times (the last triangles reused, and not): the sieved
    distance, witness points and normal are those of the chunks' BVHs (1e-12 m, 1e-9), and those of one BVH of
    every facet; an intersecting shape gets the BVHs' own negative distance.

    Oracle: ``coal.distance`` against one BVH of every facet, and :meth:`BVHForest._descend` (the chunks' BVHs).
    """
    _, obj, collision = large
    forest = collision.forest
    valid = np.flatnonzero(obj.valid)
    one = coal.BVHModelOBBRSS()
    one.beginModel(len(valid), len(obj.vertices))
    one.addVertices(np.asarray(obj.vertices, dtype=float))
    one.addTriangles(np.asarray(obj.faces)[valid])
    one.endModel()
    rng = np.random.default_rng(11)
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-12
    place = pin.SE3.Identity()
    apart = inside = near = 0
    fresh = []  # the sieves that searched the leaves (the others reused the shape's last triangles)
    search = forest_module.BVHForest._near_leaves
    monkeypatch.setattr(forest_module.BVHForest, "_near_leaves", lambda *a: fresh.append(1) or search(*a))
    for shape in SHAPES:
        local, radius = _bounding_sphere(shape)
        for placement in _moved(_placements(obj, shape, rng, 25), rng):
            centre = placement.act(local)
            d, result, row = forest.distance(place, shape, placement, request, centre, radius)
            gap = np.linalg.norm(np.maximum(np.maximum(forest.lower - centre, centre - forest.upper), 0.0), axis=1)
            d_bvh, expected, row_bvh = forest._descend(place, shape, placement, request, gap - radius)
            oracle = coal.DistanceResult()
            d_one = coal.distance(one, place, shape, placement, request, oracle)
            if d_bvh < 0.0:
                inside += 1
                assert d == d_bvh and row == row_bvh and d_one < 0.0
                continue
            apart, near = apart + 1, near + (d < 1e-3)
            assert d == pytest.approx(d_bvh, abs=1e-12) and d == pytest.approx(d_one, abs=1e-12)
            for got, want in ((result, expected), (result, oracle)):
                np.testing.assert_allclose(got.getNearestPoint1(), want.getNearestPoint1(), atol=1e-9)
                np.testing.assert_allclose(got.getNearestPoint2(), want.getNearestPoint2(), atol=1e-9)
                np.testing.assert_allclose(got.normal, want.normal, atol=1e-9)
            corners = np.asarray(obj.vertices)[np.asarray(obj.faces)[valid[row]]]
            # the reported triangle holds the nearest point (a tie on a shared edge may name the neighbour)
            on_plane = (np.asarray(result.getNearestPoint1()) - corners[0]) @ np.asarray(obj.normals)[valid[row]]
            assert abs(on_plane) < 1e-9
    assert apart >= 160 and near >= 40 and inside >= 20
    assert 100 <= len(fresh) <= 300  # of 400 queries: the small motions reused, the larger ones searched


def test_a_large_mesh_grasp_is_the_same_sieved_or_not(large, monkeypatch: pytest.MonkeyPatch) -> None:
    """The engaged closing (GJK 1e-12, band 0.5 mm) on the blob, three preshapes: with the sieve and with every
    distance from the chunks' BVHs (no field: the precise-only path), the same contacts (link, facet, position and
    gap within 1e-9 m, weight 1e-9), joint values (1e-9 rad) and Q (relative 1e-9).

    Oracle: the same grasps with :func:`egws.closing.fields.field_of` returning None.
    """
    path, _, _ = large
    hand = egws.barrett_hand(torque_limits=1.0)
    cases = (("spherical", (1.0, 0.0, 0.0), 90.0), ("cylindrical", (0.0, 0.6, -0.8), 10.0), ("pinch", (0, 0, 1), 0.0))

    def grasps():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", egws.EgwsWarning)
            analyzer = egws.GraspAnalyzer(hand, path)
            out = [analyzer.grasp(p, approach=a, roll=np.radians(r)) for p, a, r in cases]
            return out, len(analyzer.scene.collision.target.forest._singles)

    sieved, asked = grasps()
    monkeypatch.setattr(forest_module, "field_of", lambda shape: None)
    precise, none = grasps()
    assert asked > 0 and none == 0  # triangles asked one by one: the sieve ran, and then did not
    touching = 0
    for got, want in zip(sieved, precise, strict=True):
        np.testing.assert_allclose(got.grasp.q, want.grasp.q, atol=1e-9)
        assert got.q == pytest.approx(want.q, rel=1e-9, abs=1e-12)
        for kind in ("contacts", "patches"):
            a, b = getattr(got.grasp, kind), getattr(want.grasp, kind)
            assert [(c.link, c.facet) for c in a] == [(c.link, c.facet) for c in b]
            for x, y in zip(a, b, strict=True):
                np.testing.assert_allclose(x.position, y.position, atol=1e-9)
                assert x.distance == pytest.approx(y.distance, abs=1e-9)
                assert x.engagement == pytest.approx(y.engagement, abs=1e-9)
        touching += len(got.grasp.contacts)
    assert touching >= 6


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_fields_are_coals_point_distances(shape) -> None:
    """At random points around each shape, the field and its gradient are coal's distance to a point (a sphere of
    1 nm, added back) and the unit direction from the shape's nearest point (1e-8 m, 1e-6); 0 inside.

    Oracle: ``coal.distance`` of the shape to a tiny sphere.
    """
    field = field_of(shape)
    rng = np.random.default_rng(12)
    p = rng.normal(size=(200, 3)) * 0.02
    f = field.distance(p)
    g = gradients(field, p, f)
    dot, request, result = coal.Sphere(1e-9), coal.DistanceRequest(), coal.DistanceResult()
    for x, fx, gx in zip(p, f, g, strict=True):
        result.clear()
        d = coal.distance(shape, pin.SE3.Identity(), dot, pin.SE3(np.eye(3), x), request, result) + 1e-9
        if d <= 1e-8:
            assert fx == 0.0 and not gx.any()
            continue
        assert fx == pytest.approx(d, abs=1e-8)
        direction = x - np.asarray(result.getNearestPoint1())
        np.testing.assert_allclose(gx, direction / np.linalg.norm(direction), atol=1e-6)
    assert (f == 0.0).any() and (f > 0.0).sum() > 100


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_plane_bounds_never_exceed_coals_triangle_distance(shape) -> None:
    """Random small and large triangles around each shape, some meeting it: the tangent-plane bound at the centroid
    is at most coal's distance to the triangle (to coal's accuracy, 1e-9 m), at most 0 where they meet, within
    1e-4 m of it for the 0.5 mm triangles apart, and exact (1e-12 m) for a facet parallel to a box face 1 mm above.

    Oracle: ``coal.distance`` of the shape to a one-triangle BVH.
    """
    field = field_of(shape)
    rng = np.random.default_rng(13)
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-12
    identity = pin.SE3.Identity()
    meeting = 0
    for size in (5e-4, 5e-3, 3e-2):
        corners = rng.normal(size=(60, 1, 3)) * 0.02 + rng.normal(size=(60, 3, 3)) * size
        centroids = corners.mean(axis=1)
        f = field.distance(centroids)
        bounds = plane_bounds(f, gradients(field, centroids, f), corners - centroids[:, None, :])
        for triangle, bound in zip(corners, bounds, strict=True):
            d = coal.distance(_single(triangle), identity, shape, identity, request, coal.DistanceResult())
            assert bound <= max(d, 0.0) + 1e-9  # a bound of the distance, 0 where they meet (coal: the depth)
            meeting += d < 0.0
            if size == 5e-4 and d > 0.0:
                assert bound >= d - 1e-4
    assert meeting >= 5
    if isinstance(shape, coal.Box):  # a facet parallel to the +z face, 1 mm above it
        top = float(np.asarray(shape.halfSide)[2]) + 1e-3
        flat = np.array([[[0.0, 0.0, top], [5e-4, 0.0, top], [0.0, 5e-4, top]]])
        centroid = flat.mean(axis=1)
        f = field.distance(centroid)
        assert plane_bounds(f, gradients(field, centroid, f), flat - centroid[:, None, :])[0] == pytest.approx(
            1e-3, abs=1e-12
        )


def _single(corners: np.ndarray) -> coal.BVHModelOBBRSS:
    model = coal.BVHModelOBBRSS()
    model.beginModel(1, 3)
    model.addVertices(np.asarray(corners, dtype=float))
    model.addTriangles(np.array([[0, 1, 2]]))
    model.endModel()
    return model
