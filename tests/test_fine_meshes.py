"""Closing on finely tessellated meshes: the convex hull coal screens with, whatever Qhull's triangulation."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from egws.closing import ClosingScene
from egws.closing.hull import COAL_MAX_NEIGHBORS, _convex_hull, _most_neighbors
from egws.closing.target import ObjectCollision
from egws.hand import Hand
from egws.mesh import load_object

DOWN = (0.0, 0.0, -1.0)


def _hull_triangles(shape: coal.Convex) -> np.ndarray:
    """The triangles (T, 3) of a coal convex shape."""
    return np.array([[shape.polygons(i)[j] for j in range(3)] for i in range(shape.num_polygons)])


def test_a_256_section_cylinder_closes_like_the_reference(barrett: Hand) -> None:
    """A 256-section cylinder (1024 facets): Qhull fans each cap from one corner (257 neighbours, which coal
    refuses); re-triangulated, the hull screens the closing, which equals the reference querying every geometry
    against the facets, and every hull bound stays below its distance."""
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=256)
    assert len(mesh.faces) == 1024
    lazy = ClosingScene(barrett, mesh)
    assert lazy.collision.target.hull is not None
    reference = ClosingScene(barrett, lazy.obj, lazy_distances=False)
    for shape in ("spherical", "pinch"):
        pose = lazy.approach_pose(shape, DOWN)
        np.testing.assert_array_equal(pose, reference.approach_pose(shape, DOWN))
        grasp = lazy.close(shape, pose)
        assert grasp == reference.close(shape, pose)
        assert len(grasp.contacts) >= 2
        collision = lazy.collision
        place = pin.SE3(np.asarray(grasp.base_pose)).inverse()
        bounds = collision.hull_bounds(collision.every, np.asarray(grasp.q), place)
        assert np.all(bounds <= collision.distances(collision.every, np.asarray(grasp.q), place))
        assert np.any(np.isfinite(bounds))


@pytest.mark.parametrize("sections", [255, 1000])
def test_planar_faces_are_cut_into_strips_with_the_same_hull(sections: int) -> None:
    r"""The re-triangulated hull of an n-gon prism (radius r, height h): a rim corner has at most 7 neighbours
    (2 along the rim, 2 across its cap's strip, 3 on the side quads: the vertical and two diagonals), 2V - 4
    triangles (Euler), each turning outward; coal's distance of a point straight above the cap is
    :math:`z - h/2`, and of a point beyond a side's midpoint at radius :math:`\rho` it is
    :math:`\rho - r\cos(\pi/n)` (the side's distance from the axis)."""
    r, h = 0.03, 0.1
    mesh = trimesh.creation.cylinder(radius=r, height=h, sections=sections)
    shape = _convex_hull(np.asarray(mesh.vertices))
    assert shape is not None
    triangles = _hull_triangles(shape)
    assert _most_neighbors(triangles) <= 7 < COAL_MAX_NEIGHBORS
    assert len(triangles) == 2 * shape.num_points - 4
    corners = np.array([shape.point(i) for i in range(shape.num_points)])
    a, b, c = (corners[triangles[:, i]] for i in range(3))
    assert np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), (a + b + c) / 3.0) > 0.0)
    probe, request, result = coal.Sphere(1e-9), coal.DistanceRequest(), coal.DistanceResult()
    request.gjk_tolerance = 1e-12

    def distance(point: np.ndarray) -> float:
        result.clear()
        return coal.distance(shape, pin.SE3.Identity(), probe, pin.SE3(np.eye(3), point), request, result) + 1e-9

    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-0.02, 0.02, size=(5, 2)) / math.sqrt(2.0):
        assert distance(np.array([x, y, 0.5 * h + 0.004])) == pytest.approx(0.004, abs=1e-9)
    angles = np.arctan2(mesh.vertices[:, 1], mesh.vertices[:, 0])
    rim = np.sort(np.unique(np.round(angles[np.linalg.norm(mesh.vertices[:, :2], axis=1) > 0.5 * r], 12)))
    middle = 0.5 * (rim[:-1] + rim[1:])[:: max(1, sections // 7)]
    for phi in middle:
        point = np.array([0.035 * math.cos(phi), 0.035 * math.sin(phi), 0.01])
        assert distance(point) == pytest.approx(0.035 - r * math.cos(math.pi / sections), abs=1e-9)


def test_a_fine_cone_apex_leaves_the_object_without_a_hull() -> None:
    """A 300-section cone's apex has 300 neighbours on faces that are not planar: no strip can help, so the
    object has no hull to screen with (every bound -inf, every distance from the BVH) instead of coal's error."""
    cone = trimesh.creation.cone(radius=0.03, height=0.05, sections=300)
    assert _convex_hull(np.asarray(cone.vertices)) is None
    collision = ObjectCollision(load_object(cone))
    assert collision.hull is None


def test_flat_interior_drops_only_points_inside_flat_closed_stars() -> None:
    """A box subdivided three times: the corners inside its six faces are flat (a closed star in one plane) and
    those on its edges are not, so the box's 8 corners stay and so does the hull; an open flat sheet keeps its rim
    (open stars) and drops only its inner corners; a sphere (curved everywhere) has no flat corner."""
    from scipy.spatial import ConvexHull

    from egws.closing.hull import flat_interior

    box = trimesh.creation.box(extents=(0.04, 0.06, 0.1))
    for _ in range(3):
        box = box.subdivide()
    flat = flat_interior(np.asarray(box.faces), np.asarray(box.face_normals))
    on_edge = np.sum(np.isclose(np.abs(box.vertices), [0.02, 0.03, 0.05], rtol=0, atol=1e-12), axis=1) >= 2
    np.testing.assert_array_equal(flat, ~on_edge)
    kept = np.asarray(box.vertices)[~flat]
    corners = {tuple(np.round(p, 12)) for p in kept[ConvexHull(kept).vertices]}
    assert corners == {tuple(np.round(p, 12)) for p in np.asarray(box.vertices)[ConvexHull(box.vertices).vertices]}
    assert len(corners) == 8
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    sheet = sheet.subdivide().subdivide()
    inside = np.all((sheet.vertices[:, :2] > 1e-12) & (sheet.vertices[:, :2] < 1.0 - 1e-12), axis=1)
    assert inside.sum() == 9
    np.testing.assert_array_equal(flat_interior(np.asarray(sheet.faces), np.asarray(sheet.face_normals)), inside)
    sphere = trimesh.creation.icosphere(subdivisions=3)
    assert not flat_interior(np.asarray(sphere.faces), np.asarray(sphere.face_normals)).any()


def test_a_large_mesh_builds_its_hull_from_the_thinned_corners(monkeypatch: pytest.MonkeyPatch) -> None:
    """Past :data:`HULL_THINNING` corners, the object's hull is built without the flat-star corners: for a
    subdivided box (thinning forced on) the same 8 corners as without it."""
    import egws.closing.hull as hull

    box = trimesh.creation.box(extents=(0.04, 0.06, 0.1))
    for _ in range(3):
        box = box.subdivide()
    obj = load_object(box)
    full = ObjectCollision(obj).hull
    monkeypatch.setattr(hull, "HULL_THINNING", 0)
    thinned = ObjectCollision(obj).hull
    assert full is not None and thinned is not None
    points = [{tuple(np.round(h.point(i), 12)) for i in range(h.num_points)} for h in (full, thinned)]
    assert points[0] == points[1] and len(points[1]) == 8
