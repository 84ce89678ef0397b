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


def test_shallowest_side_of_a_pair_near_the_top_of_the_box(panda_box) -> None:
    """A pair across x at (0, 0, 4 cm) of the 6 x 6 x 10 cm box: the object reaches 1 cm past it toward a hand
    coming down (a = -z), 3 cm toward one coming along +-y, 9 cm toward one coming up: the side chosen of the eight
    compared is the one nearest -z (within pi/8), whatever the start angle."""
    shape = ObjectGuide(panda_box.obj)
    for angle in np.linspace(0.0, 2.0 * math.pi, 7):
        a = shape.shallowest_side(np.array([0.0, 0.0, 0.04]), np.array([1.0, 0.0, 0.0]), float(angle))
        assert abs(a[0]) < 1e-12 and -a[2] >= math.cos(math.pi / 8) - 1e-12


def test_guided_standoffs_by_hand(panda_box) -> None:
    """Unless given: a two-finger gripper starts 1 mm off; the Barrett (BACKOFF_SHARE 1) always starts backed off by
    MULTI_FINGER_STANDOFF times its opening; a given range is used as it is."""
    from egws.planning.candidates import DEFAULT_STANDOFF
    from egws.planning.guided import BACKOFF_SHARE, MULTI_FINGER_STANDOFF

    assert {c.standoff for c in sample_candidates(20, ("parallel",), sampler="guided", scene=panda_box)} == {
        DEFAULT_STANDOFF
    }
    assert preshape_guide(panda_box, "parallel").backoff == 0.0
    barrett = analyzer_for(AnalyzerSpec(hand="barrett", object="box")).scene
    guide = preshape_guide(barrett, "spherical")
    assert guide.backoff == BACKOFF_SHARE["barrett_bh8"] == 1.0
    gaps = np.array([c.standoff for c in sample_candidates(40, ("spherical",), sampler="guided", scene=barrett)])
    backed = gaps / guide.opening
    assert np.all((backed >= MULTI_FINGER_STANDOFF[0]) & (backed <= MULTI_FINGER_STANDOFF[1]))
    given = sample_candidates(5, ("spherical",), sampler="guided", scene=barrett, standoff=(0.002, 0.003))
    assert all(0.002 <= c.standoff <= 0.003 for c in given)


def test_backoff_share_of_a_hand_not_listed() -> None:
    """A three-finger hand not in BACKOFF_SHARE backs off DEFAULT_BACKOFF_SHARE (half) of its candidates: of 2000
    seeded draws the backed-off count is within 4 standard deviations (sqrt(2000 / 4) = 22) of 1000, each in the
    range; share 0 never backs off, share 1 always."""
    from egws.planning.candidates import DEFAULT_STANDOFF
    from egws.planning.guided import DEFAULT_BACKOFF_SHARE, MULTI_FINGER_STANDOFF, Guide, guided_standoff

    assert DEFAULT_BACKOFF_SHARE == 0.5
    for share, low, high in ((0.5, 1000 - 90, 1000 + 90), (0.0, 0, 0), (1.0, 2000, 2000)):
        guide = Guide(0.0, 3, 0.2, share)
        gaps = np.array([guided_standoff(guide, np.random.default_rng((7, k))) for k in range(2000)])
        backed = gaps[gaps != DEFAULT_STANDOFF] / 0.2
        assert low <= backed.size <= high
        assert np.all((backed >= MULTI_FINGER_STANDOFF[0]) & (backed <= MULTI_FINGER_STANDOFF[1]))


def test_offset_line_slides_along_the_shifted_line(panda_box) -> None:
    """With offset_line the hand slides along c + offset - s a to the standoff: its nearest geometry is then 1 mm off
    the box and the palm lies on the shifted line; the id of a candidate without it is the hash it always had."""
    import hashlib

    from egws.planning import Candidate

    offset = (0.0, 0.02, 0.0)
    moved = Candidate("parallel", (-1.0, 0.0, 0.0), 0.3, offset, 0.001, offset_line=True)
    pose = moved.palm_pose(panda_box)
    assert abs(min(panda_box.link_distances(panda_box.start_configuration("parallel"), pose).values()) - 1e-3) < 1e-6
    np.testing.assert_allclose(pose[1:3, 3], [0.02, 0.0], atol=1e-12)  # on the line y = 2 cm, z = 0 along x
    plain = Candidate("parallel", (-1.0, 0.0, 0.0), 0.3, offset, 0.001)
    text = repr(("parallel", (-1.0, 0.0, 0.0), 0.3, offset, 0.001, None))
    assert plain.id == hashlib.blake2b(text.encode(), digest_size=8).hexdigest() != moved.id


def test_analyzers_of_one_hand_share_their_prepared_closings(monkeypatch: pytest.MonkeyPatch) -> None:
    """A worker's analyzer for a second object takes the preshape closings the first prepared (they depend on the
    hand alone): the same plan object, and the same closing and Q as an analyzer that prepared its own."""
    monkeypatch.setattr("egws.planning.evaluate._CACHE", {})  # a fresh worker's cache
    first = analyzer_for(AnalyzerSpec(hand="barrett", object="box"))
    plan = first.scene.closing_plan("pinch")
    spec = AnalyzerSpec(hand="barrett", object="cylinder")
    shared = analyzer_for(spec)
    assert shared.scene.closing_plan("pinch") is plan
    own = spec.build()  # not through the cache: prepares its own
    (candidate,) = sample_candidates(1, ("pinch",), seed=2, sampler="guided", scene=own.scene)
    pose = candidate.palm_pose(own.scene)
    np.testing.assert_array_equal(candidate.palm_pose(shared.scene), pose)
    a, b = shared.grasp("pinch", pose, metrics=False), own.grasp("pinch", pose, metrics=False)
    np.testing.assert_array_equal(a.grasp.q, b.grasp.q)
    assert a.q == b.q
