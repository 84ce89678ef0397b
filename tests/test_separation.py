"""The exact separation of a link and the object: closed-form projections, polished witnesses, rounded edges."""

from __future__ import annotations

import coal
import numpy as np
import pytest
import trimesh

from egws.closing.separation import EDGE_RADIUS, closest_on_shape, edge_inset, exact_separation


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def test_closest_points_of_the_shapes_in_closed_form() -> None:
    """Box of half sides (1, 2, 3) and (5, 0, 0): (1, 0, 0); shrunk by 0.5: (0.5, 0, 0). Cylinder r = 1, half length
    2, and (3, 4, 5): radial (3, 4) scaled to 1 -> (0.6, 0.8), z clipped to 2. Capsule r = 1 half length 2 and
    (0, 3, 5): the segment's end (0, 0, 2) moved by 1 toward the point -> (0, 1/sqrt(2), 2 + 1/sqrt(2)). Sphere
    r = 2 and (0, 0, 4): (0, 0, 2). A convex mesh has no closed form (None)."""
    box = coal.Box(2.0, 4.0, 6.0)
    np.testing.assert_allclose(closest_on_shape(box, np.array([5.0, 0.0, 0.0])), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(closest_on_shape(box, np.array([5.0, 0.0, 0.0]), 0.5), [0.5, 0.0, 0.0])
    cylinder = coal.Cylinder(1.0, 4.0)
    np.testing.assert_allclose(closest_on_shape(cylinder, np.array([3.0, 4.0, 5.0])), [0.6, 0.8, 2.0])
    h = 1.0 / np.sqrt(2.0)
    capsule = coal.Capsule(1.0, 4.0)
    np.testing.assert_allclose(closest_on_shape(capsule, np.array([0.0, 3.0, 5.0])), [0.0, h, 2.0 + h])
    np.testing.assert_allclose(closest_on_shape(coal.Sphere(2.0), np.array([0.0, 0.0, 4.0])), [0.0, 0.0, 2.0])
    assert closest_on_shape(coal.Sphere(2.0), np.zeros(3)) is None
    assert edge_inset(box) == EDGE_RADIUS and edge_inset(coal.Cylinder(0.001, 0.01)) == pytest.approx(5e-4)
    assert edge_inset(capsule) == 0.0


def _edge_projector(x: np.ndarray, _direction: np.ndarray, _bound: float) -> tuple[np.ndarray, np.ndarray | None]:
    """The closest point of the wedge y <= 0, z <= 0 (a box's edge along x, from -1 to 1 m) and its edge."""
    y, z = x[1], x[2]
    if y > 0.0 and z > 0.0:
        return np.array([x[0], 0.0, 0.0]), np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    if y > 0.0:
        return np.array([x[0], 0.0, z]), None
    return np.array([x[0], y, 0.0]), None


def _cylinder_pose(axis_angle: float, centre: np.ndarray) -> np.ndarray:
    """A cylinder's pose (4, 4): its axis turned from z toward x by ``axis_angle`` [rad], its centre at ``centre``."""
    c, s = np.cos(axis_angle), np.sin(axis_angle)
    M = np.eye(4)
    M[:3, :3] = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    M[:3, 3] = centre
    return M


def test_a_cylinder_over_an_edge_takes_its_own_radial_normal_from_a_wrong_witness() -> None:
    """A cylinder of radius 9.5 mm along the edge x (axis turned by 90 deg from z), its axis at 9.55 mm from the
    edge in the direction (0, 0.6, 0.8): the exact separation direction is (0, 0.6, 0.8), whatever point of the
    edge coal's witness gives (here 3 mm beside the true one, as a witness along a flat direction can be) and
    with the 1 mm rounding (the core is concentric)."""
    r, gap = 9.5e-3, 5e-5
    direction = np.array([0.0, 0.6, 0.8])
    M = _cylinder_pose(np.pi / 2, (r + gap) * direction)
    for witness in (np.zeros(3), np.array([3e-3, 0.0, 0.0])):
        point, out = exact_separation(coal.Cylinder(r, 0.023), M, witness, direction, _edge_projector)
        np.testing.assert_allclose(_unit(out), direction, atol=1e-12)
        assert abs(point[1]) + abs(point[2]) == 0.0


def test_a_rim_over_an_edge_turns_its_normal_over_the_rounding_not_over_the_gap() -> None:
    """A cylinder standing on its rim over the edge x: moved by dx = 1 um along y, its rounded rim's normal turns
    by at most dx / (gap + rho) (rho = 1 mm), where the sharp rim's would turn by up to dx / gap, 20 times more."""
    r, gap = 9.5e-3, 5e-5
    tilt = np.radians(30.0)
    shape = coal.Cylinder(r, 0.023)

    def normal(dy: float) -> np.ndarray:
        # the rim's lowest point sits above the edge: the cylinder tilted about x, its rim point at (0, dy, gap')
        M = np.eye(4)
        c, s = np.cos(tilt), np.sin(tilt)
        M[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        rim = M[:3, :3] @ np.array([0.0, -r, -0.0115])
        M[:3, 3] = np.array([0.0, dy, gap]) - rim
        out = exact_separation(shape, M, np.zeros(3), np.array([0.0, 0.0, 1.0]), _edge_projector)
        assert out is not None
        return _unit(out[1])

    dx = 1e-6
    turn = float(np.linalg.norm(normal(dx) - normal(0.0)))
    assert 0.0 < turn <= dx / (gap + EDGE_RADIUS)


def test_a_fingertip_across_a_faceted_wall_finds_the_edge_it_lies_on() -> None:
    """A fingertip cylinder (r 9.5 mm, 23 mm long) lying across a 24-sided prism of radius 35 mm (a faceted cup
    wall), its axis along the wall's tangent 0.3 facet past a vertical edge and tilted by 0.02 or 0.2 rad, its core
    50 um + 1 mm from the wall: coal's witness is the point under the fingertip's end, whose face is not the one
    the fingertip's lowest point stands over. The pair's distance is the exact distance of the core to the wall,
    1e-15 m from an independent oracle (Brent's minimisation along every vertical edge: the core meets a convex
    wall on an edge or a face, and it lies across them here); the alternating rounds alone left it 1.3 to 1.4 mm
    too far (before the search over the faces and edges near)."""
    from scipy.optimize import minimize_scalar

    from egws.closing.separation import LocalProjection, project_onto
    from egws.closing.target import ObjectCollision
    from egws.mesh import load_object

    radius, sections, r, half = 0.035, 24, 9.5e-3, 0.0115
    target = ObjectCollision(load_object(trimesh.creation.cylinder(radius=radius, height=0.1, sections=sections)))
    shape, inset = coal.Cylinder(r, 2.0 * half), edge_inset(coal.Cylinder(r, 2.0 * half))
    phi = 2.0 * np.pi / sections * 0.3
    radial, tangent = np.array([np.cos(phi), np.sin(phi), 0.0]), np.array([-np.sin(phi), np.cos(phi), 0.0])
    vertices = np.asarray(target.obj.vertices)
    edges = np.unique(np.round(np.arctan2(vertices[:, 1], vertices[:, 0]), 12))
    for tilt in (0.02, 0.2):
        axis = np.cos(tilt) * tangent + np.sin(tilt) * np.array([0.0, 0.0, 1.0])
        M = np.eye(4)
        M[:3, :3] = np.column_stack([np.cross(axis, radial), radial, axis])
        M[:3, 3] = radial * (radius + 5e-5 + r)

        def distance(p: np.ndarray, M: np.ndarray = M) -> float:
            local = closest_on_shape(shape, M[:3, :3].T @ (p - M[:3, 3]), inset)
            return float(np.linalg.norm(M[:3, :3] @ local + M[:3, 3] - p))

        exact = min(
            minimize_scalar(
                lambda z, a=a: distance(np.array([radius * np.cos(a), radius * np.sin(a), z])),
                bounds=(-0.05, 0.05),
                method="bounded",
                options={"xatol": 1e-13},
            ).fun
            for a in edges
        )
        end = M[:3, :3] @ np.array([0.0, -r, half]) + M[:3, 3]
        witness, _ = project_onto(target, end, _unit(end), 0.01)
        project = LocalProjection(target, witness, 1e-4 + 4.0 * EDGE_RADIUS)
        point, out = exact_separation(shape, M, witness, _unit(witness), project)
        assert float(np.linalg.norm(out)) == pytest.approx(exact, abs=1e-15)
        assert distance(point) == pytest.approx(exact, abs=1e-15)


def test_an_edges_bound_lies_below_its_distance_to_the_core() -> None:
    """A unit sphere as the core (Pi(p) = p / |p|) and the segment from (2, -3, 0) to (2, 3, 0): the distance along
    it is |e(s)| - 1, least (1) at (2, 0, 0), which on_edge finds; the tangents at the ends (value sqrt(13) - 1,
    slopes -+18 / sqrt(13)) meet at s = 1/2 at sqrt(13) - 1 - 9 / sqrt(13) = 0.10685, the bound, below 1. A segment
    moving away from the core from its first end is bounded by that end's distance, exactly."""
    from egws.closing.features import edge_bound, on_edge

    def core(p: np.ndarray) -> np.ndarray:
        return p / np.linalg.norm(p)

    a, b = np.array([2.0, -3.0, 0.0]), np.array([2.0, 3.0, 0.0])
    np.testing.assert_allclose(on_edge(core, np.array([a, b])), [2.0, 0.0, 0.0], atol=1e-12)
    assert edge_bound(core, a, b) == pytest.approx(np.sqrt(13.0) - 1.0 - 9.0 / np.sqrt(13.0), rel=1e-12)
    away = np.array([2.0, 0.0, 0.0]), np.array([2.0, 3.0, 0.0])
    assert edge_bound(core, *away) == pytest.approx(1.0, rel=1e-15)
