"""Contact patches (egws.closing.patches, egws.closing.touch): links touching along a line or over a face."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import trimesh

from egws.analyzer import GraspAnalyzer
from egws.closing import ClosingScene, Grasp
from egws.closing.patches import (
    FULL_PATCH,
    SINGLE_POINT,
    convex_intersection,
    diameter,
    extreme_points,
    hull,
    shape_outline,
    slab_region,
)
from egws.hand import Hand, barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, case_pose

BOX_PINCH = next(c for c in CASES if c.object == "box" and c.grasp == "pinch" and c.contacts == "stable")
#: Length [m] of the Barrett fingertip cylinder (urdf/barrett_bh8.urdf, distal_tip_cylinder).
TIP_LENGTH = 0.023


@pytest.fixture(scope="module")
def hand() -> Hand:
    return barrett_hand(torque_limits=1.0)


@pytest.fixture(scope="module")
def box(hand: Hand) -> GraspAnalyzer:
    return GraspAnalyzer(hand, object_path("box"), friction=FRICTION, force_model="coupled")


@pytest.fixture(scope="module")
def pinch(box: GraspAnalyzer) -> Grasp:
    return box.close("pinch", case_pose(box, BOX_PINCH))


# ------------------------------------------------------------------------------------------ the geometry


def test_slab_of_a_tilted_box_is_the_cut_of_its_lowest_edge() -> None:
    """A cube of side 2 turned by 45 deg about x rests on its edge z = -sqrt(2) (y = 0); the slab of width
    w = 0.1 above it holds that edge's two corners and the four crossings at y = +-w of the faces meeting there."""
    outline = shape_outline(__import__("coal").Box(2.0, 2.0, 2.0))
    assert outline is not None and outline.vertices.shape == (8, 3) and outline.edges.shape == (12, 2)
    c = s = np.sqrt(0.5)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    region = slab_region(outline.vertices @ R.T, outline.edges, np.array([0.0, 0.0, 1.0]), 0.1)
    assert len(region) == 6
    np.testing.assert_allclose(np.sort(np.abs(region[:, 0])), 1.0)
    np.testing.assert_allclose(np.sort(np.abs(region[:, 1]))[2:], 0.1, atol=1e-12)
    assert np.all(region[:, 2] <= -np.sqrt(2.0) + 0.1 + 1e-12)


def test_extreme_points_of_a_face_a_strip_and_a_dot() -> None:
    """A 20 x 10 mm rectangle gives its four corners; a 20 x 3 mm strip (narrower than a fifth of its length) its
    two ends on the centre line; a 1.5 mm square one point; a 4 mm segment its ends pulled halfway to its centre
    (linear from one point at 2 mm to the full ends at 6 mm)."""
    t1, t2 = np.eye(3)[0], np.eye(3)[1]
    corners = np.array([[x, y, 0.0] for x in (0.0, 0.02) for y in (0.0, 0.01)])
    grid = np.vstack([corners, corners.mean(axis=0, keepdims=True)])
    face, phi = extreme_points(grid, t1, t2)
    assert phi == 1.0
    assert sorted(map(tuple, face.round(12) + 0.0)) == sorted(map(tuple, corners))
    ends, _ = extreme_points(corners * [1.0, 0.3, 1.0], t1, t2)
    np.testing.assert_allclose(sorted(ends[:, 0]), [0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(ends[:, 1], 0.0015, atol=1e-12)
    assert len(extreme_points(corners * 0.075, t1, t2)[0]) == 1
    short, phi = extreme_points(np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.0]]), t1, t2)
    assert phi == pytest.approx(0.5)
    np.testing.assert_allclose(sorted(short[:, 0]), [0.001, 0.003], atol=1e-12)
    assert SINGLE_POINT == 2e-3 and FULL_PATCH == 6e-3


def test_convex_intersection_of_two_squares() -> None:
    """[0, 2]^2 clipped by [1, 3] x [-1, 1] is the unit square [1, 2] x [0, 1]; disjoint squares give nothing."""
    a = hull(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]))
    b = hull(np.array([[1.0, -1.0], [3.0, -1.0], [3.0, 1.0], [1.0, 1.0]]))
    cut = convex_intersection(a, b)
    assert sorted(map(tuple, cut.round(12))) == [(1.0, 0.0), (1.0, 1.0), (2.0, 0.0), (2.0, 1.0)]
    assert len(convex_intersection(a, b + 5.0)) == 0


@pytest.mark.parametrize("jitter", [1e-18, -1e-17])
def test_a_hull_of_many_points_turns_left_at_every_corner(jitter: float) -> None:
    """A face's 35 grid points with its lower row again ``jitter`` [m] off (a face a rounding apart across a tilted
    plane): Qhull's joggled vertex order turns clockwise at those near-duplicates; the hull is the 6 x 4 cm
    rectangle's four corners, counter-clockwise, and clips a square inside it to itself (not to nothing)."""
    x, y = np.meshgrid(np.linspace(-0.03, 0.03, 7), np.linspace(0.0, 0.04, 5))
    grid = np.column_stack([x.ravel(), y.ravel()])
    points = np.vstack([grid, grid[grid[:, 1] == 0.0] + [0.0, jitter]])
    corners = hull(points)
    edges = np.roll(corners, -1, axis=0) - corners
    following = np.roll(edges, -1, axis=0)
    assert np.all(edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0] > 0.0)
    assert sorted(map(tuple, corners.round(12))) == [(-0.03, 0.0), (-0.03, 0.04), (0.03, 0.0), (0.03, 0.04)]
    inside = hull(np.array([[-0.01, 0.01], [0.01, 0.01], [0.01, 0.03], [-0.01, 0.03]]))
    np.testing.assert_array_equal(convex_intersection(inside, corners), inside)


def test_diameter_of_a_rectangle_is_its_diagonal() -> None:
    """A 3 x 4 rectangle's two farthest points are opposite corners, 5 apart; one point has diameter 0."""
    corners = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0]])
    assert diameter(corners) == 5.0 and diameter(corners[:1]) == 0.0


# ------------------------------------------------------------------------------------------ patches of closings


def test_fingertips_on_the_box_touch_along_a_line(pinch: Grasp) -> None:
    """Each fingertip cylinder of the box pinch lies along a face: two contacts at its ends, 23 mm apart (as
    MuJoCo finds with the link geometry), on the face, with the face's normal; the closest point lies between."""
    assert len(pinch.contacts) == 3
    for closest in pinch.contacts:
        ends = [c for c in pinch.patches if c.link == closest.link]
        assert len(ends) == 2 and all(c.finger == closest.finger for c in ends)
        assert np.linalg.norm(ends[0].position - ends[1].position) == pytest.approx(TIP_LENGTH, abs=5e-4)
        for c in ends:
            # the physical model's normals are the separation directions (docs/closing.md): the face's to 1e-9
            np.testing.assert_allclose(c.normal, closest.normal, rtol=0.0, atol=1e-9)
            face = np.round(closest.normal)  # the box's faces are axis-aligned
            assert float((c.position - closest.position) @ face) == pytest.approx(0.0, abs=1e-12)
        a, b = ends[0].position, ends[1].position
        t = float((closest.position - a) @ (b - a) / ((b - a) @ (b - a)))
        assert -1e-6 <= t <= 1 + 1e-6
        assert np.linalg.norm(a + t * (b - a) - closest.position) < 2e-3  # within the strip of the tip


def test_a_fingertip_beyond_the_edge_touches_only_over_the_box(box: GraspAnalyzer) -> None:
    """Palm 25 mm toward +x: the F1 and F2 tips reach past the box's x = 0.03 edge; their patches end there."""
    grasp = box.close("pinch", box.scene.approach_pose("pinch", (0, 0, -1), BOX_PINCH.roll, (0.025, 0.0, 0.0)))
    for link in ("f1_distal_link", "f2_distal_link"):
        xs = [float(c.position[0]) for c in grasp.patches if c.link == link]
        assert len(xs) >= 2
        assert max(xs) == pytest.approx(0.03, abs=1e-9)
        assert max(xs) - min(xs) < TIP_LENGTH - 5e-3


def test_a_point_touch_stays_one_contact(hand: Hand) -> None:
    """The spherical grasp of the cylinder: F1 and F3 touch the curved side with a tilted tip, a point; and the
    palm, whose bound is per contact, keeps its one point on a small cube."""
    from egws.closing import hand_pose

    scene = ClosingScene(hand, object_path("cylinder"))
    grasp = scene.close("spherical", scene.approach_pose("spherical", (0, 0, -1)))
    for closest in grasp.contacts:
        patch = [c for c in grasp.patches if c.link == closest.link]
        if closest.finger in ("f1", "f3"):
            assert patch == [closest]
        assert max(np.linalg.norm(a.position - b.position) for a in patch for b in patch) < FULL_PATCH
    cube = ClosingScene(hand, trimesh.creation.box(extents=(0.006, 0.006, 0.006)))
    palm = cube.close("pinch", hand_pose((0.0, -0.0155, 0.00305), (0, 0, -1)))
    assert palm.patches == palm.contacts and len(palm.contacts) == 1


def test_a_small_link_region_is_a_point_touch_before_any_clipping(hand: Hand, monkeypatch: pytest.MonkeyPatch) -> None:
    """A link region of a diameter below POINT_REGION returns a point touch before the object's slab is taken and
    clipped; spherical closings of the cylinder and the cup from six directions each, where it happens for some
    links, give the same patch contacts bit for bit with the shortcut disabled (POINT_REGION = 0)."""
    import egws.closing.touch as touch

    scenes = [ClosingScene(hand, object_path(name)) for name in ("cylinder", "cup")]
    directions = [
        (np.cos(a) * np.sin(b), np.sin(a) * np.sin(b), -np.cos(b)) for a in (0.0, 2.0) for b in (0.0, 0.6, 1.2)
    ]
    poses = [(scene, scene.approach_pose("spherical", d)) for scene in scenes for d in directions]

    def patches() -> list[tuple[str, int, bytes, bytes, float]]:
        return [
            (c.link, c.facet, c.position.tobytes(), c.normal.tobytes(), c.distance)
            for scene, pose in poses
            for c in scene.close("spherical", pose).patches
        ]

    small: list[bool] = []

    def recorded(points: np.ndarray) -> float:
        d = diameter(points)
        small.append(d < touch.POINT_REGION)
        return d

    monkeypatch.setattr(touch, "diameter", recorded)
    fast = patches()
    assert any(small) and not all(small)
    monkeypatch.setattr(touch, "POINT_REGION", 0.0)
    assert patches() == fast


def test_the_coupled_model_evaluates_patches_the_paper_model_points(
    hand: Hand, box: GraspAnalyzer, pinch: Grasp
) -> None:
    """Under the coupled model the patch contacts share the finger's torques; the paper model's per-contact bound
    (eq. 4) would give each end the whole torque, so it keeps one closest point per link unless asked."""
    assert len(box.evaluate(pinch).contacts) == len(pinch.patches) == 6
    paper = GraspAnalyzer(hand, box.object, friction=FRICTION, force_model="paper")
    assert [c.link for c in paper.evaluate(pinch).contacts] == list(pinch.links)
    asked = GraspAnalyzer(hand, box.object, friction=FRICTION, force_model="paper", patches=True)
    assert len(asked.evaluate(pinch).contacts) == 6
    back = pickle.loads(pickle.dumps(pinch))
    assert back == pinch and back.patches == pinch.patches


def test_box_pinch_sweep_is_continuous(hand: Hand, box: GraspAnalyzer) -> None:
    """The palm of the box pinch moved in 0.25 mm steps over +-3 mm along x and along y: the coupled Q changes
    by at most 5 % per step with patches; with one closest point per link it changes by more than twice that
    (124 % per step measured on 2026-12-23 with the exact separation of the rounded links, 23 % before it, 56 %
    with the hard closing: a flat fingertip's one point sits at the middle of its line or at an end), which this
    test also checks, so that it can fail; the patch steps measured: 0.6 % along x, 0.3 % along y."""
    pose = case_pose(box, BOX_PINCH)
    points = GraspAnalyzer(hand, box.object, friction=FRICTION, force_model="coupled", patches=False)
    for axis in (0, 1):
        q, q_points = [], []
        for shift in np.arange(-12, 13) * 0.25e-3:
            moved = pose.copy()
            moved[axis, 3] += shift
            grasp = box.close("pinch", moved)
            q.append(box.evaluate(grasp).q)
            if axis == 0:
                q_points.append(points.evaluate(grasp).q)
        steps = np.abs(np.diff(q)) / np.minimum(q[:-1], q[1:])
        assert min(q) > 0.0 and float(np.max(steps)) <= 0.05, (axis, np.round(q, 4))
        if axis == 0:
            assert float(np.max(np.abs(np.diff(q_points)) / np.minimum(q_points[:-1], q_points[1:]))) > 0.1


def test_links_near_the_object_are_kept_clear_and_listed(box: GraspAnalyzer, pinch: Grasp) -> None:
    """After approach_pose the Barrett knuckles sit at its 1 mm clearance above the box top, ten contact
    tolerances away: not contacts (no load in Q), listed in near_links with their gap; egws simulate reports the
    same links as touching or within its break distance (2 mm = DEFAULT_NEAR) that egws did not count."""
    from egws.closing import DEFAULT_CLEARANCE, DEFAULT_NEAR, DEFAULT_TOLERANCE

    knuckles = {f"f{k}_knuckle" for k in (1, 2, 3)}
    assert set(pinch.near_links) == knuckles and not knuckles & set(pinch.links)
    for gap in pinch.near_links.values():
        assert gap == pytest.approx(DEFAULT_CLEARANCE, abs=1e-9) and gap > 10 * DEFAULT_TOLERANCE - 1e-12
    gaps = box.scene.link_distances(pinch.q, pinch.palm_pose)
    expected = {link for link, d in gaps.items() if DEFAULT_TOLERANCE < d <= DEFAULT_NEAR} - set(pinch.links)
    assert set(pinch.near_links) == expected
    pytest.importorskip("mujoco")
    from egws.simulate import simulate
    from egws.simulate.settings import SimSettings

    assert SimSettings().break_distance == DEFAULT_NEAR
    report = simulate(box, pinch, loads="none")
    assert {link for link, _ in report.unexpected} == set(pinch.near_links)
