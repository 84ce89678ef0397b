"""Guided sampling: reproducible slices, rolls across the object's width, antipodal pairs, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from egws.closing import hand_pose
from egws.exceptions import InvalidInput
from egws.planning import sample_candidates
from egws.planning.batch import run_batch
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.planning.guided import ObjectGuide, preshape_guide


@pytest.fixture(scope="module")
def panda_box():
    return analyzer_for(AnalyzerSpec(hand="panda", object="box")).scene


def test_guided_slices_equal_the_whole(panda_box) -> None:
    whole = sample_candidates(12, ("parallel",), seed=4, sampler="guided", scene=panda_box)
    part = sample_candidates(12, ("parallel",), seed=4, sampler="guided", scene=panda_box, start=5, stop=9)
    assert part == whole[5:9]
    assert whole != sample_candidates(12, ("parallel",), seed=5, sampler="guided", scene=panda_box)


def test_panda_jaws_close_across_the_box(panda_box) -> None:
    """The Panda's jaws move along the palm's y axis; every guided roll puts that axis normal to the approach
    and, for the box (6 x 6 x 10 cm, wider than the 8 cm opening only along z), never along z."""
    guide = preshape_guide(panda_box, "parallel")
    assert guide.fingers == 2
    assert abs(abs(guide.closing_angle) - math.pi / 2) < 1e-6
    for c in sample_candidates(40, ("parallel",), seed=0, sampler="guided", scene=panda_box):
        T = np.asarray(hand_pose(np.zeros(3), c.approach, c.roll))
        jaws = T[:3, 1]
        assert abs(jaws @ np.asarray(c.approach)) < 1e-9
        assert abs(jaws[2]) < 0.5  # within 60 degrees of the horizontal: across the 6 cm, not the 10 cm


def test_width_direction_of_a_box_seen_from_above(panda_box) -> None:
    """Seen along -z the box is 6 x 6 cm; seen along -x it is 6 (y) x 10 (z): narrowest along y, widest along z."""
    shape = ObjectGuide(panda_box.obj)
    narrow = shape.width_direction(np.array([-1.0, 0.0, 0.0]), True)
    wide = shape.width_direction(np.array([-1.0, 0.0, 0.0]), False)
    assert abs(abs(narrow[1]) - 1.0) < 1e-9 and abs(abs(wide[2]) - 1.0) < 1e-9


def test_antipodal_exit_point_of_the_box(panda_box) -> None:
    """The inward ray from the +x face's centre leaves the box on the -x face, 6 cm away, normal -x."""
    shape = ObjectGuide(panda_box.obj)
    point, normal = shape.exit_point(np.array([0.03, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]))
    np.testing.assert_allclose(point, [-0.03, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(normal, [-1.0, 0.0, 0.0], atol=1e-9)


def test_bad_sampler_input_is_one_line(panda_box) -> None:
    with pytest.raises(InvalidInput, match="sampler"):
        sample_candidates(3, ("parallel",), sampler="nope")
    with pytest.raises(InvalidInput, match="scene"):
        sample_candidates(3, ("parallel",), sampler="guided")


@pytest.fixture(scope="module")
def panda_table(panda_box):
    spec = AnalyzerSpec(hand="panda", object="box", gravity=False)
    candidates = sample_candidates(5, ("parallel",), seed=2, sampler="guided", scene=panda_box)
    return spec, candidates, run_batch(spec, candidates, workers=1)


def test_refine_top_never_lowers_q_and_touches_only_the_best(panda_table) -> None:
    from egws.planning.refining import best_closures, refine_top

    spec, candidates, table = panda_table
    rows = best_closures(table, 2)
    assert rows.size == 2
    refined = refine_top(spec, table, candidates, 2, 1, workers=1)
    assert list(refined.candidate_id) == list(table.candidate_id)
    others = np.setdiff1d(np.arange(len(table)), rows)
    np.testing.assert_array_equal(refined.q[others], table.q[others])
    assert np.all(refined.q[rows] >= table.q[rows])
    assert np.all(np.isfinite(refined["t_refine"][rows])) and np.all(np.isnan(refined["t_refine"][others]))
    with pytest.raises(InvalidInput, match="count"):
        refine_top(spec, table, candidates, 0)


def test_quaternion_of_known_rotations() -> None:
    from egws.planning.export import pose7, quaternion

    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    np.testing.assert_allclose(quaternion(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])), [c, 0, 0, s])
    np.testing.assert_allclose(quaternion(np.diag([1.0, -1.0, -1.0])), [0, 1, 0, 0], atol=1e-12)  # half turn about x
    T = np.eye(4)
    T[:3, 3] = (0.1, -0.2, 0.3)
    np.testing.assert_allclose(pose7(T), [0.1, -0.2, 0.3, 1, 0, 0, 0])


def test_export_dexgraspbench_file(panda_table, tmp_path) -> None:
    """The written dict: the stated keys, root poses that give back the palm pose, squeeze = q_g + tau / kp."""
    from egws.planning.export import export_dexgraspbench
    from egws.simulate import squeeze

    spec, _, table = panda_table
    analyzer = analyzer_for(spec)
    row = int(np.flatnonzero(table["force_closure"])[0])
    pose = table.palm_pose(row)
    (path,) = export_dexgraspbench(analyzer, [("g", "parallel", pose)], tmp_path, kp=5.0)
    data = np.load(path, allow_pickle=True).item()
    keys = {"obj_path", "obj_pose", "obj_scale", "pregrasp_pose", "pregrasp_qpos", "grasp_pose", "grasp_qpos"}
    assert keys | {"squeeze_pose", "squeeze_qpos", "egws"} == set(data)
    grasp = analyzer.close("parallel", pose)
    np.testing.assert_allclose(data["grasp_qpos"], grasp.q)
    torques = np.asarray(squeeze(analyzer, grasp).torques)
    np.testing.assert_allclose(data["squeeze_qpos"], grasp.q + torques / 5.0)
    root = np.asarray(analyzer.scene.base_pose(pose, grasp.q))
    np.testing.assert_allclose(data["grasp_pose"][:3], root[:3, 3], atol=1e-12)
    w, x, y, z = data["grasp_pose"][3:]
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(R, root[:3, :3], atol=1e-9)
    np.testing.assert_allclose(data["pregrasp_qpos"], analyzer.scene.start_configuration("parallel"))
