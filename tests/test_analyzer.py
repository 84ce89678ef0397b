import json
import math

import numpy as np
import pytest

import egws
from egws.analyzer import GraspAnalyzer
from egws.bounds import ForceBoundLP, box_maximum, normal_force_gain
from egws.cli import main
from egws.hand import barrett_hand
from egws.objects import object_path
from egws.reproduce import CASES, run_cases


@pytest.fixture(scope="module")
def hand():
    return barrett_hand(torque_limits=1.0)


@pytest.fixture(scope="module")
def cup(hand):
    """The paper's force model (eq. 4 per contact, l1 hull), named: the tests below are of its bounds."""
    return GraspAnalyzer(hand, object_path("cup"), friction=0.5, force_model="paper")


@pytest.fixture(scope="module")
def cup_grasp(cup):
    """The cup from above, closed by the scene (with its patch contacts, so that either force model evaluates it)."""
    return cup.scene.close("spherical", cup.scene.approach_pose("spherical", [0, 0, -1]))


def test_evaluate_bounds_every_contact_by_its_finger_torques(cup, cup_grasp, hand):
    """Each max_force is eq. (4) for the contact's finger Jacobian at the contact point, in the hand's frame."""
    result = cup.evaluate(cup_grasp)
    assert result.force_closure and result.q > 0
    assert len(result.contacts) == 3 and {c.finger for c in result.contacts} == {"f1", "f2", "f3"}
    rotation = cup_grasp.base_pose[:3, :3]
    for contact, raw in zip(result.contacts, cup_grasp.contacts, strict=True):
        finger = hand.finger_of(contact.link)
        J = hand.contact_jacobian(cup_grasp.q, contact.link, cup_grasp.hand_point(raw))
        gain = normal_force_gain(J, rotation.T @ contact.normal)
        cols = list(finger.v_indices)
        assert contact.max_force == pytest.approx(box_maximum(gain, hand.tau_min[cols], hand.tau_max[cols]), rel=1e-6)
        assert contact == raw.to_contact(0.5, contact.max_force)  # link, finger, facet and weight of its closing
        assert contact.finger == finger.name
    # the quality is exactly grasp_quality on those contacts
    direct = egws.grasp_quality(
        cup.object, [egws.Contact(c.position, c.normal, 0.5, c.max_force) for c in result.contacts]
    )
    assert direct.q == pytest.approx(result.q, rel=1e-12)


def test_q_scales_linearly_with_the_torque_limits(hand, cup_grasp):
    """f_c,max is linear in the torque box, and Q in the force bounds: doubling every limit doubles Q."""
    one = GraspAnalyzer(hand, object_path("cup"), torque_limits=1.0, force_model="paper").evaluate(cup_grasp)
    two = GraspAnalyzer(hand, object_path("cup"), torque_limits=2.0, force_model="paper").evaluate(cup_grasp)
    assert two.q == pytest.approx(2.0 * one.q, rel=1e-6)


def test_coupled_q_is_certified_by_its_contact_forces(hand, cup_grasp):
    r"""The coupled Q is a push the grasp can resist within the joint torques, built back by the test itself.

    At the weakest facet :math:`k` (outward normal :math:`n_k`, centroid :math:`c_k`) the contact forces
    :math:`f_i` of the facet's ray problem must (a) resist the push :math:`Q(-n_k)` into the facet at :math:`c_k`:
    :math:`\sum f_i = Q n_k`, :math:`\sum p_i \times f_i = Q\, c_k \times n_k`; (b) lie in the exact friction
    cones, :math:`\|f_{i,t}\| \le \mu f_{i,n}`; (c) need joint torques :math:`\tau = \sum J_i^\top R^\top f_i`
    within :math:`\pm 1` N*m with one of them at its limit (else the push could grow) -- with :math:`J_i` from
    Pinocchio at the contact point in the hand frame, independent of egws's statics. And Q is linear in the torque
    box: doubling every limit doubles Q.
    """
    from egws.explain.binding import explain

    analyzer = GraspAnalyzer(hand, object_path("cup"), method="conic", force_model="coupled")
    coupled = analyzer.evaluate(cup_grasp)
    assert coupled.force_closure
    k = coupled.quality.weakest_facet
    n, c = analyzer.object.normals[k], analyzer.object.centroids[k]
    forces = np.asarray(explain(analyzer, coupled).contact_forces)
    points = np.array([contact.position for contact in coupled.contacts])
    normals = np.array([contact.normal for contact in coupled.contacts])
    np.testing.assert_allclose(forces.sum(axis=0), coupled.q * n, atol=1e-6)
    np.testing.assert_allclose(np.cross(points, forces).sum(axis=0), coupled.q * np.cross(c, n), atol=1e-7)
    normal = np.einsum("ij,ij->i", forces, normals)
    tangential = np.linalg.norm(forces - normal[:, None] * normals, axis=1)
    assert np.all(normal >= -1e-9) and np.all(tangential <= 0.5 * normal + 1e-6)
    rotation, origin = cup_grasp.base_pose[:3, :3], cup_grasp.base_pose[:3, 3]
    tau = np.zeros(hand.model.nv)
    for contact, force in zip(coupled.contacts, forces, strict=True):
        J = hand.contact_jacobian(cup_grasp.q, contact.link, rotation.T @ (np.asarray(contact.position) - origin))
        tau[list(hand.finger_of(contact.link).v_indices)] += J.T @ (rotation.T @ force)
    assert np.abs(tau).max() == pytest.approx(1.0, abs=1e-6)
    doubled = GraspAnalyzer(barrett_hand(torque_limits=2.0), object_path("cup"), force_model="coupled")
    assert doubled.evaluate(cup_grasp).q == pytest.approx(2.0 * coupled.q, rel=1e-6)
    assert GraspAnalyzer(hand, object_path("cup"), force_model="coupled").method == "conic"  # its default backend
    with pytest.raises(egws.InvalidInput, match="needs method='conic'"):
        GraspAnalyzer(hand, object_path("cup"), force_model="coupled", method="hull")


def test_metrics_off_skips_only_epsilon_and_volume(hand, cup, cup_grasp):
    """Without the metrics, Q and the weakest facet are the same; the coupled model then builds no hull at all."""
    coupled = GraspAnalyzer(hand, object_path("cup"), force_model="coupled")
    for analyzer in (cup, coupled):
        full, bare = analyzer.evaluate(cup_grasp), analyzer.evaluate(cup_grasp, metrics=False)
        assert full.force_closure and bare.q == full.q and bare.quality.weakest_facet == full.quality.weakest_facet
        assert full.quality.epsilon > 0.0 and math.isnan(bare.quality.epsilon) and math.isnan(bare.quality.volume)
    assert not bare.quality.space.hull_built
    assert cup.grasp("spherical", approach=[0, 0, -1], metrics=False).q == cup.evaluate(cup_grasp).q


def test_a_pose_that_misses_gives_q_zero_with_a_reason(cup):
    pose = np.array(cup.scene.approach_pose("spherical", [0, 0, -1]))
    pose[:3, 3] += [0.5, 0.0, 0.0]  # half a metre to the side
    result = cup.evaluate(cup.close("spherical", pose))
    assert result.q == 0.0 and not result.force_closure
    assert "no contact" in result.reason


def test_bad_arguments(hand):
    with pytest.raises(egws.InvalidInput, match="force_model must be one of paper, coupled"):
        GraspAnalyzer(hand, object_path("box"), force_model="magic")
    with pytest.raises(egws.InvalidContact, match="friction"):
        GraspAnalyzer(hand, object_path("box"), friction=-0.1)
    with pytest.raises(egws.InvalidInput, match="palm_max_force"):
        GraspAnalyzer(hand, object_path("box"), palm_max_force=0.0)


def test_allegro_runs_the_whole_pipeline():
    from egws.closing import flexion_preshape, hand_pose
    from egws.hand import allegro_right_hand

    allegro = allegro_right_hand(torque_limits=0.5)
    analyzer = GraspAnalyzer(allegro, object_path("box"), friction=0.8)
    preshape = flexion_preshape(allegro, start={"joint_12.0": 1.3})
    # palm_link's +x is the palm normal and its z runs along the fingers (see docs/closing.md)
    pose = hand_pose([-0.075, 0.0, 0.0], [0.0, 0.0, 1.0])
    grasp = analyzer.close(preshape, pose)
    result = analyzer.evaluate(grasp)
    assert result.contacts, grasp.reason
    assert all(c.max_force > 0 for c in result.contacts)
    assert {c.finger for c in result.contacts} >= {"link_15.0", "link_3.0"}  # the thumb opposes a finger
    assert result.force_closure and result.q > 0.0


def test_reproduce_keeps_the_papers_finding():
    """The marginal pinch is orders of magnitude weaker than the stable one (the paper: 0.0016 vs 1.82)."""
    rows = {(r.case.table, r.case.object, r.case.grasp, r.case.contacts): r for r in run_cases()}
    assert len(rows) == len(CASES) == 7
    assert all(r.evaluation.force_closure for r in rows.values())
    stable = rows[2, "box", "pinch", "stable"].evaluation.q
    marginal = rows[2, "box", "pinch", "marginal"].evaluation.q
    assert 0 < marginal < stable / 100
    for r in rows.values():
        assert r.to_dict()["facet_count"] == r.case.paper.meshes  # our meshes have the paper's facet counts


def test_cli_evaluate_json(capsys):
    assert main(["evaluate", "--object", "cup", "--grasp", "spherical", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in (
        "q",
        "force_closure",
        "weakest_facet",
        "weakest_point",
        "direction",
        "facet_count",
        "time_s",
        "object_path",
        "joint_positions",
        "hand_pose",
        "contacts",
    ):
        assert key in data
    assert data["facet_count"] == 1740 and data["object_path"].endswith("cup.obj")
    assert set(data["joint_positions"]) >= {"f1_spread", "f1_proximal", "f3_distal"}
    assert np.asarray(data["hand_pose"]).shape == (4, 4)
    assert {"link", "position", "normal", "max_force"} <= set(data["contacts"][0])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--object", "sphere", "--grasp", "pinch"], "--object must be one of box, cylinder, cup, arbitrary"),
        (["--object", "box", "--grasp", "fist"], "unknown preshape 'fist'"),
        (["--object", "box", "--grasp", "pinch", "--approach", "0,0"], "--approach must be 3"),
        (["--object", "box", "--grasp", "pinch", "--pose", "1,2,3"], "--pose must be 16"),
        (["--object", "box", "--grasp", "pinch", "--torque-limit", "-1"], "--torque-limit must be finite and > 0"),
        (["--object", "box", "--grasp", "pinch", "--hand", "nohand.urdf"], "--hand: file not found: nohand.urdf"),
    ],
)
def test_cli_evaluate_bad_input(capsys, argv, message):
    assert main(["evaluate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("egws: error:") and message in err[0]


def test_cli_reproduce_json(capsys):
    assert main(["reproduce", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [(r["table"], r["object"], r["grasp"], r["contacts"]) for r in rows] == [
        (c.table, c.object, c.grasp, c.contacts) for c in CASES
    ]
    for r in rows:
        assert len(r["direction"]) == 6 and set(r["paper"]) == {"q", "facet_count", "time_s", "direction"}


def test_force_bound_lp_is_compiled_once_per_joint_count_and_re_solved(monkeypatch):
    r"""Hand-derived eq. (4) values from one compiled problem per joint count, its Parameters set afresh each call.

    :math:`J = 0.1 [e_x\ e_y]` (3, 2): :math:`c = J^T (J J^T)^+ n = 10 (n_x, n_y)`. With :math:`n = e_x` and
    :math:`\tau \in [-1, 1]^2`: 10 N; with :math:`n = (0.6, 0.8, 0)`, :math:`\tau_1 \in [-0.5, 2]`,
    :math:`\tau_2 \in [-1, 1]`: :math:`6 \cdot 2 + 8 \cdot 1 = 20` N. One joint, :math:`J = 0.05 e_x`:
    :math:`c = 20`, :math:`\tau \in [-1, 3]`: 60 N. Then the first problem again: 10 N (no stale Parameter).
    """
    import cvxpy

    built: list[int] = []

    class CountingProblem(cvxpy.Problem):
        def __init__(self, *args, **kwargs):
            built.append(1)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(cvxpy, "Problem", CountingProblem)
    lp = ForceBoundLP()
    J = np.array([[0.1, 0.0], [0.0, 0.1], [0.0, 0.0]])
    assert lp.max_normal_force(J, np.array([1.0, 0, 0]), -np.ones(2), np.ones(2)) == pytest.approx(10.0, rel=1e-6)
    slanted = lp.max_normal_force(J, np.array([0.6, 0.8, 0]), np.array([-0.5, -1.0]), np.array([2.0, 1.0]))
    assert slanted == pytest.approx(20.0, rel=1e-6)
    assert len(built) == 1  # the second contact re-solved the compiled problem
    one = lp.max_normal_force(np.array([[0.05], [0.0], [0.0]]), np.array([1.0, 0, 0]), [-1.0], [3.0])
    assert one == pytest.approx(60.0, rel=1e-6) and len(built) == 2
    assert lp.max_normal_force(J, np.array([1.0, 0, 0]), -np.ones(2), np.ones(2)) == pytest.approx(10.0, rel=1e-6)
    assert len(built) == 2


def test_cli_evaluate_gravity(capsys):
    assert main(["evaluate", "--object", "cup", "--grasp", "spherical", "--mass", "0.3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["gravity_direction"] == [0.0, 0.0, -1.0] and data["mass"] == 0.3
    assert data["safety_factor"] == pytest.approx(data["allowable_mass"] / 0.3)
    assert 0 < data["worst_allowable_mass"] <= data["allowable_mass"]
    assert np.linalg.norm(data["worst_gravity_direction"]) == pytest.approx(1.0)
    assert main(["evaluate", "--object", "cup", "--grasp", "spherical", "--gravity", "0,0,0"]) == 2
    assert "gravity direction must be a non-zero vector" in capsys.readouterr().err


def test_gravity_conic_lies_between_the_pyramids(cup, cup_grasp):
    """Exact cones hold at least what the inscribed pyramid holds, at most what the circumscribed one does."""
    from egws.analyzer import grasp_wrench_space
    from egws.gravity import gravity_load

    evaluation = cup.evaluate(cup_grasp)
    inscribed = grasp_wrench_space(cup, evaluation)
    conic = gravity_load(inscribed, [0, 0, -1], method="conic", worst=False).allowable_mass
    pyramid = gravity_load(inscribed, [0, 0, -1], worst=False).allowable_mass
    wider = GraspAnalyzer(cup.hand, cup.object, friction=0.5 / np.cos(np.pi / 8))
    outer = gravity_load(grasp_wrench_space(wider, wider.evaluate(cup_grasp)), [0, 0, -1], worst=False)
    assert pyramid <= conic * (1 + 1e-6) and conic <= outer.allowable_mass * (1 + 1e-6)


def test_cli_pictures(tmp_path, capsys):
    png = b"\x89PNG\r\n\x1a\n"
    assert (
        main(["render", "--object", "box", "--grasp", "pinch", "--roll", "90", "--out", str(tmp_path / "a.png")]) == 0
    )
    assert (tmp_path / "a.png").read_bytes()[:8] == png
    assert "wrote" in capsys.readouterr().out
    plot = tmp_path / "b.png"
    assert main(["evaluate", "--object", "cup", "--grasp", "spherical", "--plot", str(plot), "--json"]) == 0
    json.loads(capsys.readouterr().out)  # --json output stays one JSON object
    assert plot.read_bytes()[:8] == png
    assert main(["render", "--object", "box", "--grasp", "pinch", "--out", str(tmp_path / "no" / "dir" / "c.png")]) == 2
    assert "cannot write the picture" in capsys.readouterr().err


def test_cli_reproduce_out(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert len(written) == len(CASES) + 1 and "q_ours_vs_paper.png" in written
    assert "table2_box_pinch_marginal.png" in written


def test_rigid_motion_of_object_and_hand_leaves_bounds_and_q_unchanged(hand, cup_grasp):
    """Moving the object and the palm by the same rigid motion T changes no Jacobian product n . f: every
    f_c,max and Q must stay the same (a frame mistake between the object and the hand root would show here)."""
    import trimesh

    rotation = trimesh.transformations.rotation_matrix(0.7, [0.3, -0.5, 0.8])
    rotation[:3, 3] = [0.05, -0.02, 0.11]
    mesh = trimesh.load(str(object_path("cup")), force="mesh", process=False)
    assert isinstance(mesh, trimesh.Trimesh)
    moved = mesh.copy()
    moved.apply_transform(rotation)
    # exact cones: the pyramid's orientation follows the coordinate axes, so the hull's Q moves by about 1 % here
    here = GraspAnalyzer(hand, mesh, friction=0.5, method="conic")
    there = GraspAnalyzer(hand, moved, friction=0.5, method="conic")
    pose = np.array(here.scene.approach_pose("spherical", [0, 0, -1]))
    a = here.evaluate(here.close("spherical", pose))
    b = there.evaluate(there.close("spherical", rotation @ pose))
    assert [c.link for c in a.contacts] == [c.link for c in b.contacts]
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        np.testing.assert_allclose(rotation[:3, :3] @ ca.position + rotation[:3, 3], cb.position, atol=1e-9)
        assert cb.max_force == pytest.approx(ca.max_force, rel=1e-8)
    assert b.q == pytest.approx(a.q, rel=1e-5)


def test_a_contact_on_a_link_of_no_finger_is_an_error(cup_grasp):
    """A hand loaded without F3's tip frame cannot bound F3's contact: say so rather than treat it as the palm."""
    from egws.hand import Hand, barrett_urdf_path

    two_fingers = Hand.from_urdf(barrett_urdf_path(), 1.0, tip_frames=["f1_tip", "f2_tip"])
    analyzer = GraspAnalyzer(two_fingers, object_path("cup"), friction=0.5)
    with pytest.raises(egws.InvalidHand, match="of no finger"):
        analyzer.evaluate(cup_grasp)


# ------------------------------------------------------------------------------------------ the whole-evaluation call


def test_grasp_equals_close_then_evaluate(cup):
    """grasp(approach=...) is approach_pose + close + evaluate; grasp(pose) is close + evaluate; both timed."""
    down = [0.0, 0.0, -1.0]
    once = cup.grasp("spherical", approach=down)
    closed = cup.close("spherical", cup.scene.approach_pose("spherical", down))  # the analyzer's closing (no patches)
    assert once == cup.evaluate(closed)
    assert once.grasp == closed and once.q > 0
    assert set(once.timings) == {"closing", "jacobians", "bounds", "quality", "total"}
    assert all(t >= 0.0 for t in once.timings.values())
    assert once.timings["total"] >= once.timings["closing"] + once.timings["quality"]
    again = cup.grasp("spherical", closed.palm_pose)
    assert again == once
    assert cup.grasp("pinch", approach=down) != once  # equality compares values: another grasp differs


def test_grasp_offset_shifts_the_palm(cup):
    """An offset translates the palm pose in the object frame: half a metre to the side misses the cup."""
    down = [0.0, 0.0, -1.0]
    pose = np.array(cup.scene.approach_pose("spherical", down, np.pi / 3))
    missed = cup.grasp("spherical", approach=down, roll=np.pi / 3, offset=[0.5, 0.0, 0.0])
    expected = pose.copy()
    expected[:3, 3] += [0.5, 0.0, 0.0]
    np.testing.assert_allclose(missed.grasp.palm_pose, expected, atol=1e-15)
    assert missed.q == 0.0 and "no contact" in missed.reason
    lifted = cup.grasp("spherical", pose, offset=(0.0, 0.0, 0.002))
    np.testing.assert_allclose(lifted.grasp.palm_pose[:3, 3], pose[:3, 3] + [0.0, 0.0, 0.002], atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "needs exactly one of pose and approach, got neither"),
        ({"pose": np.eye(4), "approach": [0, 0, -1]}, "needs exactly one of pose and approach, got both"),
        ({"pose": np.eye(4), "roll": 0.5}, "roll applies to an approach direction"),
        ({"approach": [0, 0, 0]}, "approach must be a non-zero vector"),
        ({"approach": [0, 0, -1], "roll": float("nan")}, "roll must be finite"),
        ({"approach": [0, 0, -1], "offset": [1.0, 2.0]}, "offset must have shape (3,)"),
        ({"pose": np.eye(3)}, "pose must be a (4, 4) homogeneous matrix"),
    ],
)
def test_grasp_bad_arguments_are_one_line(cup, kwargs, message):
    with pytest.raises(egws.InvalidInput) as info:
        cup.grasp("spherical", **kwargs)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_results_pickle_and_compare_by_value(cup, cup_grasp):
    """Planners send grasps and qualities through process pools: a round trip gives an equal, read-only value."""
    import pickle

    result = cup.grasp("spherical", approach=[0, 0, -1])
    for value in (cup_grasp, result):
        back = pickle.loads(pickle.dumps(value))
        assert back == value and back is not value
    back = pickle.loads(pickle.dumps(result))
    assert back.q == result.q and back.timings == result.timings
    assert not back.grasp.q.flags.writeable and not back.contacts[0].position.flags.writeable
    assert dict(back.grasp.joint_positions) == dict(cup_grasp.joint_positions)
    with pytest.raises(TypeError):
        back.grasp.joint_positions["f1_spread"] = 0.0  # still a read-only mapping


def test_lp_bounds_agree_with_the_closed_form(hand, cup, cup_grasp):
    """bounds='lp' (the cvxpy reference of eq. 4) and the closed form give the same f_c,max and Q."""
    lp = GraspAnalyzer(hand, cup.object, friction=0.5, bounds="lp", force_model="paper").evaluate(cup_grasp)
    fast = cup.evaluate(cup_grasp)
    assert cup.settings.bounds == "closed_form" and len(lp.contacts) == len(fast.contacts) == 3
    for a, b in zip(lp.contacts, fast.contacts, strict=True):
        assert a.link == b.link and a.max_force == pytest.approx(b.max_force, rel=1e-7)
    assert lp.q == pytest.approx(fast.q, rel=1e-6)
    with pytest.raises(egws.InvalidInput, match="bounds must be one of closed_form, lp, got 'magic'"):
        GraspAnalyzer(hand, cup.object, bounds="magic")


def test_a_grasp_closed_on_another_object_is_refused(hand, cup_grasp):
    """Issue 9: the cup's grasp evaluated by the box's analyzer gave 2.69 N; it must be refused in one line."""
    box = GraspAnalyzer(hand, object_path("box"), friction=0.5)
    with pytest.raises(egws.InvalidInput) as info:
        box.evaluate(cup_grasp)
    assert str(info.value) == "grasp was closed on 'cup' (1740 facets) but this analyzer evaluates 'box' (1200 facets)"


def test_same_name_and_size_but_other_geometry_is_refused(hand):
    """Two meshes of equal name and facet count differ by their digest, which the message then shows."""
    import trimesh

    small, large = (GraspAnalyzer(hand, trimesh.creation.box(extents=(e, e, e))) for e in (0.06, 0.07))
    grasp = small.close("spherical", small.scene.approach_pose("spherical", [0, 0, -1]))
    with pytest.raises(egws.InvalidInput, match=r"closed on 'mesh' \(12 facets\) \[[0-9a-f]{12}\] but"):
        large.evaluate(grasp)
    assert small.evaluate(grasp).grasp == grasp


def test_batched_closed_form_matches_the_single_contact_bound():
    """Fingers of 1 to 4 joints, one rank-deficient (a zero column, a rank-1 Jacobian), asymmetric torque boxes:
    the batched, zero-padded closed form equals egws.bounds.max_normal_force contact by contact."""
    from egws.bounds import max_normal_force
    from egws.evaluation import closed_form_bounds

    rng = np.random.default_rng(7)
    jacobians = [0.05 * rng.normal(size=(3, n)) for n in (1, 2, 3, 4, 3)]
    jacobians[2][:, 1] = 0.0
    jacobians[4] = np.outer(rng.normal(size=3), rng.normal(size=3)) * 0.01
    normals = np.array([v / np.linalg.norm(v) for v in rng.normal(size=(5, 3))])
    lower = [-rng.uniform(0.5, 2.0, size=(J.shape[1],)) for J in jacobians]
    upper = [rng.uniform(0.5, 2.0, size=(J.shape[1],)) for J in jacobians]
    batched = closed_form_bounds(jacobians, normals, lower, upper)
    single = [max_normal_force(*args) for args in zip(jacobians, normals, lower, upper, strict=True)]
    np.testing.assert_allclose(batched, single, rtol=1e-10, atol=1e-12)
    assert closed_form_bounds([], np.zeros((0, 3)), [], []).shape == (0,)


def test_motor_torque_model_through_the_analyzer(hand, cup_grasp):
    """torque_model='motors' puts the coupled limits on the BH8's four motors (egws.hand.transmission)."""
    joints = GraspAnalyzer(hand, object_path("cup"), force_model="coupled").evaluate(cup_grasp)
    motors = GraspAnalyzer(hand, object_path("cup"), force_model="coupled", torque_model="motors").evaluate(cup_grasp)
    assert motors.force_closure and 0 < motors.q < joints.q  # one motor drives two joints: less than joints alone
    assert motors.limits is not None and joints.limits is not None
    assert motors.limits.normal.shape[1] < joints.limits.normal.shape[1]  # 4 motor rows against 8 joint rows
    with pytest.raises(egws.InvalidInput, match="torque_model='motors' needs force_model='coupled'"):
        GraspAnalyzer(hand, object_path("cup"), force_model="paper", torque_model="motors")
    with pytest.raises(egws.InvalidInput, match="torque_model must be one of"):
        GraspAnalyzer(hand, object_path("cup"), force_model="coupled", torque_model="magic")


def test_a_grasp_without_patches_is_refused_by_a_patch_model(hand, cup):
    """A paper analyzer closes without patch contacts; the coupled one says so instead of scoring closest points."""
    bare = cup.close("spherical", cup.scene.approach_pose("spherical", [0, 0, -1]))
    assert bare.contacts and not bare.patches
    with pytest.raises(egws.InvalidInput, match="closed without patch contacts"):
        GraspAnalyzer(hand, cup.object, force_model="coupled").evaluate(bare)
    assert GraspAnalyzer(hand, cup.object, force_model="coupled", patches=False).evaluate(bare).force_closure
