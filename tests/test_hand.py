"""Tests of egws.hand: the Barrett URDF, finger chains, torque limits and contact Jacobians."""

from __future__ import annotations

import logging
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from egws.exceptions import EgwsError, InvalidHand, InvalidInput, LinkNotFound
from egws.hand import (
    ALLEGRO_RIGHT_TIP_FRAMES,
    BARRETT_SPREAD_PRESHAPES,
    Finger,
    Hand,
    allegro_urdf_path,
    barrett_coupled_q,
    barrett_urdf_path,
    example_robot_data_dir,
)

REPO = Path(__file__).resolve().parents[1]
BARRETT_JOINTS = (
    "f1_spread",
    "f1_proximal",
    "f1_distal",
    "f2_spread",
    "f2_proximal",
    "f2_distal",
    "f3_proximal",
    "f3_distal",
)
TIPS = ("f1_tip", "f2_tip", "f3_tip")


def random_q(hand: Hand, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(hand.q_lower, hand.q_upper)


def in_palm(hand: Hand, frame: str, q: np.ndarray) -> np.ndarray:
    """Pose (4, 4) of ``frame`` in the palm frame."""
    return np.linalg.inv(hand.frame_pose("palm", q)) @ hand.frame_pose(frame, q)


# ------------------------------------------------------------------------------------------ (a) loading


def test_barrett_urdf_loads_without_warnings(caplog: pytest.LogCaptureFixture, capfd: pytest.CaptureFixture) -> None:
    path = barrett_urdf_path()
    assert path.resolve() == (REPO / "urdf" / "barrett_bh8.urdf").resolve()  # the package data is a link to it
    with warnings.catch_warnings(), caplog.at_level(logging.WARNING):
        warnings.simplefilter("error")
        model = pin.buildModelFromUrdf(str(path))
        geometry = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION)
        urdf = yourdfpy.URDF.load(str(path))
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert capfd.readouterr().err == ""
    assert urdf.validate()
    assert model.nq == model.nv == 8
    assert tuple(model.names[1:]) == BARRETT_JOINTS
    assert geometry.ngeoms == 20
    assert set(urdf.actuated_joint_names) == set(BARRETT_JOINTS)
    np.testing.assert_array_equal(model.effortLimit, np.ones(8))
    assert np.all(model.velocityLimit > 0)
    deg = math.pi / 180.0
    np.testing.assert_allclose(model.lowerPositionLimit, 0.0)
    np.testing.assert_allclose(
        model.upperPositionLimit, [math.pi, 140 * deg, 48 * deg] * 2 + [140 * deg, 48 * deg], atol=1e-15
    )


def test_barrett_inertias_are_physical() -> None:
    model = pin.buildModelFromUrdf(str(barrett_urdf_path()))
    masses = {f.name: model.inertias[f.parentJoint].mass for f in model.frames if f.type == pin.FrameType.BODY}
    assert masses["f1_distal_link"] == pytest.approx(0.041)
    assert masses["f2_proximal_link"] == pytest.approx(0.062)
    for inertia in model.inertias[1:]:
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(eig > 0)
        assert eig[2] <= eig[0] + eig[1]  # triangle inequality of principal moments


def test_allegro_loads(allegro: Hand) -> None:
    assert allegro_urdf_path().is_file()
    assert (example_robot_data_dir() / "example-robot-data").is_dir()
    assert allegro.nq == 16
    assert tuple(f.tip_frame for f in allegro.fingers) == ALLEGRO_RIGHT_TIP_FRAMES
    assert all(f.n_joints == 4 for f in allegro.fingers)
    assert allegro.geometry.ngeoms > 0
    np.testing.assert_array_equal(allegro.tau_max, 15.0)
    # the default tip frames are the links ending in _tip, in model order (the thumb comes second)
    default = Hand.from_urdf(allegro_urdf_path(), palm_frame="palm_link")
    assert sorted(f.tip_frame for f in default.fingers) == sorted(ALLEGRO_RIGHT_TIP_FRAMES)


def test_barrett_structure(barrett: Hand) -> None:
    assert barrett.joint_names == BARRETT_JOINTS
    assert [f.name for f in barrett.fingers] == ["f1", "f2", "f3"]
    f1, f2, f3 = barrett.fingers
    assert f1 == Finger(
        name="f1",
        tip_frame="f1_tip",
        joint_names=("f1_spread", "f1_proximal", "f1_distal"),
        q_indices=(0, 1, 2),
        v_indices=(0, 1, 2),
        link_names=("f1_knuckle", "f1_proximal_link", "f1_distal_link", "f1_tip"),
    )
    assert f2.v_indices == (3, 4, 5)
    assert f3.joint_names == ("f3_proximal", "f3_distal") and f3.v_indices == (6, 7)
    assert "f3_knuckle" not in f3.link_names
    for link in ("bh_base_link", "palm", "f3_knuckle"):
        assert barrett.finger_of(link) is None
    assert barrett.finger_of("f2_distal_link") is f2
    assert barrett.finger_of("f3_tip") is f3
    assert barrett.link_of_geometry(0) == "bh_base_link"
    carriers = {barrett.link_of_geometry(i) for i in range(barrett.geometry.ngeoms)}
    assert carriers == {"bh_base_link"} | {
        f"f{k}_{p}" for k in (1, 2, 3) for p in ("knuckle", "proximal_link", "distal_link")
    }
    assert barrett.link_of_geometry(barrett.geometry.geometryObjects[0].name) == "bh_base_link"
    np.testing.assert_array_equal(barrett.neutral(), np.zeros(8))
    q = barrett.q_from_dict({"f2_proximal": 0.5, "f3_distal": 0.25})
    assert barrett.q_to_dict(q) == {j: {"f2_proximal": 0.5, "f3_distal": 0.25}.get(j, 0.0) for j in BARRETT_JOINTS}
    assert barrett.joints_outside_limits(q) == ()
    assert barrett.joints_outside_limits(barrett.q_from_dict({"f1_distal": 1.0})) == ("f1_distal",)


# ------------------------------------------------------------------------------------------ (b) DH table


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def mdh(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Craig's modified DH link transform: Rx(alpha(i-1)) Tx(a(i-1)) Rz(theta(i)) Tz(d(i))."""
    return rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)


# BH8 table of the facts sheet, SI units.  DH base frame 0 is the mount face (bh_base_link), z the approach
# direction, so Dw is the height of the flexion axes above the mount; the palm frame is 0.080 m above it.
AW, A1, A2, A3, D3 = 0.025, 0.050, 0.070, 0.050, 0.0095
DW = 0.0754
PHI2 = math.atan(3.0 / 69.936)
PHI3 = math.radians(42.0)
R_SIGN, J_SIGN = (-1, 1, 0), (1, 1, -1)
T_PALM_DH0 = trans(z=-0.080)  # DH base frame 0 expressed in the palm frame


def dh_tip(k: int, spread: float, proximal: float, distal: float) -> np.ndarray:
    """Fingertip pose (4, 4) of finger k = 0, 1, 2 in the DH base frame."""
    r, j = R_SIGN[k], J_SIGN[k]
    T = mdh(r * AW, 0.0, DW, r * spread - math.pi / 2 * j)
    T = T @ mdh(A1, math.pi / 2, 0.0, proximal + PHI2)
    T = T @ mdh(A2, 0.0, 0.0, distal + PHI3)
    return T @ mdh(A3, -math.pi / 2, D3, 0.0)


def test_palm_frame_convention(barrett: Hand) -> None:
    np.testing.assert_allclose(barrett.frame_pose("palm", barrett.neutral()), trans(z=0.080), atol=1e-15)
    np.testing.assert_allclose(barrett.frame_pose("bh_base_link", barrett.neutral()), np.eye(4), atol=1e-15)


def test_fingertips_match_independent_dh(barrett: Hand) -> None:
    rng = np.random.default_rng(20240601)
    for _ in range(50):
        q = random_q(barrett, rng)
        v = barrett.q_to_dict(q)
        for k, tip in enumerate(TIPS):
            f = f"f{k + 1}"
            expected = T_PALM_DH0 @ dh_tip(k, v.get(f"{f}_spread", 0.0), v[f"{f}_proximal"], v[f"{f}_distal"])
            np.testing.assert_allclose(in_palm(barrett, tip, q), expected, atol=1e-9, rtol=0)


# ------------------------------------------------------------------------------------------ (c) Jacobians


def check_contact_jacobian(hand: Hand, seed: int, n_configs: int) -> None:
    rng = np.random.default_rng(seed)
    h = 1e-6
    for _ in range(n_configs):
        q = random_q(hand, rng)
        for finger in hand.fingers:
            assert finger.q_indices == finger.v_indices  # revolute joints only: q and v columns agree
            link = str(rng.choice(finger.link_names))
            T = hand.frame_pose(link, q)
            point = T[:3, 3] + rng.uniform(-0.03, 0.03, 3)
            local = T[:3, :3].T @ (point - T[:3, 3])

            def attached(qq: np.ndarray, link: str = link, local: np.ndarray = local) -> np.ndarray:
                P = hand.frame_pose(link, qq)
                return P[:3, :3] @ local + P[:3, 3]

            J = hand.contact_jacobian(q, link, point)
            assert J.shape == (3, finger.n_joints)
            J_fd = np.empty_like(J)
            for c, i in enumerate(finger.q_indices):
                dq = np.zeros(hand.nq)
                dq[i] = h
                J_fd[:, c] = (attached(q + dq) - attached(q - dq)) / (2 * h)
            np.testing.assert_allclose(J, J_fd, atol=1e-8, rtol=0)


def test_contact_jacobian_barrett_finite_differences(barrett: Hand) -> None:
    check_contact_jacobian(barrett, seed=7, n_configs=15)


def test_contact_jacobian_allegro_finite_differences(allegro: Hand) -> None:
    check_contact_jacobian(allegro, seed=11, n_configs=8)


def test_contact_jacobian_palm_and_bad_input(barrett: Hand) -> None:
    q = barrett.neutral()
    assert barrett.contact_jacobian(q, "palm", [0.0, 0.0, 0.08]).shape == (3, 0)
    assert barrett.contact_jacobian(q, "f3_knuckle", [0.0, 0.03, 0.08]).shape == (3, 0)
    with pytest.raises(InvalidInput, match=re.escape("point must have shape (3,), got (2,)")):
        barrett.contact_jacobian(q, "f1_tip", [0.0, 0.0])
    with pytest.raises(InvalidInput, match=re.escape("q must have shape (8,), got (3,)")):
        barrett.contact_jacobian(np.zeros(3), "f1_tip", [0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match="q must be finite"):
        barrett.forward(np.full(8, np.nan))


def test_contact_jacobian_rejects_link_of_no_finger(allegro: Hand) -> None:
    tips = ALLEGRO_RIGHT_TIP_FRAMES[:3]  # no thumb
    three = Hand(allegro.model, allegro.geometry, tip_frames=tips, palm_frame="palm_link")
    assert three.finger_of("link_15.0_tip") is None
    with pytest.raises(InvalidHand, match="of no finger"):
        three.contact_jacobian(three.neutral(), "link_15.0_tip", [0.0, 0.0, 0.0])


# ------------------------------------------------------------------------------------ (d) limits, errors

TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="palm"/>
  <link name="l1"/>
  <link name="{tip}"/>
  <joint name="j1" type="revolute">
    <parent link="palm"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="{effort}" velocity="1"/>
  </joint>
  <joint name="j_fixed" type="fixed">
    <parent link="l1"/><child link="{tip}"/><origin xyz="0.1 0 0"/>
  </joint>
</robot>
"""


def tiny(tmp_path: Path, effort: str = "2", tip: str = "l1_tip") -> Path:
    path = tmp_path / "tiny.urdf"
    path.write_text(TINY_URDF.format(effort=effort, tip=tip))
    return path


def test_torque_limit_overrides(barrett: Hand) -> None:
    np.testing.assert_array_equal(barrett.tau_min, -np.ones(8))
    np.testing.assert_array_equal(barrett.tau_max, np.ones(8))
    with pytest.raises(ValueError):
        barrett.tau_max[0] = 3.0
    scaled = barrett.with_torque_limits(2.5)
    np.testing.assert_array_equal(scaled.tau_max, 2.5)
    np.testing.assert_array_equal(scaled.tau_min, -2.5)
    np.testing.assert_array_equal(barrett.tau_max, 1.0)  # the original is unchanged
    mixed = barrett.with_torque_limits({"f1_spread": 0.5, "f3_distal": (-0.2, 0.3)})
    np.testing.assert_array_equal(mixed.tau_max, [0.5, 1, 1, 1, 1, 1, 1, 0.3])
    np.testing.assert_array_equal(mixed.tau_min, [-0.5, -1, -1, -1, -1, -1, -1, -0.2])
    arr = np.arange(1.0, 9.0)
    np.testing.assert_array_equal(barrett.with_torque_limits(arr).tau_max, arr)
    with pytest.raises(InvalidHand, match=re.escape("must have shape (8,), got (3,)")):
        barrett.with_torque_limits(np.ones(3))
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(InvalidHand, match="finite and > 0"):
            barrett.with_torque_limits(bad)
    with pytest.raises(InvalidHand, match="f2_distal"):
        barrett.with_torque_limits({"f2_distal": (0.1, 0.5)})  # 0 must lie in the interval
    with pytest.raises(LinkNotFound) as info:
        barrett.with_torque_limits({"f4_spread": 1.0})
    assert info.value.kind == "joint" and info.value.name == "f4_spread"
    assert info.value.available == sorted(BARRETT_JOINTS)
    assert str(info.value).startswith("joint 'f4_spread' is not in the model; available: f1_distal, ")


def test_non_positive_urdf_effort(tmp_path: Path) -> None:
    with pytest.raises(InvalidHand, match=r"joint 'j1': URDF effort .* pass torque_limits to override"):
        Hand.from_urdf(tiny(tmp_path, effort="0"))
    hand = Hand.from_urdf(tiny(tmp_path, effort="0"), {"j1": 3.0})
    np.testing.assert_array_equal(hand.tau_max, [3.0])
    assert Hand.from_urdf(tiny(tmp_path)).tau_max.tolist() == [2.0]


def test_missing_frames_and_links(barrett: Hand, tmp_path: Path) -> None:
    with pytest.raises(LinkNotFound) as info:
        Hand.from_urdf(barrett_urdf_path(), palm_frame="hand_palm")
    assert info.value.kind == "frame" and "palm" in info.value.available
    assert "frame 'hand_palm' is not in the model; available: " in str(info.value)
    with pytest.raises(LinkNotFound, match="frame 'f4_tip' is not in the model"):
        Hand.from_urdf(barrett_urdf_path(), tip_frames=["f1_tip", "f4_tip"])
    with pytest.raises(LinkNotFound) as info:
        barrett.contact_jacobian(barrett.neutral(), "f1_middle", [0.0, 0.0, 0.0])
    assert info.value.kind == "link" and "f1_distal_link" in info.value.available
    with pytest.raises(LinkNotFound, match="link 'nope'"):
        barrett.finger_of("nope")
    with pytest.raises(LinkNotFound, match="joint 'nope'"):
        barrett.q_from_dict({"nope": 0.0})
    with pytest.raises(InvalidHand, match="no frame name ends in '_tip'.*frames: universe, palm"):
        Hand.from_urdf(tiny(tmp_path, tip="l1_end"))
    with pytest.raises(InvalidHand, match="rigidly attached to the palm"):
        Hand.from_urdf(barrett_urdf_path(), tip_frames=["f3_knuckle"])
    with pytest.raises(InvalidHand, match="share joint"):
        Hand.from_urdf(barrett_urdf_path(), tip_frames=["f1_tip", "f1_distal_link"])
    with pytest.raises(InvalidHand, match="not found"):
        Hand.from_urdf(tmp_path / "missing.urdf")
    assert issubclass(LinkNotFound, EgwsError) and issubclass(LinkNotFound, KeyError)


# ------------------------------------------------------------------------------------ (e) Barrett geometry


def horizontal_angle(v: np.ndarray) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def angle_between(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_spread_zero_two_opposing_one(barrett: Hand) -> None:
    q = barrett_coupled_q(barrett, BARRETT_SPREAD_PRESHAPES["two_opp_one"], [0.8, 0.8, 0.8])
    p1, p2, p3 = (in_palm(barrett, t, q)[:3, 3] for t in TIPS)
    np.testing.assert_allclose([p1[0], p2[0], p3[0]], [-0.025, 0.025, 0.0], atol=1e-12)
    assert p1[1] == pytest.approx(p2[1]) and p1[1] < 0 < p3[1]
    n1, n3 = (in_palm(barrett, t, q)[:3, 2] for t in ("f1_tip", "f3_tip"))  # pad normals
    assert n1[1] > 0.5 and n3[1] < -0.5


def test_spread_ninety_f1_f2_oppose(barrett: Hand) -> None:
    q = barrett_coupled_q(barrett, BARRETT_SPREAD_PRESHAPES["t_shape"], [0.8, 0.8, 0.0])
    (T1, T2) = (in_palm(barrett, t, q) for t in ("f1_tip", "f2_tip"))
    p1, p2, n1, n2 = T1[:3, 3], T2[:3, 3], T1[:3, 2], T2[:3, 2]
    np.testing.assert_allclose([p1[1], p2[1], n1[1], n2[1]], 0.0, atol=1e-12)
    assert p1[0] == pytest.approx(-p2[0]) and p1[0] < 0 < p2[0]
    assert n1[0] == pytest.approx(-n2[0]) and n1[0] > 0.5  # pads face each other across the palm
    assert np.dot(n1, p2 - p1) > 0 and np.dot(n2, p1 - p2) > 0


def test_spread_sixty_three_fingers_120_apart(barrett: Hand) -> None:
    q = barrett_coupled_q(barrett, BARRETT_SPREAD_PRESHAPES["circle"], [0.0, 0.0, 0.0])
    knuckles = [in_palm(barrett, f"f{k}_knuckle", q)[:3, 0] for k in (1, 2, 3)]  # finger directions
    tips = [in_palm(barrett, t, q)[:3, 3] for t in TIPS]
    for a, b in ((0, 1), (1, 2), (2, 0)):
        assert angle_between(horizontal_angle(knuckles[a]), horizontal_angle(knuckles[b])) == pytest.approx(120)
        assert angle_between(horizontal_angle(tips[a]), horizontal_angle(tips[b])) == pytest.approx(120, abs=10)


def test_closing_moves_tips_up_and_inward(barrett: Hand) -> None:
    for spread in BARRETT_SPREAD_PRESHAPES.values():
        heights, radii = [], []
        for theta in np.linspace(0.0, 0.9, 10):  # the tips rise until about 0.95 rad
            q = barrett_coupled_q(barrett, spread, [theta] * 3)
            p = np.array([in_palm(barrett, t, q)[:3, 3] for t in TIPS])
            heights.append(p[:, 2])
            radii.append(np.hypot(p[:, 0], p[:, 1]))
        assert np.all(np.diff(heights, axis=0) > 0) and np.all(np.diff(radii, axis=0) < 0)
        assert np.all(heights[0] > 0)  # open fingertips already sit above the palm surface
        closed = barrett_coupled_q(barrett, spread, np.radians([140.0] * 3))
        closed_r = [np.hypot(*in_palm(barrett, t, closed)[:2, 3]) for t in TIPS]
        assert np.all(np.array(closed_r) < 0.5 * radii[0])
    # each flexion joint alone, from the open hand: tip velocity points up (+z of palm) and inward
    q = barrett.neutral()
    for finger, tip in zip(barrett.fingers, TIPS, strict=True):
        p = barrett.frame_pose(tip, q)[:3, 3]
        J = barrett.contact_jacobian(q, tip, p)
        radial = np.array([p[0], p[1], 0.0]) / np.hypot(p[0], p[1])
        for c in (finger.n_joints - 2, finger.n_joints - 1):
            assert J[2, c] > 0 and radial @ J[:, c] < 0


def test_barrett_coupled_q(barrett: Hand) -> None:
    q = barrett_coupled_q(barrett, math.pi / 3, [0.3, 0.6, 1.2])
    v = barrett.q_to_dict(q)
    assert v["f1_spread"] == v["f2_spread"] == pytest.approx(math.pi / 3)
    assert [v["f1_distal"], v["f2_distal"], v["f3_distal"]] == pytest.approx([0.1, 0.2, 0.4])
    q = barrett_coupled_q(barrett, 0.0, [1.0, 1.0, 1.0], distal=[0.8, 0.5, 0.0])
    assert barrett.q_to_dict(q)["f1_distal"] == 0.8
    with pytest.raises(InvalidInput, match="outside their limits"):
        barrett_coupled_q(barrett, 4.0, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match=re.escape("proximal must have shape (3,), got (2,)")):
        barrett_coupled_q(barrett, 0.0, [0.0, 0.0])


# ------------------------------------------------------------------------------------ (f) HandState


def direct_kinematics(hand: Hand, q: np.ndarray) -> tuple[pin.Data, pin.GeometryData]:
    """Placements from Pinocchio called directly on fresh data: the oracle of the state's cached values."""
    data, gdata = hand.model.createData(), pin.GeometryData(hand.geometry)
    pin.forwardKinematics(hand.model, data, q)
    pin.updateFramePlacements(hand.model, data)
    pin.updateGeometryPlacements(hand.model, data, hand.geometry, gdata)
    return data, gdata


def test_state_matches_direct_pinocchio_and_the_old_methods(barrett: Hand) -> None:
    rng = np.random.default_rng(3)
    state = barrett.state()
    np.testing.assert_array_equal(state.q, barrett.neutral())
    for _ in range(5):
        q = random_q(barrett, rng)
        data, gdata = direct_kinematics(barrett, q)
        assert state.update(q) is state
        with pytest.raises(ValueError):
            state.q[0] = 1.0  # read-only
        point = rng.uniform(-0.1, 0.1, 3)
        J = state.contact_jacobian("f2_distal_link", point)  # Jacobians first, frames and geometry after
        np.testing.assert_array_equal(J, barrett.contact_jacobian(q, "f2_distal_link", point))
        for frame in ("palm", "f1_tip", "f3_distal_link", "f2_knuckle"):
            expected = data.oMf[barrett.model.getFrameId(frame)].homogeneous
            np.testing.assert_allclose(state.frame_pose(frame), expected, atol=1e-15, rtol=0)
            np.testing.assert_array_equal(state.frame_pose(frame), barrett.frame_pose(frame, q))
        assert len(state.geometry_placements) == barrett.geometry.ngeoms
        barrett.forward(q)
        for k in range(barrett.geometry.ngeoms):
            np.testing.assert_allclose(state.geometry_pose(k), gdata.oMg[k].homogeneous, atol=1e-15, rtol=0)
            np.testing.assert_array_equal(state.geometry_pose(k), barrett.geometry_data.oMg[k].homogeneous)
        np.testing.assert_allclose(state.data.oMf[3].homogeneous, data.oMf[3].homogeneous, atol=1e-15, rtol=0)
    with pytest.raises(InvalidInput, match=re.escape("q must have shape (8,), got (2,)")):
        state.update([0.0, 0.0])
    with pytest.raises(LinkNotFound, match="frame 'nope'"):
        state.frame_pose("nope")


def test_state_computes_each_part_once(barrett: Hand, monkeypatch: pytest.MonkeyPatch) -> None:
    """Kinematics, frames, Jacobians and geometry are computed on first use, once per configuration."""
    calls: dict[str, int] = {}
    for name in ("forwardKinematics", "updateFramePlacements", "computeJointJacobians", "updateGeometryPlacements"):

        def counted(*args: object, _name: str = name, _f: object = getattr(pin, name)) -> object:
            calls[_name] = calls.get(_name, 0) + 1
            return _f(*args)  # type: ignore[operator]

        monkeypatch.setattr(pin, name, counted)
    q = barrett.q_from_dict({"f1_proximal": 0.3})
    state = barrett.state(q)
    assert calls == {}  # nothing before the first query
    for _ in range(3):
        state.frame_pose("f1_tip")
        state.contact_jacobian("f1_tip", [0.0, 0.0, 0.1])
        state.geometry_placements  # noqa: B018
        state.update(q.copy())  # the same configuration: nothing recomputed
    assert calls == {k: 1 for k in calls} and len(calls) == 4
    state.update(barrett.q_from_dict({"f1_proximal": 0.4})).geometry_placements  # noqa: B018
    assert calls["forwardKinematics"] == 2 and calls["updateFramePlacements"] == 1  # frames not needed


def test_states_are_independent(barrett: Hand) -> None:
    """A state keeps its configuration while the hand and other states move (the old shared pin.Data did not)."""
    q1 = barrett.q_from_dict({"f1_proximal": 0.4})
    q2 = barrett.q_from_dict({"f1_proximal": 1.2, "f2_spread": 1.0})
    held = barrett.state(q1)
    before = held.frame_pose("f1_tip")
    other = barrett.state(q2)
    other.frame_pose("f1_tip")
    barrett.forward(q2)
    barrett.contact_jacobian(q2, "f1_tip", [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(held.frame_pose("f1_tip"), before)
    assert not np.allclose(other.frame_pose("f1_tip"), before)
    np.testing.assert_array_equal(held.update(q2).frame_pose("f1_tip"), other.frame_pose("f1_tip"))


def test_hand_queries_from_threads(allegro: Hand) -> None:
    """Each thread has its own cached state: concurrent frame_pose calls give the single-threaded answers."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(5)
    qs = [random_q(allegro, rng) for _ in range(8)]
    expected = [allegro.state(q).frame_pose("link_15.0_tip") for q in qs]

    def poses(k: int) -> list[np.ndarray]:
        return [allegro.frame_pose("link_15.0_tip", qs[(k + i) % len(qs)]) for i in range(200)]

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(poses, range(4)))
    for k, got in enumerate(results):
        for i, pose in enumerate(got):
            np.testing.assert_array_equal(pose, expected[(k + i) % len(qs)])


def test_hand_pickles(barrett: Hand) -> None:
    import pickle

    barrett.forward(barrett.neutral())  # a cached state must not stop pickling
    copy = pickle.loads(pickle.dumps(barrett))
    q = barrett.q_from_dict({"f1_proximal": 0.7, "f3_distal": 0.3})
    np.testing.assert_array_equal(copy.frame_pose("f3_tip", q), barrett.frame_pose("f3_tip", q))
    np.testing.assert_array_equal(copy.tau_max, barrett.tau_max)
    assert copy.preshape_names == barrett.preshape_names
    assert copy.preshape("pinch") == barrett.preshape("pinch")
    assert pickle.loads(pickle.dumps(barrett.preshape("spherical"))) == barrett.preshape("spherical")


# ------------------------------------------------------------------------------------ (g) preshapes, registry


def test_hands_know_their_preshapes(barrett: Hand, allegro: Hand, tmp_path: Path) -> None:
    from egws.hand import ALLEGRO_PRESHAPES, barrett_preshape, flexion_preshape

    assert barrett.preshape_names == ("pinch", "spherical", "cylindrical", "flexion", "close")
    assert barrett.preshape("spherical") == barrett_preshape("spherical")
    assert barrett.preshape("flexion") == flexion_preshape(barrett)
    assert allegro.preshape_names == (*ALLEGRO_PRESHAPES, "flexion", "close")
    assert {"power", "tripod"} <= set(allegro.preshape_names)
    assert Hand.from_urdf(tiny(tmp_path)).preshape_names == ("flexion", "close")
    assert barrett.with_torque_limits(2.0).preshape_names == barrett.preshape_names
    with pytest.raises(InvalidInput, match="unknown preshape 'power' for hand 'barrett_bh8'; valid names: pinch, "):
        barrett.preshape("power")
    fingers = {f.name: f for f in allegro.fingers}
    for name in allegro.preshape_names:
        shape = allegro.preshape(name)
        assert allegro.joints_outside_limits(allegro.q_from_dict(shape.start)) == ()
        for closing in shape.closing:
            assert set(closing.joints) <= set(fingers[closing.finger].joint_names)
    power = allegro.preshape("power")
    assert power.start["joint_12.0"] == pytest.approx(
        allegro.q_upper[allegro.joint_names.index("joint_12.0")], abs=1e-3
    )
    assert {c.finger for c in power.closing} == set(fingers)  # every finger and the thumb wrap


def test_registry_and_torque_defaults(tmp_path: Path) -> None:
    from egws.hand import ALLEGRO_RIGHT_GRASP_FRAME, HANDS, HandSpec, load_hand

    assert set(HANDS) >= {"barrett", "allegro"} and all(isinstance(s, HandSpec) for s in HANDS.values())
    assert HANDS["barrett"].default_torque_limit == 1.0  # the paper's
    assert HANDS["allegro"].default_torque_limit is None  # its URDF's 15 N*m
    barrett = load_hand("barrett")
    np.testing.assert_array_equal(barrett.tau_max, 1.0)
    assert barrett.preshape_names[0] == "pinch"
    np.testing.assert_array_equal(load_hand("barrett", torque_limits=2.5).tau_min, -2.5)
    np.testing.assert_array_equal(load_hand("barrett", torque_limits="urdf").tau_max, 1.0)
    allegro = load_hand("allegro")
    np.testing.assert_array_equal(allegro.tau_max, 15.0)
    assert allegro.palm_frame == ALLEGRO_RIGHT_GRASP_FRAME and "power" in allegro.preshape_names
    np.testing.assert_array_equal(load_hand("allegro", 0.5).tau_max, 0.5)
    for name, spec in HANDS.items():
        assert spec.name == name and load_hand(name).preshape_names == spec.preshape_names
    two = load_hand("barrett", tip_frames=["f1_tip", "f2_tip"])
    assert [f.name for f in two.fingers] == ["f1", "f2"] and two.preshape_names == barrett.preshape_names
    with pytest.raises(InvalidInput, match="unknown hand 'shadow'; valid names: barrett, allegro"):
        load_hand("shadow")
    with pytest.raises(InvalidInput, match="torque_limits must be a number, 'default' or 'urdf'"):
        load_hand("barrett", torque_limits="big")
    missing = tmp_path / "nowhere" / "hand.urdf"
    with pytest.raises(InvalidHand, match=f"^URDF file not found: {re.escape(str(missing))}$"):
        load_hand(missing)
    np.testing.assert_array_equal(load_hand(tiny(tmp_path)).tau_max, 2.0)  # a URDF keeps its own limits
    assert load_hand(tiny(tmp_path)).preshape_names == ("flexion", "close")
    by_path = load_hand(str(barrett_urdf_path()))  # the shipped hand's file: its preshapes too
    assert by_path.preshape_names == barrett.preshape_names and by_path.palm_frame == "palm"


def test_load_urdf_without_palm_picks_the_root_link(capfd: pytest.CaptureFixture) -> None:
    from egws.exceptions import EgwsWarning
    from egws.hand import load_hand

    path = allegro_urdf_path()
    with pytest.warns(EgwsWarning, match="has no frame 'palm'; using its root link 'palm_link' as the palm"):
        hand = load_hand(path)
    assert hand.palm_frame == "palm_link" and len(hand.fingers) == 4
    np.testing.assert_array_equal(hand.tau_max, 15.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_hand(path, palm_frame="palm_link").palm_frame == "palm_link"
    with pytest.raises(LinkNotFound) as info:
        load_hand(path, palm_frame="hand")
    assert info.value.kind == "frame" and "palm_link" in info.value.available
    with pytest.raises(LinkNotFound, match="frame 'link_99_tip' is not in the model; available: .*link_3.0_tip"):
        load_hand(path, palm_frame="palm_link", tip_frames=["link_3.0_tip", "link_99_tip"])
    ends = re.escape("(the links at the chain ends are panda_leftfinger, panda_rightfinger, panda_hand_tcp)")
    with pytest.raises(InvalidHand, match=f"no frame name ends in '_tip'; pass tip_frames=.*{ends}; frames: "):
        load_hand(example_robot_data_dir() / "example-robot-data/robots/panda_description/urdf/panda.urdf")
    assert capfd.readouterr().err == ""


def test_parser_errors_are_one_line(tmp_path: Path, capfd: pytest.CaptureFixture) -> None:
    """urdfdom prints its own lines on fd 2; they are kept off stderr and the first one ends the message."""
    bad = tmp_path / "bad.urdf"
    bad.write_text(TINY_URDF.format(effort="2", tip="l1_tip").replace('<limit lower="-1" upper="1" ', "<limit_x "))
    with pytest.raises(InvalidHand) as info:
        Hand.from_urdf(bad)
    assert str(info.value) == f"cannot parse URDF {bad}: Joint [j1] is of type REVOLUTE but it does not specify limits"
    text = tmp_path / "text.urdf"
    text.write_text("not xml at all")
    with pytest.raises(InvalidHand, match=r"cannot parse URDF .*text\.urdf: .*XML_ERROR") as info:
        Hand.from_urdf(text)
    assert "\n" not in str(info.value)
    meshed = tmp_path / "meshed.urdf"
    mesh = '<collision><geometry><mesh filename="package://nowhere/x.stl"/></geometry></collision>'
    meshed.write_text(
        TINY_URDF.format(effort="2", tip="l1_tip").replace('<link name="l1"/>', f'<link name="l1">{mesh}</link>')
    )
    with pytest.raises(InvalidHand) as info:
        Hand.from_urdf(meshed, package_dirs=[])
    assert str(info.value).startswith(f"mesh 'package://nowhere/x.stl' of link 'l1' in {meshed} not found; looked in ")
    assert str(info.value).endswith("pass the folder that holds that package as package_dirs (--package-dir DIR)")
    assert capfd.readouterr().err == ""
    with pytest.raises(InvalidHand, match="^URDF file not found: .* is a directory$"):
        Hand.from_urdf(tmp_path)


@pytest.mark.parametrize(
    ("obj", "preshape", "approach"),
    [
        ("box", "power", (0.0, 0.0, -1.0)),
        ("cylinder", "power", (1.0, 0.0, 0.0)),
        ("cup", "power", (0.0, 0.0, -1.0)),
        ("arbitrary", "power", (0.0, 1.0, 0.0)),
        ("cylinder", "tripod", (1.0, 0.0, 0.0)),
        ("box", "tripod", (0.0, -1.0, 0.0)),
    ],
)
def test_allegro_preshapes_reach_force_closure(obj: str, preshape: str, approach: tuple[float, ...]) -> None:
    """``--hand allegro`` closes its preshapes to force closure on every shipped object (before: flexion, 0 of 96)."""
    import egws
    from egws.hand import load_hand
    from egws.objects import object_path

    hand = load_hand("allegro")
    shape = hand.preshape(preshape)
    analyzer = egws.GraspAnalyzer(hand, object_path(obj), friction=0.5)
    grasp = analyzer.close(shape, analyzer.scene.approach_pose(shape, approach))
    result = analyzer.evaluate(grasp)
    assert "link_15.0" in {c.finger for c in result.contacts}  # the thumb takes part
    assert result.force_closure and result.q > 1.0, grasp.reason
