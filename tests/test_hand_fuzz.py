"""No traceback from any hand file: broken URDF and MJCF files each stop ``egws evaluate`` with one line (exit 2).

Every file is written here from the gripper of :mod:`test_hand_files`, broken one way; the message must name what
is wrong (a fragment of it is checked), never a Python or C++ trace.
"""

from __future__ import annotations

import io
from pathlib import Path

import pytest
import trimesh
from test_hand_files import gripper_links, write

from egws.cli import main
from egws.hand import load_hand

G = gripper_links()
URDF = f'<robot name="g">{G}</robot>'
BOX = '<geom type="box" size="0.02 0.02 0.01"/>'
FINGER = '<geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.008"/><site name="f_tip" pos="0 0 0.05"/>'


def _mjcf(inside: str, after: str = "", actuated: str = "a") -> str:
    motors = "".join(f'<motor joint="{j}" ctrlrange="-1 1"/>' for j in actuated.split())
    world = f'<worldbody><body name="palm">{BOX}{inside}</body></worldbody>'
    return f"<mujoco>{world}{after}<actuator>{motors}</actuator></mujoco>"


HINGE = '<body name="f"><joint name="a" axis="1 0 0" range="0 1"/>' + FINGER + "</body>"

#: file name -> (text, a fragment of the one-line message)
BROKEN = {
    "missing_mesh.urdf": (f'<robot name="g">{gripper_links(palm="meshes/none.stl")}</robot>', "not found"),
    "no_joints.urdf": ('<robot name="one"><link name="palm"/></robot>', "pass tip_frames"),
    "zero_range.urdf": (
        URDF.replace('lower="0.005" upper="0.045"', 'lower="0.02" upper="0.02"'),
        "have no range: lower limit = upper limit",
    ),
    "inverted.urdf": (URDF.replace('lower="0.005" upper="0.045"', 'lower="0.045" upper="0.005"'), "above its upper"),
    "loop.urdf": (
        URDF.replace(
            "</robot>", '<joint name="back" type="fixed"><parent link="left_tip"/><child link="palm"/></joint></robot>'
        ),
        "not a valid tree",
    ),
    "two_parents.urdf": (
        URDF.replace(
            "</robot>",
            '<joint name="again" type="fixed"><parent link="right_tip"/><child link="left_jaw"/></joint></robot>',
        ),
        "is the child of joints left_slide, again",
    ),
    "not_xml.urdf": ("this is not xml <robot", "cannot parse URDF"),
    "empty.urdf": ("", "cannot parse URDF"),
    "sdf.urdf": ("<sdf version='1.6'><model name='x'/></sdf>", "not <robot>"),
    "floating.urdf": (URDF.replace('type="prismatic"', 'type="floating"', 1), "has 6 degrees of freedom"),
    "bad_number.urdf": (URDF.replace('upper="0.045"', 'upper="abc"', 1), "is not a valid float"),
    "ghost_link.urdf": (
        URDF.replace(
            "</robot>", '<joint name="x" type="fixed"><parent link="palm"/><child link="ghost"/></joint></robot>'
        ),
        "ghost",
    ),
    "not_xml.xml": ("<mujoco><worldbody>", "cannot parse MJCF"),
    "no_body.xml": ("<mujoco/>", "no body found"),
    "missing_mesh.xml": (
        '<mujoco><asset><mesh name="m" file="nowhere.stl"/></asset><worldbody><body name="palm">'
        '<geom type="mesh" mesh="m"/></body></worldbody></mujoco>',
        "nowhere.stl",
    ),
    "ball.xml": (_mjcf(HINGE.replace('axis="1 0 0" range="0 1"', 'type="ball"')), "has 3 degrees of freedom"),
    "two_joints.xml": (
        _mjcf(
            HINGE.replace('range="0 1"/>', 'range="0 1"/><joint name="b" axis="0 1 0" range="0 1"/>'), actuated="a b"
        ),
        "body 'f' has 2 joints (a, b)",
    ),
    "flexcomp.xml": (
        _mjcf('<flexcomp name="c" type="grid" count="3 3 1" spacing="0.01 0.01 0.01" dim="2"/>'),
        "<flexcomp> (a deformable)",
    ),
    "plugin.xml": (_mjcf(HINGE, '<extension><plugin plugin="mujoco.elasticity.cable"/></extension>'), "<plugin>"),
    "equality.xml": (
        _mjcf(
            HINGE.replace("</body>", '<body name="g"><joint name="b" axis="1 0 0" range="0 1"/></body></body>'),
            '<equality><joint joint1="a" joint2="b"/></equality>',
            actuated="a b",
        ),
        "egws does not model tendon or equality couplings",
    ),
    "no_actuator.xml": (_mjcf(HINGE, actuated=""), "--torque-limit"),
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_a_broken_hand_file_is_one_line(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text, fragment = BROKEN[name]
    path = write(tmp_path / name, text)
    code = main(["evaluate", "--hand", str(path), "--object", "box", "--grasp", "close"], out=io.StringIO())
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("egws: error: ") and err.count("\n") == 1, err
    assert fragment in err and "Traceback" not in err and "in function" not in err


def test_an_mjcf_mesh_beside_the_file_loads_with_the_compiler_anywhere(tmp_path: Path) -> None:
    """Pinocchio reads the assets with the compiler settings it has seen so far: a mesh beside the file with no
    ``<compiler>``, or in the ``meshdir`` of a compiler written after the assets, is found (both were looked for
    beside egws's temporary copy)."""
    trimesh.creation.box(extents=[0.04, 0.1, 0.02]).export(tmp_path / "palm.stl")
    (tmp_path / "m").mkdir()
    trimesh.creation.box(extents=[0.04, 0.1, 0.02]).export(tmp_path / "m" / "palm.stl")
    text = _mjcf(HINGE).replace(BOX, '<geom type="mesh" mesh="m"/>')
    text = text.replace("<worldbody>", '<asset><mesh name="m" file="palm.stl"/></asset><worldbody>')
    for name, body, folder in (
        ("beside.xml", text, tmp_path),
        ("late.xml", text.replace("</mujoco>", '<compiler meshdir="m"/></mujoco>'), tmp_path / "m"),
    ):
        hand = load_hand(write(tmp_path / name, body))
        assert [Path(g.meshPath) for g in hand.geometry.geometryObjects][0] == folder / "palm.stl"
