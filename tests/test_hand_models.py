"""The hand everywhere is the loaded hand: MuJoCo's model (egws simulate), the viewer's meshes and the pictures.

The hand files are those of :mod:`test_hand_files` (written in ``tmp_path``): the gripper cut from its three-joint
arm at ``hand_base``, the three-finger hand whose palm frame has z along the fingers, and the MJCF gripper with a
mesh palm, an include and a default class.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from test_hand_files import arm_urdf, mjcf_gripper, side_hand_urdf

from egws.cli import main
from egws.hand import Hand, load_hand

mujoco = pytest.importorskip("mujoco")

from egws.simulate.hand_spec import hand_spec, spec_from_model  # noqa: E402

TIPS = ["left_tip", "right_tip"]


def hands(tmp_path: Path) -> dict[str, Hand]:
    return {
        "arm cut at hand_base": load_hand(arm_urdf(tmp_path), hand_root="hand_base", palm_frame="hand_base"),
        "palm z along the fingers": load_hand(side_hand_urdf(tmp_path), palm_frame="palm_link"),
        "MJCF": Hand.from_mjcf(mjcf_gripper(tmp_path), tip_frames=TIPS),
    }


def _posed(spec: object, hand: Hand, q: np.ndarray) -> tuple[object, object]:
    model = spec.compile()  # type: ignore[attr-defined]
    data = mujoco.MjData(model)
    for name in hand.joint_names:
        data.qpos[model.joint(name).qposadr[0]] = q[hand.model.idx_qs[hand.model.getJointId(name)]]
    mujoco.mj_kinematics(model, data)
    return model, data


def _mujoco_boxes(model: object, data: object) -> dict[str, np.ndarray]:
    """Per body, the world points of its geoms: a box's 8 corners, a mesh's vertices, shape (k, 3)."""
    points: dict[str, list[np.ndarray]] = {}
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    for g in range(model.ngeom):
        R, p = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            local = signs * model.geom_size[g]
        else:
            m = model.geom_dataid[g]
            local = model.mesh_vert[model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        points.setdefault(model.body(model.geom_bodyid[g]).name, []).append(local @ R.T + p)
    return {link: np.vstack(p) for link, p in points.items()}


def _pinocchio_boxes(hand: Hand, q: np.ndarray) -> dict[str, np.ndarray]:
    """The same from the hand's own collision geometry (coal boxes and BVH vertices) placed by Pinocchio."""
    points: dict[str, list[np.ndarray]] = {}
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    for obj, placement in zip(hand.geometry.geometryObjects, hand.state(q).geometry_placements, strict=True):
        shape = obj.geometry
        local = signs * shape.halfSide if hasattr(shape, "halfSide") else np.asarray(shape.vertices())
        points.setdefault(hand.link_of_geometry(obj.name), []).append(
            local @ placement.rotation.T + placement.translation
        )
    return {link: np.vstack(p) for link, p in points.items()}


def test_mujoco_hand_has_the_loaded_joints_links_and_geometry(tmp_path: Path) -> None:
    """At random configurations every MuJoCo body sits where Pinocchio puts the link of that name (to rounding), the
    model has the hand's joints and no other (the arm above ``hand_root`` is gone), and each link's collision
    geometry spans the same world box (corners and mesh vertices, an extent that MuJoCo's re-centring of a mesh
    in its inertia frame leaves alone). URDF hands are checked both as MuJoCo's URDF compiler reads the file and as
    rebuilt from the Pinocchio model, which an MJCF hand always is."""
    rng = np.random.default_rng(7)
    for label, hand in hands(tmp_path).items():
        specs = [hand_spec(hand)] + (
            [spec_from_model(hand.model, hand.geometry)] if hand.source.format == "urdf" else []
        )
        for spec in specs:
            for q in rng.uniform(hand.q_lower, hand.q_upper, size=(3, hand.nq)):
                model, data = _posed(spec, hand, q)
                assert {model.joint(j).name for j in range(model.njnt)} == set(hand.joint_names), label
                for b in range(1, model.nbody):
                    T = hand.frame_pose(model.body(b).name, q)
                    np.testing.assert_allclose(data.xpos[b], T[:3, 3], atol=1e-12, err_msg=label)
                    np.testing.assert_allclose(data.xmat[b].reshape(3, 3), T[:3, :3], atol=1e-12, err_msg=label)
                ours, theirs = _mujoco_boxes(model, data), _pinocchio_boxes(hand, q)
                assert set(ours) == set(theirs), label
                for link, points in ours.items():
                    np.testing.assert_allclose(points.min(0), theirs[link].min(0), atol=1e-9, err_msg=label)
                    np.testing.assert_allclose(points.max(0), theirs[link].max(0), atol=1e-9, err_msg=label)


def test_mjcf_hand_agrees_with_mujocos_own_reading_of_the_file(tmp_path: Path) -> None:
    """MuJoCo compiling the MJCF itself (its default classes, include and meshdir) places the jaws relative to the
    palm as the rebuilt hand does, with the same box half-sizes (class ``jaw``: 0.01, 0.005, 0.015 m)."""
    path = mjcf_gripper(tmp_path)
    hand = Hand.from_mjcf(path, tip_frames=TIPS)
    native = mujoco.MjModel.from_xml_path(str(path))
    q = np.array([0.01, 0.03])
    ndata = mujoco.MjData(native)
    for name, value in zip(hand.joint_names, q, strict=True):
        ndata.qpos[native.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(native, ndata)
    model, data = _posed(hand_spec(hand), hand, q)
    palm_n, palm_o = native.body("palm").id, model.body("palm").id
    for body in ("left_jaw", "right_jaw"):
        rel_n = ndata.xmat[palm_n].reshape(3, 3).T @ (ndata.xpos[native.body(body).id] - ndata.xpos[palm_n])
        rel_o = data.xmat[palm_o].reshape(3, 3).T @ (data.xpos[model.body(body).id] - data.xpos[palm_o])
        np.testing.assert_allclose(rel_o, rel_n, atol=1e-12)
    boxes = lambda m: sorted(m.geom_size[g].tolist() for g in range(m.ngeom) if m.geom_type[g] == 6)  # noqa: E731
    assert boxes(model) == boxes(native) == [[0.01, 0.005, 0.015]] * 2


def _simulate(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    out = io.StringIO()
    code = main(["simulate", "--object", "box", "--grasp", "close", "--no-progress", "--loads", "1", *argv], out=out)
    return code, out.getvalue(), capsys.readouterr().err


def test_egws_simulate_runs_on_a_cut_urdf_hand_and_an_mjcf_hand(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``egws simulate`` closes, settles and pushes both hands (before, it rebuilt the whole arm from the file, and
    read the MJCF as a URDF); an MJCF hand without actuators stops with the one line that says what to give."""
    arm = ["--hand", str(arm_urdf(tmp_path)), "--hand-root", "hand_base", "--palm-frame", "hand_base"]
    mjcf = ["--hand", str(mjcf_gripper(tmp_path)), "--tip-frames", ",".join(TIPS)]
    for argv, name in ((arm, "arm"), (mjcf, "mjgripper")):
        code, out, err = _simulate(argv, capsys)
        assert code == 0, err
        assert out.startswith(f"{name} close grasp of box.obj: settled") and "facet" in out
    code, out, err = _simulate(["--hand", str(mjcf_gripper(tmp_path, actuators=""))], capsys)
    assert code == 2 and err.count("\n") == 1 and "--torque-limit" in err


def test_viewer_and_pictures_draw_the_loaded_hand(tmp_path: Path) -> None:
    """The viewer reads a cut URDF's visuals with the same cut (one box on each of the three links); an MJCF
    hand is drawn with its collision geometry, and the pictures draw its mesh palm (its hull) besides the jaws."""
    from egws.plotting import hand_polygons
    from egws.viewer.geometry import hand_meshes, visual_geometry

    path = arm_urdf(tmp_path)
    text = path.read_text()
    path.write_text(
        text.replace("<collision>", "<visual><geometry><box size='0.01 0.01 0.01'/></geometry></visual><collision>")
    )
    hand = load_hand(path, hand_root="hand_base", palm_frame="hand_base")
    geometry, kind = visual_geometry(hand)
    assert kind == "visual" and len(geometry.geometryObjects) == 3
    meshes = hand_meshes(hand, geometry, hand.neutral(), np.eye(4))
    assert sorted(m.link for m in meshes) == ["hand_base", "left_jaw", "right_jaw"]
    mjcf = Hand.from_mjcf(mjcf_gripper(tmp_path), tip_frames=TIPS)
    assert visual_geometry(mjcf)[1] == "collision"
    polygons = hand_polygons(mjcf, mjcf.neutral(), np.eye(4))
    assert len(polygons) == 12 + 2 * 6  # the palm box mesh's hull: 12 triangles; two jaw boxes: 6 faces each
    T = mjcf.frame_pose("palm", mjcf.neutral())
    in_palm = (np.vstack(polygons[:12]) - T[:3, 3]) @ T[:3, :3]  # the palm mesh: 0.04 x 0.1 x 0.02 m, 0.01 m up
    np.testing.assert_allclose(in_palm.min(0), [-0.02, -0.05, 0.0], atol=1e-9)
    np.testing.assert_allclose(in_palm.max(0), [0.02, 0.05, 0.02], atol=1e-9)
