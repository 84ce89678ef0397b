"""Tests of egws.closing: palm poses, preshapes, the closing simulation and the contacts it finds."""

from __future__ import annotations

import math
import pickle
import re
from collections.abc import Callable
from pathlib import Path
from types import MappingProxyType

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from egws.closing import (
    DEFAULT_TOLERANCE,
    ClosingScene,
    FingerClosing,
    Grasp,
    Preshape,
    barrett_preshape,
    check_pose,
    close_grasp,
    flexion_preshape,
    hand_pose,
    object_key,
    preshape_names,
    standoff_pose,
)
from egws.contacts import Contact
from egws.exceptions import InvalidInput
from egws.hand import BARRETT_DISTAL_RATIO, Hand
from egws.mesh import load_object
from egws.objects import CUP_RADIUS, SECTIONS, object_path

REPO = Path(__file__).resolve().parents[1]
TOL = DEFAULT_TOLERANCE
DOWN = (0.0, 0.0, -1.0)  # approach from +z: the palm is above the object and moves down


@pytest.fixture(scope="module")
def scenes(barrett: Hand) -> dict[str, ClosingScene]:
    return {name: ClosingScene(barrett, object_path(name)) for name in ("box", "cylinder", "cup")}


# ------------------------------------------------------------------------------------------ independent checks


def coal_link_distances(hand: Hand, scene: ClosingScene, grasp: Grasp) -> dict[str, float]:
    """Signed distance of every link to the object, placed from ``grasp.base_pose`` and ``hand.forward``."""
    obj = scene.obj
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(obj.faces), len(obj.vertices))
    bvh.addVertices(np.asarray(obj.vertices))
    bvh.addTriangles(np.asarray(obj.faces))
    bvh.endModel()
    hand.forward(grasp.q)
    base = pin.SE3(np.array(grasp.base_pose))
    out: dict[str, float] = {}
    for k, g in enumerate(hand.geometry.geometryObjects):
        res = coal.DistanceResult()
        d = coal.distance(
            bvh, pin.SE3.Identity(), g.geometry, base * hand.geometry_data.oMg[k], coal.DistanceRequest(), res
        )
        link = hand.model.frames[g.parentFrame].name
        out[link] = min(out.get(link, math.inf), d)
    return out


def sampled_depth(hand: Hand, scene: ClosingScene, grasp: Grasp) -> float:
    """Deepest point of the hand's primitive surfaces inside the object (trimesh signed distance, > 0 inside)."""
    hand.forward(grasp.q)
    points = []
    for k, g in enumerate(hand.geometry.geometryObjects):
        shape = g.geometry
        if isinstance(shape, coal.Box):
            prim = trimesh.creation.box(extents=2.0 * np.asarray(shape.halfSide)).subdivide().subdivide()
        elif isinstance(shape, coal.Cylinder):
            prim = trimesh.creation.cylinder(radius=shape.radius, height=2.0 * shape.halfLength, sections=24)
            prim = prim.subdivide()
        elif isinstance(shape, coal.Sphere):
            prim = trimesh.creation.icosphere(subdivisions=2, radius=shape.radius)
        else:
            raise AssertionError(f"unexpected collision shape {type(shape).__name__}")
        T = np.array(grasp.base_pose) @ hand.geometry_data.oMg[k].homogeneous
        points.append(prim.vertices @ T[:3, :3].T + T[:3, 3])
    mesh = scene.obj.to_trimesh()
    return float(np.max(trimesh.proximity.signed_distance(mesh, np.vstack(points))))


def check_grasp(hand: Hand, scene: ClosingScene, grasp: Grasp, *, sample: bool = False) -> None:
    """Contacts on the surface and on their facet, inward facet normals, no penetration, joints in limits."""
    obj = scene.obj
    mesh = obj.to_trimesh()
    assert grasp.contacts
    points = np.array([c.position for c in grasp.contacts])
    _, gap, _ = trimesh.proximity.closest_point(mesh, points)
    assert np.all(gap < 1e-6)
    for c in grasp.contacts:
        on_facet = trimesh.triangles.closest_point(np.asarray(obj.vertices)[obj.faces[c.facet]][None], c.position[None])
        assert np.linalg.norm(on_facet[0] - c.position) < 1e-9
        assert float(c.normal @ obj.normals[c.facet]) == pytest.approx(-1.0, abs=1e-12)
        assert -TOL <= c.distance <= TOL
        owner = hand.finger_of(c.link)
        assert c.finger == (None if owner is None else owner.name)
    distances = coal_link_distances(hand, scene, grasp)
    assert min(distances.values()) > -TOL
    for c in grasp.contacts:
        assert distances[c.link] == pytest.approx(c.distance, abs=1e-9)
    if sample:
        assert sampled_depth(hand, scene, grasp) < TOL
    assert hand.joints_outside_limits(grasp.q) == ()
    assert grasp.joint_positions == hand.q_to_dict(grasp.q)


def check_barrett_coupling(grasp: Grasp, barrett: Hand) -> None:
    """distal >= proximal / 3 always; distal == proximal / 3 while the proximal link is free."""
    j = grasp.joint_positions
    upper = dict(zip(barrett.joint_names, barrett.q_upper, strict=True))
    for k in (1, 2, 3):
        prox, dist = j[f"f{k}_proximal"], j[f"f{k}_distal"]
        assert dist >= prox * BARRETT_DISTAL_RATIO - 1e-12
        proximal_free = f"f{k}_proximal_link" not in grasp.links and prox < upper[f"f{k}_proximal"]
        if proximal_free:
            assert dist == pytest.approx(prox * BARRETT_DISTAL_RATIO, abs=1e-12)


def close_and_check(
    scene: ClosingScene, preshape: str, approach: tuple[float, float, float], roll: float = 0.0, *, sample: bool = False
) -> Grasp:
    """Close the Barrett at :meth:`ClosingScene.approach_pose`, then run :func:`check_grasp` and the coupling check."""
    grasp = scene.close(preshape, scene.approach_pose(preshape, approach, roll))
    check_grasp(scene.hand, scene, grasp, sample=sample)
    check_barrett_coupling(grasp, scene.hand)
    return grasp


# ------------------------------------------------------------------------------------------ poses


def test_hand_pose_conventions() -> None:
    T = hand_pose((0.1, 0.2, 0.3), (0.0, 0.0, -2.0))
    np.testing.assert_allclose(T[:3, :3], [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], (0.1, 0.2, 0.3))
    side = hand_pose((0, 0, 0), (-1.0, 0.0, 0.0))
    np.testing.assert_allclose(side[:3, :3], [[0, 0, -1], [1, 0, 0], [0, -1, 0]], atol=1e-15)
    rolled = hand_pose((0, 0, 0), DOWN, math.pi / 2)
    np.testing.assert_allclose(rolled[:3, 0], T[:3, 1], atol=1e-15)  # x turns onto the former y
    np.testing.assert_allclose(rolled[:3, 2], T[:3, 2])
    rng = np.random.default_rng(3)
    for _ in range(20):
        P = hand_pose(rng.normal(size=3), rng.normal(size=3), rng.uniform(-4, 4))
        check_pose(P)
    assert not T.flags.writeable


def test_standoff_pose_places_palm_plane_off_the_support() -> None:
    """Box 0.06 x 0.06 x 0.10 centred: from +z the support is h = 0.05, so the palm sits at z = 0.05 + s."""
    box = load_object(object_path("box"))
    T = standoff_pose(box, DOWN, standoff=0.02)
    np.testing.assert_allclose(T[:3, 3], (0.0, 0.0, 0.07), atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], DOWN)
    side = standoff_pose(box, (0.0, -1.0, 0.0), standoff=0.0)
    np.testing.assert_allclose(side[:3, 3], (0.0, 0.03, 0.0), atol=1e-12)


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.eye(3), "shape (3, 3)"),
        (np.where(np.eye(4) == 1, np.nan, 0.0), "finite"),
        (np.vstack([np.eye(4)[:3], [0.0, 0.0, 1.0, 1.0]]), "last row"),
        (np.diag([1.0, 2.0, 1.0, 1.0]), "not orthonormal"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "determinant -1"),
    ],
)
def test_bad_pose_rejected(scenes: dict[str, ClosingScene], matrix: np.ndarray, message: str) -> None:
    with pytest.raises(InvalidInput, match=re.escape(message)):
        scenes["box"].close("pinch", matrix)


def test_bad_pose_arguments() -> None:
    with pytest.raises(InvalidInput, match="non-zero"):
        hand_pose((0, 0, 0), (0, 0, 0))
    with pytest.raises(InvalidInput, match=re.escape("shape (3,)")):
        hand_pose((0, 0), DOWN)
    with pytest.raises(InvalidInput, match="roll must be finite"):
        hand_pose((0, 0, 0), DOWN, math.inf)


# ------------------------------------------------------------------------------------------ preshapes


def test_unknown_preshape_lists_valid_names(scenes: dict[str, ClosingScene]) -> None:
    pose = standoff_pose(scenes["box"].obj, DOWN)
    with pytest.raises(InvalidInput, match="valid names: pinch, spherical, cylindrical, flexion"):
        scenes["box"].close("power", pose)
    assert preshape_names() == ("pinch", "spherical", "cylindrical", "flexion", "close")
    with pytest.raises(InvalidInput, match="unknown Barrett preshape"):
        barrett_preshape("flexion")


def test_barrett_preshapes_match_hand_constants(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    spreads = {"pinch": math.pi / 2, "spherical": math.pi / 3, "cylindrical": 0.0}
    for name, spread in spreads.items():
        shape = barrett_preshape(name)
        assert shape.spread == spread
        q0 = barrett.q_to_dict(scenes["box"].start_configuration(name))
        assert q0["f1_spread"] == q0["f2_spread"] == spread
        assert all(q0[j] == 0.0 for j in q0 if not j.endswith("spread"))
        closing = {c.finger: c for c in shape.closing}
        assert set(closing) == {"f1", "f2", "f3"}
        assert closing["f1"].rates == (1.0, BARRETT_DISTAL_RATIO)


def test_preshape_validation(scenes: dict[str, ClosingScene], allegro: Hand) -> None:
    pose = standoff_pose(scenes["box"].obj, DOWN)
    with pytest.raises(InvalidInput, match="does not fit hand"):
        ClosingScene(allegro, object_path("box")).close(barrett_preshape("pinch"), pose)
    too_far = Preshape("x", None, {"f1_spread": 4.0}, ())
    with pytest.raises(InvalidInput, match="outside the joint limits"):
        scenes["box"].close(too_far, pose)
    wrong_joint = Preshape("x", None, {}, (FingerClosing("f1", ("f2_proximal",), (1.0,)),))
    with pytest.raises(InvalidInput, match="not a joint of finger 'f1'"):
        scenes["box"].close(wrong_joint, pose)
    with pytest.raises(InvalidInput, match="lacks; fingers: f1, f2, f3"):
        scenes["box"].close(Preshape("x", None, {}, (FingerClosing("f9", ("a",), (1.0,)),)), pose)
    with pytest.raises(InvalidInput, match="one rate per joint"):
        FingerClosing("f1", ("f1_proximal", "f1_distal"), (1.0,))
    with pytest.raises(InvalidInput, match="non-zero"):
        FingerClosing("f1", ("f1_proximal",), (0.0,))


# ------------------------------------------------------------------------------------------ closing


def test_box_pinch_from_above(scenes: dict[str, ClosingScene]) -> None:
    """Pinch (t_shape, 90 deg): palm above the box, approach -z; F1 (palm -x) and F2 (+x) squeeze x = -+0.03,
    F3 closes across them onto the -y face."""
    grasp = close_and_check(scenes["box"], "pinch", DOWN, sample=True)
    assert grasp.reason is None
    assert grasp.fingers_in_contact == ("f1", "f2", "f3")
    assert dict(grasp.finger_stops) == {"f1": "contact", "f2": "contact", "f3": "contact"}
    by_finger = {c.finger: c for c in grasp.contacts}
    assert by_finger["f1"].position[0] == pytest.approx(-0.03, abs=1e-9)
    np.testing.assert_allclose(by_finger["f1"].normal, (1.0, 0.0, 0.0), atol=1e-12)
    assert by_finger["f2"].position[0] == pytest.approx(0.03, abs=1e-9)
    np.testing.assert_allclose(by_finger["f2"].normal, (-1.0, 0.0, 0.0), atol=1e-12)
    assert by_finger["f3"].position[1] == pytest.approx(-0.03, abs=1e-9)
    np.testing.assert_allclose(by_finger["f3"].normal, (0.0, 1.0, 0.0), atol=1e-12)
    assert grasp.preshape == "pinch"
    np.testing.assert_array_equal(grasp.palm_pose, scenes["box"].approach_pose("pinch", DOWN))


@pytest.mark.parametrize(
    ("name", "preshape", "approach", "roll"),
    [
        ("cylinder", "spherical", DOWN, 0.0),
        # approach -x, roll 90 deg: palm y = -world y, so the fingers wrap around the upright cylinder
        ("cylinder", "cylindrical", (-1.0, 0.0, 0.0), math.pi / 2),
        ("cup", "spherical", DOWN, 0.0),
    ],
)
def test_three_fingers_on_the_side(
    scenes: dict[str, ClosingScene], name: str, preshape: str, approach: tuple[float, float, float], roll: float
) -> None:
    """Every finger touches the curved side (the cup: its outer wall), pushing horizontally toward the axis."""
    grasp = close_and_check(scenes[name], preshape, approach, roll, sample=name == "cup")
    assert grasp.reason is None
    assert set(grasp.fingers_in_contact) == {"f1", "f2", "f3"}
    for c in grasp.contacts:
        assert abs(c.normal[2]) < 1e-9
        assert float(c.normal[:2] @ -c.position[:2]) > 0.0
        if name == "cup":  # between the facet chords and the outer radius
            radius = float(np.hypot(*c.position[:2]))
            assert CUP_RADIUS * math.cos(math.pi / SECTIONS) - 1e-9 <= radius <= CUP_RADIUS + 1e-9


def test_torque_switch_distal_keeps_closing(scenes: dict[str, ClosingScene]) -> None:
    """Palm against the box's +x face: the proximal links touch first, then the distal joints close alone."""
    grasp = close_and_check(scenes["box"], "cylindrical", (-1.0, 0.0, 0.0), sample=True)
    for k in (1, 2, 3):
        assert f"f{k}_proximal_link" in grasp.links
        assert f"f{k}_distal_link" in grasp.links
        assert grasp.joint_positions[f"f{k}_distal"] > grasp.joint_positions[f"f{k}_proximal"] / 3 + 0.05


def test_tighter_tolerance_and_smaller_step(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["box"]
    pose = scene.approach_pose("pinch", DOWN)
    grasp = scene.close("pinch", pose, step=math.radians(0.1), tolerance=1e-6)
    assert all(0.0 < c.distance <= 1e-6 for c in grasp.contacts)
    coarse = scene.close("pinch", pose)
    np.testing.assert_allclose(grasp.q, coarse.q, atol=2e-3)


def test_far_pose_reports_no_contact(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    """Without the hand's own collisions the fingers close to their limits (through each other, see
    test_fingers_closing_on_nothing_stop_at_each_other)."""
    scene = ClosingScene(barrett, scenes["box"].obj, self_collision=False)
    grasp = scene.close("spherical", hand_pose((0.0, 0.0, 1.0), DOWN))
    assert grasp.contacts == ()
    assert grasp.reason == "no contact: the hand closed on nothing"
    assert set(grasp.finger_stops.values()) == {"joint limits"}
    j = grasp.joint_positions
    assert j["f1_proximal"] == pytest.approx(math.radians(140))
    assert j["f1_distal"] == pytest.approx(math.radians(48))  # past 140/3 deg: the distal closed alone at the end
    assert scenes["box"].close("spherical", hand_pose((0.0, 0.0, 1.0), DOWN)).contacts == ()


def hand_pair_distances(hand: Hand, q: np.ndarray) -> dict[tuple[str, str], float]:
    """Smallest coal distance between every two links of the hand at ``q`` (hand.forward, its own geometry)."""
    hand.forward(q)
    geoms = hand.geometry.geometryObjects
    oMg = hand.geometry_data.oMg
    out: dict[tuple[str, str], float] = {}
    for a in range(len(geoms)):
        for b in range(a + 1, len(geoms)):
            la, lb = (hand.model.frames[geoms[k].parentFrame].name for k in (a, b))
            if la == lb:
                continue
            res = coal.DistanceResult()
            d = coal.distance(geoms[a].geometry, oMg[a], geoms[b].geometry, oMg[b], coal.DistanceRequest(), res)
            out[(la, lb)] = min(out.get((la, lb), math.inf), d)
    return out


@pytest.mark.parametrize("preshape", ["spherical", "pinch"])
def test_fingers_closing_on_nothing_stop_at_each_other(
    scenes: dict[str, ClosingScene], barrett: Hand, preshape: str
) -> None:
    """Closing on nothing, the Barrett fingers meet (each other and F3's knuckle) before their limits: with the
    hand's own collisions every finger stops "hand", and no two links that were apart in the preshape intersect
    (each finger's last link within the tolerance of another part); without them, links pass through each
    other and through the palm by up to centimetres."""
    scene = scenes["box"]
    pose = hand_pose((0.0, 0.0, 1.0), DOWN)
    start = hand_pair_distances(barrett, scene.start_configuration(preshape))
    grasp = scene.close(preshape, pose)
    assert dict(grasp.finger_stops) == {"f1": "hand", "f2": "hand", "f3": "hand"}
    end = hand_pair_distances(barrett, grasp.q)
    apart = [pair for pair, d in start.items() if d > 0.0]
    assert min(end[pair] for pair in apart) > 0.0
    for finger in ("f1", "f2", "f3"):
        assert min(d for pair, d in end.items() if pair in apart and f"{finger}_distal_link" in pair) <= TOL
    through = ClosingScene(barrett, scene.obj, self_collision=False).close(preshape, pose)
    crossed = hand_pair_distances(barrett, through.q)
    assert min(crossed[pair] for pair in apart) < -5e-3
    assert crossed[("bh_base_link", "f1_distal_link")] < 0.0  # F1's tip inside the palm


def test_shipped_grasps_do_not_meet_the_hand(barrett: Hand) -> None:
    """The reproduce grasps: no finger meets another part of the hand, so the closing (q, contacts, patches,
    stops) is bit for bit the closing without the hand's own collisions; only the evaluations count differs."""
    import dataclasses

    from egws.analyzer import GraspAnalyzer
    from egws.reproduce import CASES, case_pose

    for case in CASES:
        scene = ClosingScene(barrett, object_path(case.object))
        pose = case_pose(GraspAnalyzer(barrett, scene.obj), case)
        swept = scene.close(case.grasp, pose)
        scene.self_collision = False
        plain = scene.close(case.grasp, pose)
        assert "hand" not in swept.finger_stops.values()
        assert swept == dataclasses.replace(plain, evaluations=swept.evaluations)
        assert swept.evaluations >= plain.evaluations


def test_palm_contact(barrett: Hand) -> None:
    """A 6 mm cube 0.05 mm in front of the palm plate, in the gap between the knuckles: the palm touches."""
    scene = ClosingScene(barrett, trimesh.creation.box(extents=(0.006, 0.006, 0.006)))
    grasp = scene.close("pinch", hand_pose((0.0, -0.0155, 0.00305), DOWN))
    assert grasp.links == ("bh_base_link",)
    (palm,) = grasp.contacts
    assert palm.finger is None
    assert palm.distance == pytest.approx(5e-5, abs=1e-9)
    np.testing.assert_allclose(palm.normal, (0.0, 0.0, -1.0), atol=1e-12)
    assert grasp.reason is not None and "one body only (palm)" in grasp.reason
    check_grasp(barrett, scene, grasp)


def test_links_touching_at_the_start_are_contacts(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["box"]
    grasp = scene.close("pinch", scene.approach_pose("pinch", DOWN, clearance=TOL / 2))
    knuckles = [c for c in grasp.contacts if c.link.endswith("_knuckle")]
    assert knuckles
    for c in knuckles:
        assert c.distance == pytest.approx(TOL / 2, abs=1e-7)
        np.testing.assert_allclose(c.normal, (0.0, 0.0, -1.0), atol=1e-12)
    check_grasp(barrett, scene, grasp)


def test_approach_pose_clearance(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["cup"]
    for clearance in (1e-3, 5e-3):
        pose = scene.approach_pose("spherical", DOWN, clearance=clearance)
        gaps = scene.link_distances(scene.start_configuration("spherical"), pose)
        assert min(gaps.values()) == pytest.approx(clearance, abs=1e-6)
        np.testing.assert_allclose(pose[:2, 3], 0.0, atol=1e-12)


def test_start_intersection_is_rejected(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["box"]
    with pytest.raises(InvalidInput, match="intersects the object at the start pose"):
        scene.close("pinch", hand_pose((0.0, 0.0, 0.04), DOWN))
    big = ClosingScene(barrett, trimesh.creation.box(extents=(2.0, 2.0, 2.0)))
    with pytest.raises(InvalidInput, match="inside the object"):
        big.close("pinch", hand_pose((0.0, 0.0, 0.0), DOWN))
    # the distances kept from an approach serve a closing at that pose only: not one shifted into the object
    pose = big.approach_pose("pinch", DOWN, offset=(0.0, 0.0, -1.5))
    with pytest.raises(InvalidInput, match="inside the object"):
        big.close("pinch", pose)
    pose = big.approach_pose("pinch", DOWN)
    big.close("pinch", pose)  # clear: the approach's own pose
    with pytest.raises(InvalidInput, match="inside the object"):
        big.close("pinch", hand_pose((0.0, 0.0, 0.0), DOWN))


def test_bad_closing_arguments(scenes: dict[str, ClosingScene]) -> None:
    pose = standoff_pose(scenes["box"].obj, DOWN)
    for kwargs, message in (
        ({"step": 0.0}, "must be > 0"),
        ({"tolerance": -1e-4}, "must be > 0"),
        ({"tolerance": math.nan}, "finite"),
        ({"max_steps": 0}, "max_steps"),
    ):
        with pytest.raises(InvalidInput, match=message):
            scenes["box"].close("pinch", pose, **kwargs)


def test_max_steps_sets_reason(scenes: dict[str, ClosingScene]) -> None:
    grasp = scenes["box"].close("spherical", hand_pose((0.0, 0.0, 1.0), DOWN), max_steps=1)
    assert set(grasp.finger_stops.values()) == {"max_steps"}
    assert grasp.reason is not None and "max_steps reached" in grasp.reason


def test_close_grasp_matches_scene(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["box"]
    pose = scene.approach_pose("spherical", DOWN)
    once = close_grasp(barrett, object_path("box"), "spherical", pose)
    again = scene.close(barrett_preshape("spherical"), pose)
    np.testing.assert_array_equal(once.q, again.q)
    assert once.links == again.links


def test_to_contacts(scenes: dict[str, ClosingScene]) -> None:
    scene = scenes["box"]
    grasp = scene.close("pinch", scene.approach_pose("pinch", DOWN))
    contacts = grasp.to_contacts(0.5, [4.0, 2.0, 3.0])
    assert all(isinstance(c, Contact) for c in contacts)
    assert [c.max_force for c in contacts] == [4.0, 2.0, 3.0]
    assert [c.link for c in contacts] == list(grasp.links)
    assert [(c.finger, c.facet, c.engagement) for c in contacts] == [
        (r.finger, r.facet, r.engagement) for r in grasp.contacts
    ]
    assert contacts[1] == grasp.contacts[1].to_contact(0.5, 2.0)  # the one way from a closing to a contact
    np.testing.assert_allclose(contacts[0].normal, grasp.contacts[0].normal)
    assert len(grasp.to_contacts(0.5, 1.0)) == 3
    with pytest.raises(InvalidInput, match=re.escape("one value per contact, shape (3,), got (2,)")):
        grasp.to_contacts(0.5, [1.0, 2.0])
    hand_point = grasp.hand_point(grasp.contacts[0])
    expected = np.linalg.solve(grasp.base_pose, np.append(grasp.contacts[0].position, 1.0))[:3]
    np.testing.assert_allclose(hand_point, expected, atol=1e-12)


# ------------------------------------------------------------------------------------------ other hands


def test_allegro_closes_on_the_box(allegro: Hand) -> None:
    """Hand-independent closing: the Allegro (palm normal +x of palm_link, fingers along its z) beside the box."""
    scene = ClosingScene(allegro, object_path("box"))
    preshape = flexion_preshape(allegro, start={"joint_12.0": 1.396})  # thumb opposed
    assert {c.finger: c.joints for c in preshape.closing}["link_15.0"] == ("joint_13.0", "joint_14.0", "joint_15.0")
    grasp = scene.close(preshape, hand_pose((-0.055, 0.0, -0.03), (0.0, 0.0, 1.0)))
    assert grasp.reason is None
    assert len(grasp.fingers_in_contact) >= 3
    assert "link_15.0" in grasp.fingers_in_contact  # the thumb
    check_grasp(allegro, scene, grasp)


# ------------------------------------------------------------------------------------------ docs


def test_docs_examples_run(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    text = (REPO / "docs" / "closing.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    monkeypatch.chdir(REPO)
    for block in blocks:
        exec(compile(block, "docs/closing.md", "exec"), {})
    assert "f1_distal_link" in capsys.readouterr().out


# ------------------------------------------------------------------------------------------ results


def test_grasp_carries_the_object_it_was_closed_on(scenes: dict[str, ClosingScene], barrett: Hand) -> None:
    scene = scenes["cup"]
    grasp = scene.close("spherical", scene.approach_pose("spherical", DOWN))
    assert grasp.object_key == scene.object_key == object_key(load_object(object_path("cup")))
    assert str(grasp.object_key) == "'cup' (1740 facets)" and len(grasp.object_key.digest) == 12
    assert scenes["box"].object_key != scene.object_key
    moved = load_object(object_path("cup")).to_trimesh()
    moved.apply_translation((0.0, 0.0, 1e-3))
    assert ClosingScene(barrett, moved).object_key.digest != scene.object_key.digest


def test_grasp_pickles_to_an_equal_read_only_value(scenes: dict[str, ClosingScene]) -> None:
    scene = scenes["box"]
    grasp = scene.close("pinch", scene.approach_pose("pinch", DOWN))
    back = pickle.loads(pickle.dumps(grasp))
    assert back == grasp
    assert not back.q.flags.writeable and not back.contacts[0].normal.flags.writeable
    assert back.finger_stops == grasp.finger_stops and isinstance(back.finger_stops, MappingProxyType)
    other = scene.close("spherical", scene.approach_pose("spherical", DOWN))
    assert other != grasp
    shape = pickle.loads(pickle.dumps(barrett_preshape("pinch")))
    assert shape == barrett_preshape("pinch")


def test_approach_pose_offset(scenes: dict[str, ClosingScene]) -> None:
    scene = scenes["box"]
    base = scene.approach_pose("pinch", DOWN, 0.3)
    moved = scene.approach_pose("pinch", DOWN, 0.3, (0.01, -0.02, 0.005))
    np.testing.assert_allclose(moved[:3, 3], base[:3, 3] + (0.01, -0.02, 0.005), atol=1e-15)
    np.testing.assert_array_equal(moved[:3, :3], base[:3, :3])
    assert not moved.flags.writeable
    with pytest.raises(InvalidInput, match=re.escape("offset must have shape (3,)")):
        scene.approach_pose("pinch", DOWN, 0.0, (1.0,))


def test_lazy_distances_close_exactly_like_the_reference(barrett: Hand, allegro: Hand) -> None:
    """The lazy closing skips distance queries that cannot change a decision: on seeded approach directions,
    rolls and settings, the approach poses, q, contacts, stops and evaluation counts equal those of evaluating
    every moving geometry at every step, bit for bit, with fewer queries."""
    rng = np.random.default_rng(11)
    cases = [(barrett, "cup", "spherical"), (barrett, "box", "pinch"), (barrett, "arbitrary", "cylindrical")]
    cases.append((allegro, "box", "power"))
    for hand, name, shape in cases:
        lazy = ClosingScene(hand, object_path(name))
        reference = ClosingScene(hand, lazy.obj, lazy_distances=False)
        for _ in range(3):
            approach = rng.normal(size=3)
            roll = rng.uniform(0.0, 2.0 * math.pi)
            pose = lazy.approach_pose(shape, approach, roll)
            np.testing.assert_array_equal(pose, reference.approach_pose(shape, approach, roll))
            tolerance, step = float(rng.choice([1e-4, 1e-6])), math.radians(rng.uniform(0.1, 1.0))
            once = lazy.close(shape, pose, tolerance=tolerance, step=step)
            assert once == reference.close(shape, pose, tolerance=tolerance, step=step)
    pose = lazy.approach_pose("power", (0.0, 0.0, 1.0))
    assert _queries(lazy, "power", pose) < _queries(reference, "power", pose)

    def approach(scene: ClosingScene) -> object:
        return scene.approach_pose("power", (0.3, -0.2, 1.0))

    assert _queries(lazy, "power", pose, approach) < _queries(reference, "power", pose, approach)
    box = ClosingScene(barrett, object_path("box"))
    nothing = hand_pose((0.0, 0.0, 1.0), DOWN)  # the fingers meet each other: the hand sweep decides the stops
    for shape in ("spherical", "pinch"):
        once = box.close(shape, nothing)
        assert set(once.finger_stops.values()) == {"hand"}
        assert once == ClosingScene(barrett, box.obj, lazy_distances=False).close(shape, nothing)


def _queries(
    scene: ClosingScene, preshape: str, pose: np.ndarray, run: Callable[[ClosingScene], object] | None = None
) -> int:
    """Geometry distance queries of one closing, or of ``run`` (the scene's queries are counted from here on)."""
    count = [0]
    distances = scene.collision.distances

    def counted(geoms: np.ndarray, q: np.ndarray, place: pin.SE3) -> np.ndarray:
        count[0] += len(geoms)
        return distances(geoms, q, place)

    scene.collision.distances = counted  # type: ignore[method-assign]
    if run is None:
        scene.close(preshape, pose)
    else:
        run(scene)
    return count[0]


def _without_floors(scene: ClosingScene, preshape: str) -> None:
    """Make the scene sweep every hand pair of ``preshape`` again (floors -inf), as before they were certified."""
    import dataclasses

    plan = scene._plan(preshape)
    fingers = tuple(dataclasses.replace(f, pair_floor=np.full(len(f.pairs), -np.inf)) for f in plan.fingers)
    scene._plans[plan.preshape.key()] = dataclasses.replace(plan, fingers=fingers)


@pytest.mark.parametrize(
    ("hand_name", "preshape"), [("barrett", "spherical"), ("barrett", "pinch"), ("allegro", "power")]
)
def test_pair_floors_bound_every_reachable_configuration(
    scenes: dict[str, ClosingScene], barrett: Hand, allegro: Hand, hand_name: str, preshape: str
) -> None:
    """Each hand pair's floor is below its distance at every configuration of the closing box (a seeded sample,
    corners included), and at least a fifth of the pairs are certified clear of the default tolerance."""
    hand = barrett if hand_name == "barrett" else allegro
    scene = scenes["box"] if hand is barrett else ClosingScene(allegro, scenes["box"].obj)
    plan = scene._plan(preshape)
    index = np.concatenate([f.q_index for f in plan.fingers])
    target = np.concatenate([f.target for f in plan.fingers])
    lo, hi = np.minimum(plan.q0[index], target), np.maximum(plan.q0[index], target)
    rng = np.random.default_rng(5)
    samples = np.vstack([rng.uniform(lo, hi, size=(300, len(index))), lo, hi])
    certified = 0
    for f in plan.fingers:
        least = np.full(len(f.pairs), np.inf)
        for values in samples:
            q = plan.q0.copy()
            q[index] = values
            least = np.minimum(least, scene.collision.pair_distances(f.pairs, q))
        assert np.all(f.pair_floor <= least)
        certified += int(np.count_nonzero(f.pair_floor > TOL))
    assert certified >= 0.2 * sum(len(f.pairs) for f in plan.fingers)


def test_pair_floors_leave_the_closings_unchanged(barrett: Hand) -> None:
    """Pairs whose floor clears the tolerance are not swept: seeded closings that meet no part of the hand equal
    those that sweep every pair, bit for bit, with fewer evaluations. Fingers that meet each other stop the same
    way, within the tolerance of the same state (the sweep's advancement visits other states on the way)."""
    import dataclasses

    rng = np.random.default_rng(3)
    for name, shape in [("cup", "spherical"), ("box", "pinch"), ("cylinder", "spherical")]:
        floors = ClosingScene(barrett, object_path(name))
        every = ClosingScene(barrett, floors.obj)
        _without_floors(every, shape)
        poses = [floors.approach_pose(shape, rng.normal(size=3), rng.uniform(0.0, 2.0 * math.pi)) for _ in range(5)]
        for pose in poses:
            once, reference = floors.close(shape, pose), every.close(shape, pose)
            assert "hand" not in once.finger_stops.values()
            assert once == dataclasses.replace(reference, evaluations=once.evaluations)
            assert once.evaluations <= reference.evaluations
        nothing = hand_pose((0.0, 0.0, 1.0), DOWN)  # far above: every finger stops at another part of the hand
        once, reference = floors.close(shape, nothing), every.close(shape, nothing)
        assert set(once.finger_stops.values()) == {"hand"}
        assert once.finger_stops == reference.finger_stops
        np.testing.assert_allclose(once.q, reference.q, atol=TOL / 0.05)  # tol over a 5 cm lever [rad]


@pytest.mark.parametrize("name", ["box", "cylinder", "cup", "arbitrary"])
def test_hull_bounds_are_below_the_distances(barrett: Hand, name: str) -> None:
    """The convex hull's bound of each geometry is below its distance to the object's facets: over seeded
    approaches and closings (links near, on and inside the cup's rim and handle), every geometry, every step."""
    scene = ClosingScene(barrett, object_path(name))
    collision = scene.collision
    rng = np.random.default_rng(17)
    checked = 0
    for _ in range(6):
        shape = str(rng.choice(["spherical", "pinch", "cylindrical"]))
        pose = scene.approach_pose(shape, rng.normal(size=3), rng.uniform(0.0, 2.0 * math.pi))
        grasp = scene.close(shape, pose)
        place = pin.SE3(np.asarray(grasp.base_pose)).inverse()
        start = scene.start_configuration(shape)
        for s in np.linspace(0.0, 1.2, 7):  # from the preshape to past the grasp: links pass into the object
            q = start + s * (np.asarray(grasp.q) - start)
            bounds = collision.hull_bounds(collision.every, q, place)
            distances = collision.distances(collision.every, q, place)
            assert np.all(bounds <= distances)
            checked += int(np.count_nonzero(bounds > -np.inf))
    assert checked > 0


def test_a_flat_object_has_no_hull_and_closes_like_the_reference(barrett: Hand) -> None:
    """A mesh that spans no volume has no convex hull to screen with: every bound is -inf, and the lazy closing
    still equals the reference that queries every geometry."""
    flat = trimesh.Trimesh(
        vertices=[[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]],
        faces=[[0, 1, 2], [0, 2, 3]],
    )
    with pytest.warns(Warning, match="not watertight"):
        lazy = ClosingScene(barrett, flat)
    assert lazy.collision.target.hull is None
    q = lazy.start_configuration("pinch")
    assert np.all(lazy.collision.hull_bounds(lazy.collision.every, q, pin.SE3.Identity()) == -np.inf)
    reference = ClosingScene(barrett, lazy.obj, lazy_distances=False)
    pose = lazy.approach_pose("pinch", DOWN)
    np.testing.assert_array_equal(pose, reference.approach_pose("pinch", DOWN))
    assert lazy.close("pinch", pose) == reference.close("pinch", pose)


@pytest.mark.parametrize("name", ["cup", "arbitrary"])
def test_advancement_steps_are_safe_and_far_steps_query_no_bvh(
    barrett: Hand, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    r"""Every conservative-advancement step of seeded closings is at most the one every exact distance gives,
    :math:`\min_g (d_g - \tau / 2) / v_g`, and equals the rule of :func:`egws.closing.steps.advancement`
    recomputed from scratch (the hull's ratio where it allows more than the nominal step, the exact one
    elsewhere); below the nominal step it is that exact minimum, with the position of its geometry (the first of
    equal ones); the steps the hull decides alone query no BVH distance."""
    from egws.closing import steps

    scene = ClosingScene(barrett, object_path(name))
    collision = scene.collision
    advancement = steps.advancement
    bvh_queries = [0]
    distance = collision.distance

    def counted(k: int, q: np.ndarray, place: pin.SE3) -> float:
        bvh_queries[0] += 1
        return distance(k, q, place)

    records: list[tuple[float, float, float, float, int]] = []
    nearest: list[tuple[int, int]] = []

    def checked(run, f, moving, rate, nominal, theta, q, d, exact, hulled):
        before = bvh_queries[0]
        step, position = advancement(run, f, moving, rate, nominal, theta, q, d, exact, hulled)
        used = bvh_queries[0] - before
        at = q.copy()
        at[f.q_index] = theta
        geoms = f.geoms[moving]
        half = 0.5 * run.tolerance
        exact_ratio = (collision.distances(geoms, at, run.place) - half) / rate
        hull_ratio = (collision.hull_bounds(geoms, at, run.place) - half) / rate
        rule = float(np.min(np.where(hull_ratio >= nominal, hull_ratio, exact_ratio)))
        records.append((step, float(exact_ratio.min()), rule, nominal, used))
        nearest.append((position, int(np.argmin(exact_ratio)) if step < nominal else -1))
        return step, position

    monkeypatch.setattr(collision, "distance", counted)
    monkeypatch.setattr(steps, "advancement", checked)
    rng = np.random.default_rng(23)
    for _ in range(4):
        shape = str(rng.choice(["spherical", "pinch", "cylindrical"]))
        scene.close(shape, scene.approach_pose(shape, rng.normal(size=3), rng.uniform(0.0, 2.0 * math.pi)))
    for step, exact_step, rule, nominal, _ in records:
        assert step <= exact_step
        if step >= nominal:  # the value itself sets the step
            assert step == rule
        else:  # near the object: the least exact ratio
            assert rule < nominal and step == exact_step
    far = [used for step, _, _, nominal, used in records if step >= nominal]
    assert len(far) > len(records) // 3 and far.count(0) > 0.8 * len(far)
    assert len(far) < len(records)
    assert all(position == first for position, first in nearest)


def test_point_velocity_is_the_derivative_of_the_moving_point(barrett: Hand, allegro: Hand) -> None:
    r"""The closing's point velocity equals a central difference of the point carried by its link's placement,
    :math:`(T(q + h r) - T(q - h r))\, T(q)^{-1} p / 2h` with the rates :math:`r` placed at the closing joints'
    positions, for points on every moved geometry of every finger, every preshape, at seeded configurations of
    the closing box: the Barrett's axis-aligned joints, the Allegro's unaligned ones and the Panda's prismatic
    jaws. The difference uses only forward kinematics (Pinocchio's frame placements), no Jacobian; its error is
    about :math:`h^2 |p''| \approx 10^{-12}` m plus rounding :math:`10^{-16} / h`."""
    from egws.hand.panda import panda_hand

    rng = np.random.default_rng(29)
    h = 1e-6
    for hand in (barrett, allegro, panda_hand()):
        scene = ClosingScene(hand, object_path("box"))
        collision = scene.collision
        for shape in hand.preshape_names:
            plan = scene._plan(shape)
            for f in plan.fingers:
                lo, hi = np.minimum(plan.q0[f.q_index], f.target), np.maximum(plan.q0[f.q_index], f.target)
                for row, k in enumerate(f.geoms.tolist()):
                    q = plan.q0.copy()
                    q[f.q_index] = rng.uniform(lo, hi)
                    point = rng.normal(size=3) * 0.05
                    rates = np.where(f.moves[row], f.rates, 0.0)
                    velocity = collision.point_velocity(k, q, point, f.columns, rates)
                    link = collision.link[k]
                    attached = np.linalg.solve(hand.frame_pose(link, q), np.append(point, 1.0))
                    ends = []
                    for sign in (1.0, -1.0):
                        moved = q.copy()
                        moved[f.q_index] += sign * h * rates
                        ends.append((hand.frame_pose(link, moved) @ attached)[:3])
                    np.testing.assert_allclose(velocity, (ends[0] - ends[1]) / (2.0 * h), rtol=0.0, atol=1e-8)


def test_first_order_steps_land_in_the_tolerance_band(barrett: Hand, monkeypatch: pytest.MonkeyPatch) -> None:
    """Near the object a step aims the nearest geometry at half the tolerance to first order: over seeded cup
    closings, fewer than one step in twenty overshoots into the object and is bisected, where nominal steps
    overshot in most contacts (the reference nominal step is checked to bisect, so that the test can fail)."""
    from egws.closing import roots, steps

    bisections = [0]
    bisect = roots._bisect

    def counted(*args):
        bisections[0] += 1
        return bisect(*args)

    monkeypatch.setattr(roots, "_bisect", counted)
    scene = ClosingScene(barrett, object_path("cup"))
    rng = np.random.default_rng(31)
    poses = [scene.approach_pose("spherical", rng.normal(size=3), rng.uniform(0.0, 2.0 * math.pi)) for _ in range(8)]
    touches = 0
    for pose in poses:
        touches += sum(stop == "contact" for stop in scene.close("spherical", pose).finger_stops.values())
    assert touches >= 8 and bisections[0] <= touches / 20
    bisections[0] = 0
    monkeypatch.setattr(steps, "first_order_step", lambda run, f, g, r, nominal, q: nominal)
    for pose in poses:
        scene.close("spherical", pose)
    assert bisections[0] >= touches / 2


def test_first_order_steps_bracket_the_target_gap(barrett: Hand, monkeypatch: pytest.MonkeyPatch) -> None:
    """With an engagement band (the physical model's closing), near the object a step aims the nearest geometry
    at a quarter of the tolerance to first order, past the target gap (half the tolerance), and the root-find
    stops it there: over seeded cup closings, fewer than one step in twenty overshoots into the object (and starts
    the root-find with bisections), where nominal steps overshot in most contacts (the reference nominal step is
    checked to, so that the test can fail); every root-find ends within 100 TOL.gap_root of the target, in a few
    evaluations."""
    from egws.closing import DEFAULT_ENGAGEMENT_BAND, roots, steps
    from egws.tolerances import TOL as TOLERANCES

    deep, used = [0], []
    root = roots._root

    def counted(run, f, moving, lo, hi, d_hi, d_lo, q):
        deep[0] += float(np.min(d_hi)) <= 0.0
        out = root(run, f, moving, lo, hi, d_hi, d_lo, q)
        # converged to TOL.gap_root, or the bracket closed at the distances' own resolution (measured up to 2.4e-11 m)
        assert abs(float(np.min(out[1])) - 0.5 * run.tolerance) <= 100 * TOLERANCES.gap_root
        used.append(out[3])
        return out

    monkeypatch.setattr(roots, "_root", counted)
    scene = ClosingScene(barrett, object_path("cup"), engagement_band=DEFAULT_ENGAGEMENT_BAND)
    rng = np.random.default_rng(31)
    poses = [scene.approach_pose("spherical", rng.normal(size=3), rng.uniform(0.0, 2.0 * math.pi)) for _ in range(8)]
    touches = 0
    for pose in poses:
        touches += sum(stop == "contact" for stop in scene.close("spherical", pose).finger_stops.values())
    assert touches >= 8 and deep[0] <= touches / 20
    assert np.median(used) <= 6
    deep[0] = 0
    monkeypatch.setattr(steps, "first_order_step", lambda run, f, g, r, nominal, q: nominal)
    for pose in poses:
        scene.close("spherical", pose)
    assert deep[0] >= touches / 2
