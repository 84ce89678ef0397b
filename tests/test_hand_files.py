"""Hand files a user brings: URDF meshes and packages, hands on arms, palm axes, the generic ``close``, MJCF hands.

Every hand file is written here, in ``tmp_path``: a two-jaw gripper closing toward its lower limits, the same with
its meshes beside the URDF and in a ``package://`` package, the gripper on a three-joint arm, a three-finger hand
whose palm frame has z along the fingers, and MJCF hands with actuators, a default class, an include and a tendon.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from egws.analyzer import GraspAnalyzer
from egws.closing import GraspContact
from egws.exceptions import InvalidHand, InvalidInput, LinkNotFound
from egws.hand import Hand, load_hand
from egws.hand.axis import approach_rotation, check_palm_axis
from egws.objects import object_path

# ------------------------------------------------------------------------------------ hand files


def _box(size: str, xyz: str = "0 0 0") -> str:
    return f'<collision><origin xyz="{xyz}"/><geometry><box size="{size}"/></geometry></collision>'


def _mesh(filename: str, xyz: str = "0 0 0") -> str:
    return f'<collision><origin xyz="{xyz}"/><geometry><mesh filename="{filename}"/></geometry></collision>'


#: Palm and pad geometry of the gripper: a palm box, and on each jaw a pad whose inner face is at y = q (left).
PALM = ("0.04 0.1 0.02", "0 0 0.01")
PAD = ("0.02 0.01 0.03", "0 0.005 0.015")


def gripper_links(
    palm: str | None = None, pad: tuple[str | None, str | None] = (None, None), root: str = "palm"
) -> str:
    """Links and joints of a two-jaw gripper hanging from ``root``: prismatic jaws travelling 0.005 .. 0.045 m.

    At q the left pad's inner face is at y = q (the right's at -q): the jaws close toward their lower limits.
    ``palm``/``pad`` replace the boxes by mesh collisions (file names); the tip frames sit on the pads' faces.
    """
    palm_geometry = _box(*PALM) if palm is None else _mesh(palm, PALM[1])
    parts = [f'<link name="{root}">{palm_geometry}</link>']
    for side, sign in (("left", 1), ("right", -1)):
        mesh = pad[0 if sign > 0 else 1]
        xyz = f"0 {sign * 0.005} 0.015"
        geometry = _box(PAD[0], xyz) if mesh is None else _mesh(mesh, xyz)
        parts += [
            f'<link name="{side}_jaw">{geometry}</link>',
            f'<link name="{side}_tip"/>',
            f'<joint name="{side}_slide" type="prismatic"><parent link="{root}"/><child link="{side}_jaw"/>'
            f'<origin xyz="0 0 0.02"/><axis xyz="0 {sign} 0"/>'
            '<limit lower="0.005" upper="0.045" effort="20" velocity="0.1"/></joint>',
            f'<joint name="{side}_tip_joint" type="fixed"><parent link="{side}_jaw"/><child link="{side}_tip"/>'
            '<origin xyz="0 0 0.015"/></joint>',
        ]
    return "\n".join(parts)


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def gripper_urdf(tmp_path: Path) -> Path:
    return write(tmp_path / "gripper.urdf", f'<robot name="gripper">{gripper_links()}</robot>')


def _finger(name: str, y: float, z: float, up: bool) -> str:
    """A two-link finger leaving the palm edge at (0, y, z) along +z (``up``) or -z, curling toward +x."""
    rpy = "0 0 0" if up else "3.14159265 0 0"
    limits = ('lower="-0.2" upper="2.0"', 'lower="0" upper="1.0"')
    return "\n".join(
        [
            f'<link name="{name}1">{_box("0.016 0.02 0.06", "0.008 0 0.03")}</link>',
            f'<link name="{name}2">{_box("0.016 0.02 0.045", "0.008 0 0.0225")}</link>',
            f'<link name="{name}_tip"/>',
            f'<joint name="{name}_j1" type="revolute"><parent link="palm_link"/><child link="{name}1"/>'
            f'<origin xyz="0 {y} {z}" rpy="{rpy}"/><axis xyz="0 1 0"/><limit {limits[0]} effort="1" velocity="1"/>'
            "</joint>",
            f'<joint name="{name}_j2" type="revolute"><parent link="{name}1"/><child link="{name}2"/>'
            f'<origin xyz="0 0 0.06"/><axis xyz="0 1 0"/><limit {limits[1]} effort="1" velocity="1"/></joint>',
            f'<joint name="{name}_tj" type="fixed"><parent link="{name}2"/><child link="{name}_tip"/>'
            '<origin xyz="0.016 0 0.045"/></joint>',
        ]
    )


def side_hand_urdf(tmp_path: Path) -> Path:
    """Three fingers in the plane of the palm, two along +z and one along -z, all curling toward +x (the palm normal).

    Its palm frame ``palm_link`` has z along the fingers, as the Allegro's own: the palm faces +x.
    """
    palm = f'<link name="palm_link">{_box("0.012 0.08 0.09", "-0.006 0 0")}</link>'
    fingers = [_finger("a", 0.025, 0.045, True), _finger("b", -0.025, 0.045, True), _finger("c", 0.0, -0.045, False)]
    return write(tmp_path / "side.urdf", "\n".join(['<robot name="side">', palm, *fingers, "</robot>"]))


def arm_urdf(tmp_path: Path) -> Path:
    """The gripper on a three-joint arm (yaw, pitch, pitch), hanging from ``hand_base``."""
    arm = ['<link name="base"/>', '<link name="upper"/>', '<link name="fore"/>', '<link name="wrist"/>']
    joints = [("shoulder_yaw", "base", "upper", "0 0 1"), ("shoulder", "upper", "fore", "0 1 0")]
    joints.append(("elbow", "fore", "wrist", "0 1 0"))
    for name, parent, child, axis in joints:
        arm.append(
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/><limit lower="-2" upper="2" effort="50" velocity="1"/></joint>'
        )
    mount = '<parent link="wrist"/><child link="hand_base"/><origin xyz="0 0 0.1"/>'
    arm.append(f'<joint name="mount" type="fixed">{mount}</joint>')
    return write(tmp_path / "arm.urdf", f'<robot name="arm">{"".join(arm)}{gripper_links(root="hand_base")}</robot>')


def force_closures(hand: Hand, preshape: str, obj: str = "box", rolls: tuple[float, ...] = (0.0, math.pi / 2)) -> int:
    """Force-closure grasps of ``preshape`` from the six axis directions times ``rolls`` on a shipped object."""
    analyzer = GraspAnalyzer(hand, object_path(obj))
    axes = [s * e for e in np.eye(3) for s in (1.0, -1.0)]
    return sum(analyzer.grasp(preshape, approach=a, roll=r).force_closure for a in axes for r in rolls)


# ------------------------------------------------------------------------------------ closing direction


def test_gripper_closes_toward_its_lower_limits(tmp_path: Path) -> None:
    """``close`` opens the jaws (start 0.045 m, the upper limit) and drives them to their lower limits (rate -1).

    ``flexion`` drives every joint toward its upper limit: from the neutral 0.005 m it opens the jaws. The palm axis
    is inferred: the jaws' velocities cancel (they move apart), so the mean fingertip direction decides, +z.
    """
    hand = load_hand(gripper_urdf(tmp_path))
    assert hand.palm_axis == "+z" and hand.palm_axis_inferred and hand.default_preshapes == ("close",)
    close = hand.preshape("close")
    assert dict(close.start) == {"left_slide": 0.045, "right_slide": 0.045}
    assert [(c.joints, c.rates) for c in close.closing] == [(("left_slide",), (-1.0,)), (("right_slide",), (-1.0,))]
    assert all(c.rates == (1.0,) for c in hand.preshape("flexion").closing)  # toward 0.045 m: the jaws open
    assert force_closures(hand, "close", rolls=(0.0,)) >= 1


def test_close_moves_every_closing_tip_toward_the_grasp_centre(tmp_path: Path) -> None:
    r"""Finite differences: a small step of each closing joint at its rate shortens its tip's distance to :math:`c`.

    :math:`c = R\,a` with :math:`R` the largest palm-to-tip distance at neutral; the step is 1e-4 (rad or m), so the
    first-order decrease :math:`\delta\,|v_j \cdot u| \ge \delta\,|v_j| / 2` dominates the second-order terms.
    """
    for hand in (load_hand(gripper_urdf(tmp_path)), load_hand(side_hand_urdf(tmp_path), palm_frame="palm_link")):
        tips = hand.finger_tips()
        reach = float(np.max(np.linalg.norm(tips.positions(hand.neutral()), axis=1)))
        centre = reach * np.asarray(approach_rotation(hand.palm_axis))[:, 2]
        shape = hand.preshape("close")
        q0 = hand.q_from_dict(shape.start)
        index = {f.name: k for k, f in enumerate(hand.fingers)}
        for closing in shape.closing:
            for joint, rate in zip(closing.joints, closing.rates, strict=True):
                q = q0.copy()
                q[hand.model.idx_qs[hand.model.getJointId(joint)]] += 1e-4 * rate
                before = np.linalg.norm(centre - tips.positions(q0)[index[closing.finger]])
                after = np.linalg.norm(centre - tips.positions(q)[index[closing.finger]])
                assert after < before, (hand.name, joint)


# ------------------------------------------------------------------------------------ mesh paths


def test_meshes_relative_to_the_urdf_and_in_packages(tmp_path: Path) -> None:
    """A palm mesh named relative to the URDF and pad meshes given as ``package://grip_pkg/...`` all load.

    The package is found from the URDF's own folder (it lies inside it) and, for a URDF elsewhere, only when its
    parent folder is given as ``package_dirs``; the meshes then stand where the boxes stood, so the gripper closes.
    """
    package = tmp_path / "ws" / "grip_pkg"
    (package / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=[0.04, 0.1, 0.02]).export(package / "meshes" / "palm.stl")
    trimesh.creation.box(extents=[0.02, 0.01, 0.03]).export(package / "meshes" / "pad.obj")
    pad = "package://grip_pkg/meshes/pad.obj"
    links = gripper_links(palm="../meshes/palm.stl", pad=(pad, pad))
    inside = write(package / "urdf" / "gripper.urdf", f'<robot name="meshed">{links}</robot>')
    hand = load_hand(inside)
    paths = {Path(g.meshPath).name for g in hand.geometry.geometryObjects}
    assert paths == {"palm.stl", "pad.obj"} and all(
        Path(g.meshPath).is_absolute() for g in hand.geometry.geometryObjects
    )
    assert force_closures(hand, "close", rolls=(0.0,)) >= 1
    outside = write(
        tmp_path / "robots" / "gripper.urdf", f'<robot name="meshed">{gripper_links(pad=(pad, pad))}</robot>'
    )
    with pytest.raises(InvalidHand) as info:
        load_hand(outside)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"mesh '{pad}' of link 'left_jaw' in {outside} not found")
    assert message.endswith("pass the folder that holds that package as package_dirs (--package-dir DIR)")
    assert len(load_hand(outside, package_dirs=[tmp_path / "ws"]).geometry.geometryObjects) == 3
    missing = write(tmp_path / "gone.urdf", f'<robot name="x">{gripper_links(palm="meshes/none.stl")}</robot>')
    with pytest.raises(InvalidHand, match=f"it is looked for relative to {re.escape(str(tmp_path))}$"):
        load_hand(missing)


# ------------------------------------------------------------------------------------ hands on arms


def test_a_hand_on_an_arm_loads_from_its_root_link(tmp_path: Path) -> None:
    """Whole, the arm's joints make both fingers share joints (an error naming ``--hand-root``); from ``hand_base``
    only the two jaws load, and the arm's three joints are gone (never fingers, never in q)."""
    path = arm_urdf(tmp_path)
    with pytest.raises(InvalidHand, match=r"share joint 'shoulder_yaw'.*pass hand_root=LINK, --hand-root LINK"):
        load_hand(path)
    hand = load_hand(path, hand_root="hand_base", palm_frame="hand_base")
    assert hand.joint_names == ("left_slide", "right_slide") and hand.palm_frame == "hand_base"
    assert [f.joint_names for f in hand.fingers] == [("left_slide",), ("right_slide",)]
    assert force_closures(hand, "close", rolls=(0.0,)) >= 1
    with pytest.raises(LinkNotFound, match="link 'wrist_link' is not in the model; available: base, fore, hand_base"):
        load_hand(path, hand_root="wrist_link")


# ------------------------------------------------------------------------------------ palm axis


def test_palm_axis_is_inferred_from_curling_fingers(tmp_path: Path) -> None:
    """A palm frame with z along the fingers (the palm faces +x): the fingers curl toward +x, so the axis is +x,
    and the hand closes into force closure; told ``+z`` it approaches fingertips first and says so."""
    path = side_hand_urdf(tmp_path)
    hand = load_hand(path, palm_frame="palm_link")
    assert hand.palm_axis == "+x" and hand.palm_axis_inferred
    q = hand.neutral()
    np.testing.assert_allclose(hand.approach_frame_pose(q)[:3, 2], hand.frame_pose("palm_link", q)[:3, 0], atol=1e-15)
    assert force_closures(hand, "close") >= 4
    given = load_hand(path, palm_frame="palm_link", palm_axis="+z")
    assert given.palm_axis == "+z" and not given.palm_axis_inferred
    assert given.palm_axis_note.startswith("the hand approached along the palm axis +z of frame 'palm_link' (as given)")
    assert "(inferred from the fingers)" in hand.palm_axis_note and "--palm-axis" in hand.palm_axis_note


def test_approach_rotations_are_proper_and_the_axis_is_checked() -> None:
    """Every palm axis gives a rotation (R^T R = I, det +1) whose z column is that axis; +z is the identity."""
    for axis, z in (("+x", (1, 0, 0)), ("-x", (-1, 0, 0)), ("+y", (0, 1, 0)), ("-y", (0, -1, 0)), ("-z", (0, 0, -1))):
        R = np.asarray(approach_rotation(axis))
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0) and R[:, 2].tolist() == list(z)
    np.testing.assert_array_equal(approach_rotation("+z"), np.eye(3))
    assert check_palm_axis(" X ") == "+x"
    with pytest.raises(InvalidHand, match=r"palm_axis must be one of \+x, -x, \+y, -y, \+z, -z, got 'up'"):
        check_palm_axis("up")


# ------------------------------------------------------------------------------------ honest torque limits


def test_missing_or_infinite_effort_asks_for_a_torque_limit(tmp_path: Path) -> None:
    """A URDF effort of 0, inf or none gives an error naming ``--torque-limit``, never Q in thousands of N."""
    for k, effort in enumerate(('effort="0"', 'effort="inf"', "")):
        text = f'<robot name="gripper">{gripper_links()}</robot>'.replace('effort="20"', effort)
        path = write(tmp_path / f"e{k}.urdf", text)
        with pytest.raises(InvalidHand, match=r"joint 'left_slide': URDF effort .*\(--torque-limit TAU\)$"):
            load_hand(path)
        assert load_hand(path, 20.0).tau_max.tolist() == [20.0, 20.0]


# ------------------------------------------------------------------------------------ MJCF hands

MJCF_DEFAULTS = """<mujoco>
  <default>
    <default class="jaw">
      <joint type="slide" range="5 45" damping="1"/>
      <geom type="box" size="0.01 0.005 0.015"/>
      <position kp="400" ctrlrange="0.005 0.045" forcerange="-15 15"/>
    </default>
  </default>
</mujoco>
"""

MJCF_GRIPPER = """<mujoco model="mjgripper">
  <compiler angle="degree" meshdir="assets"/>
  <include file="defaults.xml"/>
  <asset><mesh name="palm" file="palm.stl"/><material name="grey" rgba="0.5 0.5 0.5 1"/></asset>
  <worldbody>
    <body name="palm" pos="0 0 0.5">
      <freejoint/>
      <geom type="mesh" mesh="palm" material="grey" pos="0 0 0.01"/>
      <body name="left_jaw" pos="0 0 0.02">
        <joint name="left_slide" class="jaw" axis="0 1 0" range="0.005 0.045"/>
        <geom class="jaw" pos="0 0.005 0.015"/>
        <site name="left_tip" pos="0 0 0.015"/>
      </body>
      <body name="right_jaw" pos="0 0 0.02">
        <joint name="right_slide" class="jaw" axis="0 -1 0" range="0.005 0.045"/>
        <geom class="jaw" pos="0 -0.005 0.015"/>
        <site name="right_tip" pos="0 0 0.015"/>
      </body>
    </body>
  </worldbody>
  {coupling}
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"""

#: A position servo (class jaw: kp 400, ctrlrange 5..45 mm, forcerange +-15 N) and a motor (gear 2, ctrl +-4).
ACTUATED = (
    '<position name="left" joint="left_slide" class="jaw"/>'
    '<motor name="right" joint="right_slide" gear="2" ctrlrange="-4 4"/>'
)

#: One motor pulls both jaws through a fixed tendon (the three-finger grippers' coupling).
TENDON = (
    '<tendon><fixed name="both"><joint joint="left_slide" coef="1"/><joint joint="right_slide" coef="1"/>'
    "</fixed></tendon>"
)


def mjcf_gripper(tmp_path: Path, actuators: str = ACTUATED, coupling: str = "") -> Path:
    """The gripper as MJCF: its palm a mesh in ``assets/``, the jaws' defaults in an included file."""
    (tmp_path / "assets").mkdir(exist_ok=True)
    trimesh.creation.box(extents=[0.04, 0.1, 0.02]).export(tmp_path / "assets" / "palm.stl")
    write(tmp_path / "defaults.xml", MJCF_DEFAULTS)
    return write(tmp_path / "gripper.xml", MJCF_GRIPPER.format(actuators=actuators, coupling=coupling))


def test_mjcf_hand_with_actuators_include_and_default_class(tmp_path: Path) -> None:
    r"""Torque limits from the actuators, by hand:

    - left, a position servo of class ``jaw``: :math:`F = 400 (u - q)` over :math:`u, q \in [0.005, 0.045]` spans
      :math:`\pm 16` N, clamped by its forcerange to :math:`\pm 15` N;
    - right, a motor of gear 2 and ctrlrange :math:`\pm 4`: :math:`\tau = 2 u \in [-8, 8]` N.

    The free joint of the floating palm is dropped, the include and the mesh folder resolved, and the hand closes.
    """
    hand = Hand.from_mjcf(mjcf_gripper(tmp_path), tip_frames=["left_tip", "right_tip"])
    assert hand.joint_names == ("left_slide", "right_slide") and hand.name == "mjgripper"
    np.testing.assert_allclose(hand.tau_min, [-15.0, -8.0])
    np.testing.assert_allclose(hand.tau_max, [15.0, 8.0])
    np.testing.assert_allclose(hand.q_upper, [0.045, 0.045])  # slide ranges are lengths: never converted
    assert {type(g.geometry).__name__ for g in hand.geometry.geometryObjects} == {"BVHModelOBBRSS", "Box"}
    assert force_closures(hand, "close", rolls=(0.0,)) >= 1
    by_name = load_hand(tmp_path / "gripper.xml", 3.0, tip_frames=["left_tip", "right_tip"])
    assert by_name.tau_max.tolist() == [3.0, 3.0]  # torque_limits override the actuators


def test_mjcf_limits_agree_with_mujoco(tmp_path: Path) -> None:
    """MuJoCo's own compiled actuators (defaults resolved by MuJoCo) give the same torque intervals."""
    mujoco = pytest.importorskip("mujoco")
    path = mjcf_gripper(tmp_path)
    model = mujoco.MjModel.from_xml_path(str(path))
    hand = Hand.from_mjcf(path, tip_frames=["left_tip", "right_tip"])
    for a in range(model.nu):
        gear = model.actuator_gear[a, 0]
        gain, bias = model.actuator_gainprm[a, 0], model.actuator_biasprm[a, :2]
        lo, hi = model.jnt_range[model.actuator_trnid[a, 0]]
        corners = [gain * u + bias[0] + bias[1] * gear * q for u in model.actuator_ctrlrange[a] for q in (lo, hi)]
        force = np.array([min(corners), max(corners)])
        if model.actuator_forcelimited[a]:
            force = np.clip(force, *model.actuator_forcerange[a])
        k = hand.joint_names.index(model.joint(model.actuator_trnid[a, 0]).name)
        np.testing.assert_allclose([hand.tau_min[k], hand.tau_max[k]], np.sort(gear * force), atol=1e-12)


def test_mjcf_tendon_coupling_is_refused_unless_limits_are_given(tmp_path: Path) -> None:
    """A tendon actuator couples the jaws: refused in one line naming the joints and the tendon; with explicit
    limits the jaws are analysed as independent joints and close. Joints without actuators ask for a limit."""
    path = mjcf_gripper(tmp_path, '<motor name="pull" tendon="both" ctrlrange="-1 1"/>', TENDON)
    with pytest.raises(InvalidHand) as info:
        Hand.from_mjcf(path, tip_frames=["left_tip", "right_tip"])
    assert str(info.value) == (
        "the MJCF hand couples joints left_slide, right_slide (tendon 'both'); egws does not model tendon or "
        "equality couplings: pass torque_limits for these joints (--torque-limit TAU) to analyse them as "
        "independent joints"
    )
    hand = Hand.from_mjcf(path, 10.0, tip_frames=["left_tip", "right_tip"])
    assert force_closures(hand, "close", rolls=(0.0,)) >= 1
    bare = mjcf_gripper(tmp_path, "")
    with pytest.raises(InvalidHand, match=r"MJCF joints left_slide, right_slide have no actuator.*--torque-limit"):
        load_hand(bare, tip_frames=["left_tip", "right_tip"])


def test_mjcf_degrees_and_hand_root(tmp_path: Path) -> None:
    """Hinge ranges in degrees (MuJoCo's default unit) become radians; ``hand_root`` keeps one body's subtree."""
    text = """<mujoco model="deg"><worldbody><body name="stand"><joint name="lift" type="slide" range="0 1"/>
      <body name="palm"><geom type="box" size="0.02 0.02 0.01"/>
        <body name="f" pos="0 0 0.01"><joint name="bend" axis="1 0 0" range="0 90"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.008"/><site name="f_tip" pos="0 0 0.05"/></body>
      </body></body></worldbody>
      <actuator><motor joint="bend" ctrlrange="-1 1"/><motor joint="lift" ctrlrange="-1 1"/></actuator></mujoco>"""
    path = write(tmp_path / "deg.xml", text)
    hand = load_hand(path, hand_root="palm")
    assert hand.joint_names == ("bend",) and hand.q_upper.tolist() == pytest.approx([math.pi / 2])
    with pytest.raises(LinkNotFound, match="body 'hand' is not in the model; available: f, palm, stand"):
        load_hand(path, hand_root="hand")
    with pytest.raises(InvalidHand, match=r"^MJCF include 'nowhere.xml' not found"):
        load_hand(write(tmp_path / "inc.xml", '<mujoco><include file="nowhere.xml"/></mujoco>'))


# ------------------------------------------------------------------------------------ left and right Allegro


def _mirror_order(touches: Sequence[GraspContact], S: np.ndarray | None = None) -> list[GraspContact]:
    """Contacts sorted by link, then by position (mirrored by ``S`` first): a patch's corners as a set.

    A reflection reverses a patch's corner order (counter-clockwise in the tangent plane becomes clockwise).
    """
    R = np.eye(3) if S is None else S[:3, :3]
    return sorted(touches, key=lambda c: (c.link, *np.round(R @ np.asarray(c.position), 9)))


def test_left_allegro_is_the_mirror_of_the_right() -> None:
    r"""The left Allegro file on the mirror of a right-hand grasp gives the right one's Q.

    With :math:`S = \mathrm{diag}(1, -1, 1)`: the ellipsoid (an icosphere, symmetric in each coordinate plane) is its
    own mirror image, the left hand is the right one reflected in its palm frame's xz plane (and so is the approach
    frame of palm axis +x), so the left hand's pose is :math:`S T S`. The closings end on mirrored contacts and Q, a
    distance in a wrench space that a reflection maps isometrically, is the same: to rounding for the paper's
    model, to the conic solver's tolerance for the coupled one at point contacts and with patches (the default),
    whose corners the reflection maps as a set (in the reverse order).

    On the shipped box and cylinder (mirrored with their triangulations) with patches, Q agrees to the solver's
    tolerance and the patches map as sets. Two ties used to break the mirror: without patches a link lying flat on a
    face touches a region of equal gaps, and its one contact is coal's witness point, which the mirror need not map
    (24 mm apart on ``link_5.0`` of the box from +x, Q 2 % apart); and a face's corner reached twice a rounding
    apart sorted on both sides of another corner in the hull's monotone chain, which then dropped that corner (the
    cylinder's cap under ``link_5.0`` from (0.3, -0.5, -0.8): a 7.7 mm segment in one hand, a point in the other).
    """
    from egws.hand.urdf import example_robot_data_dir

    folder = example_robot_data_dir() / "example-robot-data/robots/allegro_hand_description/urdf"
    right = load_hand(folder / "allegro_right_hand.urdf", 0.5, palm_frame="palm_link")
    left = load_hand(folder / "allegro_left_hand.urdf", 0.5, palm_frame="palm_link")
    assert right.palm_axis == left.palm_axis == "+x"
    assert dict(right.preshape("close").start) == dict(left.preshape("close").start)
    ellipsoid = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    ellipsoid.apply_scale([0.03, 0.035, 0.045])
    S = np.diag([1.0, -1.0, 1.0, 1.0])
    roll = math.pi / 2
    cases = [
        (ellipsoid, options, rel, approach, roll)
        for options, rel in (({"force_model": "paper"}, 1e-12), ({"patches": False}, 1e-9), ({}, 1e-10))
        for approach in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    ]
    box, cylinder = (trimesh.load(object_path(name), force="mesh") for name in ("box", "cylinder"))
    cases += [(box, {}, 1e-8, (1.0, 0.0, 0.0), roll), (cylinder, {}, 1e-8, (0.3, -0.5, -0.8), 0.0)]
    for shape, options, rel, approach, angle in cases:
        a = GraspAnalyzer(right, shape, **options).grasp("close", approach=approach, roll=angle)
        mirrored = shape.copy().apply_transform(S)
        b = GraspAnalyzer(left, mirrored, **options).grasp("close", S @ np.asarray(a.grasp.palm_pose) @ S)
        touches = [
            _mirror_order(a.grasp.patches or a.grasp.contacts, S),
            _mirror_order(b.grasp.patches or b.grasp.contacts),
        ]
        assert [c.link for c in touches[0]] == [c.link for c in touches[1]]
        for x, y in zip(*touches, strict=True):
            np.testing.assert_allclose(S[:3, :3] @ x.position, y.position, atol=1e-9)
            np.testing.assert_allclose(S[:3, :3] @ x.normal, y.normal, atol=1e-12)
        assert a.force_closure == b.force_closure
        assert b.quality.q == pytest.approx(a.quality.q, rel=rel)
    assert sum(len(c) for c in touches) == 12  # the cylinder: link_5.0's two ends in each hand among six


def test_hull_keeps_a_corner_given_twice_a_rounding_apart() -> None:
    """A rectangle's corners, each twice and 1e-17 m apart (the patch of a box face under the cylinder's cap): the
    hull is the four corners, counter-clockwise, in the plane and in its mirror image."""
    from egws.closing.patches import hull

    x, y = (-0.019988713837168243, 0.03401128616283176), (-0.01695182981852276, 0.010548170181477242)
    points = np.array([[x[0], y[0]], [x[1], y[0]], [x[0], y[1]], [x[1], y[1]]])
    noise = np.array([[3e-18, 0.0], [4e-18, -1e-17], [0.0, -2e-18], [0.0, -7e-18]])
    for flip in (1.0, -1.0):
        corners = hull(np.vstack([points, points + noise]) * [1.0, flip])
        assert len(corners) == 4
        area = 0.5 * np.sum(corners[:, 0] * np.roll(corners[:, 1], -1) - np.roll(corners[:, 0], -1) * corners[:, 1])
        assert area == pytest.approx((x[1] - x[0]) * (y[1] - y[0]), rel=1e-12)


# ------------------------------------------------------------------------------------ zero separation direction


def test_a_zero_separation_direction_keeps_the_contact(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """coal may report a zero normal for a mesh finger touching a mesh object; the patch then measures its slab
    along the facet normal instead of dividing by zero (which gave an empty region and a ValueError in diameter)."""
    from egws.closing.collision import HandCollision
    from egws.closing.patches import diameter
    from egws.closing.touch import separation_direction

    assert diameter(np.zeros((0, 2))) == 0.0
    np.testing.assert_array_equal(separation_direction(np.zeros(3), np.array([0.0, 0.0, 1.0])), [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(separation_direction(np.array([0.0, 3.0, 4.0]), np.zeros(3)), [0.0, 0.6, 0.8])
    hand = load_hand(gripper_urdf(tmp_path))
    reference = GraspAnalyzer(hand, object_path("box")).grasp("close", approach=(0.0, 0.0, -1.0))
    original = HandCollision.separation

    def zero_normal(self, k, q, place, T_OB):  # type: ignore[no-untyped-def]
        facet, point, _, gap = original(self, k, q, place, T_OB)
        return facet, point, np.zeros(3), gap

    monkeypatch.setattr(HandCollision, "separation", zero_normal)
    result = GraspAnalyzer(hand, object_path("box")).grasp("close", approach=(0.0, 0.0, -1.0))
    assert result.force_closure and len(result.grasp.patches) == len(reference.grasp.patches)
    assert result.quality.q == pytest.approx(reference.quality.q, rel=1e-9)  # flat pads on flat faces: same normal


def test_hand_pickles_with_its_palm_axis(tmp_path: Path) -> None:
    import pickle

    hand = load_hand(side_hand_urdf(tmp_path), palm_frame="palm_link")
    copy = pickle.loads(pickle.dumps(hand))
    assert copy.palm_axis == "+x" and copy.palm_axis_inferred and copy.preshape("close") == hand.preshape("close")
    assert isinstance(copy.model, pin.Model)


def test_unknown_hand_names_mention_mjcf() -> None:
    with pytest.raises(InvalidInput, match="or the path of a URDF or MJCF file"):
        load_hand("shadow")
