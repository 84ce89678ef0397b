"""The Franka Panda hand: its URDF cut from example-robot-data's, prismatic force limits, the parallel grasp."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import egws
from egws import GraspAnalyzer, InvalidHand
from egws.analyzer import GraspQuality
from egws.closing import DEFAULT_TOLERANCE
from egws.hand import Hand, load_hand
from egws.hand.panda import (
    PAD_COLUMNS,
    PAD_FACE_Y,
    PAD_PROUD,
    PAD_ROWS,
    PANDA_FINGER_JOINTS,
    PANDA_TIP_FRAMES,
    panda_hand,
    panda_urdf_path,
)
from egws.objects import object_path

#: Half-width [m] of the shipped box across the jaws (its y extent is 0.06 m).
BOX_HALF_Y = 0.03


@pytest.fixture(scope="module")
def panda() -> Hand:
    return panda_hand()


@pytest.fixture(scope="module")
def box_grasp(panda: Hand) -> tuple[GraspAnalyzer, GraspQuality]:
    """The parallel grasp of the box from above, palm slid down until it nearly touches."""
    analyzer = GraspAnalyzer(panda, object_path("box"), friction=0.5)
    pose = analyzer.scene.approach_pose("parallel", (0.0, 0.0, -1.0))
    return analyzer, analyzer.evaluate(analyzer.close("parallel", pose))


def test_panda_hand_is_the_urdf_hand(panda: Hand) -> None:
    """Two prismatic fingers whose force limits are the URDF efforts [N], read from the file here."""
    robot = ET.parse(panda_urdf_path()).getroot()
    limits = {j.get("name"): j.find("limit") for j in robot.findall("joint") if j.get("type") == "prismatic"}
    efforts = {name: float(limit.attrib["effort"]) for name, limit in limits.items() if limit is not None}
    assert set(efforts) == set(PANDA_FINGER_JOINTS)
    assert panda.joint_names == PANDA_FINGER_JOINTS
    np.testing.assert_array_equal(panda.tau_max, [efforts[j] for j in PANDA_FINGER_JOINTS])
    np.testing.assert_array_equal(panda.tau_min, -panda.tau_max)
    assert [f.tip_frame for f in panda.fingers] == list(PANDA_TIP_FRAMES)
    assert panda.palm_frame == "panda_hand" and panda.preshape_names == ("parallel", "flexion", "close")
    assert egws.panda_hand is panda_hand and load_hand("panda").joint_names == PANDA_FINGER_JOINTS
    assert panda.urdf_path is not None and panda.urdf_path.is_file()  # the cut URDF, cached


def test_prismatic_contact_jacobian_is_the_joint_axis(panda: Hand) -> None:
    """A point on the left finger moves along the joint axis (+y of panda_hand) whatever its position: J = e_y.

    So a contact with inward normal -y on that finger (the jaw pushing toward -y) has eq. (4)'s bound
    f_max = tau_max / |J^T n| = 100 N / 1.
    """
    q = np.array([0.02, 0.03])
    hand_in_world = panda.frame_pose("panda_hand", q)
    for point in ([0.0, 0.0, 0.1], [0.01, 0.02, 0.05], [-0.3, 1.0, 2.0]):
        J = panda.contact_jacobian(q, "panda_leftfinger_pad3", np.asarray(point))
        np.testing.assert_allclose(J, hand_in_world[:3, 1:2], atol=1e-12)
        J = panda.contact_jacobian(q, "panda_rightfinger", np.asarray(point))
        np.testing.assert_allclose(J, -hand_in_world[:3, 1:2], atol=1e-12)


def test_parallel_grasp_of_the_box(box_grasp: tuple[GraspAnalyzer, GraspQuality]) -> None:
    """Each jaw stops where its pad spheres touch the box's side: q = 0.03 - PAD_FACE_Y + PAD_PROUD (+ tolerance).

    Every sphere of a flat pad touches the flat face at once: 2 rows x 3 columns per jaw, normals across the jaws;
    each gets the finger's 100 N (eq. 4 with J = the joint axis), and the grasp is force closure.
    """
    analyzer, evaluation = box_grasp
    grasp = evaluation.grasp
    touch = BOX_HALF_Y - PAD_FACE_Y + PAD_PROUD
    assert np.all(grasp.q >= touch) and np.all(grasp.q <= touch + DEFAULT_TOLERANCE)
    per_jaw = len(PAD_ROWS) * len(PAD_COLUMNS)
    assert len(evaluation.contacts) == 2 * per_jaw
    assert {c.finger for c in evaluation.contacts} == {"panda_leftfinger", "panda_rightfinger"}
    for c in evaluation.contacts:
        assert abs(c.position[1]) == pytest.approx(BOX_HALF_Y, abs=1e-9)
        np.testing.assert_allclose(c.normal, [0.0, -np.sign(c.position[1]), 0.0], atol=1e-12)
        assert c.max_force == pytest.approx(100.0)
    assert evaluation.force_closure and evaluation.q > 0.0
    gravity = analyzer.gravity(evaluation, mass=1.0)
    assert gravity.allowable_mass > 1.0


def test_q_scales_with_the_finger_force_limits(panda: Hand, box_grasp: tuple[GraspAnalyzer, GraspQuality]) -> None:
    """Halving both fingers' limits (100 N -> 50 N) halves every bound and so Q (Q is linear in the bounds)."""
    _, evaluation = box_grasp
    weaker = GraspAnalyzer(panda_hand(torque_limits=50.0), object_path("box"), friction=0.5)
    half = weaker.evaluate(evaluation.grasp)
    assert half.q == pytest.approx(evaluation.q / 2.0, rel=1e-9)


def test_cylinder_is_held_along_its_middle_column(panda: Hand) -> None:
    """A standing cylinder meets each flat pad along one vertical line: the middle column's two spheres touch
    (weight 1); the side columns' spheres, a fraction of a millimetre off the curved side, are within the
    engagement band and enter with a small weight (docs/closing.md, engagement)."""
    analyzer = GraspAnalyzer(panda, object_path("cylinder"), friction=0.5)
    pose = analyzer.scene.approach_pose("parallel", (0.0, 0.0, -1.0))
    evaluation = analyzer.evaluate(analyzer.close("parallel", pose))
    assert len([c for c in evaluation.contacts if c.engagement == 1.0]) == 2 * len(PAD_ROWS)
    assert all(0.0 < c.engagement < 0.1 for c in evaluation.contacts if c.engagement < 1.0)
    assert evaluation.force_closure and evaluation.q > 0.0


def test_cli_evaluate_panda_parallel() -> None:
    from egws.cli import main

    out = io.StringIO()
    assert main(["evaluate", "--hand", "panda", "--grasp", "parallel", "--object", "box", "--json"], out=out) == 0
    data = json.loads(out.getvalue())
    assert data["force_closure"] and data["q"] > 0.0 and len(data["contacts"]) == 12


def test_picture_of_the_panda_grasp(panda: Hand, box_grasp: tuple[GraspAnalyzer, GraspQuality], tmp_path: Path) -> None:
    from egws.plotting import render_grasp

    analyzer, evaluation = box_grasp
    path = render_grasp(panda, analyzer.object, evaluation, tmp_path / "panda.png", friction=0.5)
    assert path.stat().st_size > 10_000


def test_urdf_without_tip_frames_is_one_line(tmp_path: Path) -> None:
    """example-robot-data's own Panda URDF has no tip frame: egws says so in one line."""
    with pytest.raises(InvalidHand, match="_tip") as info:
        load_hand(panda_urdf_path())
    assert "\n" not in str(info.value)


def test_urdf_with_an_unsupported_joint_is_one_line(tmp_path: Path) -> None:
    """A planar joint (3 degrees of freedom) cannot be a finger joint: the message names it."""
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(
        '<robot name="planar"><link name="palm"/><link name="finger_tip"/>'
        '<joint name="slide" type="planar"><parent link="palm"/><child link="finger_tip"/>'
        '<axis xyz="0 0 1"/></joint></robot>'
    )
    with pytest.raises(InvalidHand, match="'slide' has 3 degrees of freedom") as info:
        load_hand(urdf)
    assert "\n" not in str(info.value)
