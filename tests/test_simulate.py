"""The MuJoCo physics check: model, balancing squeeze, feed-forward statics, bisection, errors and the CLI."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
from _statics import reproduce_pinch

import egws
from egws.exceptions import InvalidInput
from egws.objects import object_path
from egws.simulate import MISSING_EXTRA, SimSettings, SimulationError
from egws.simulate.loads import check_selection
from egws.simulate.servo import bisect

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def pinch():
    """The reproduce box pinch (Barrett, +-1 N*m, friction 0.5): analyzer, grasp, egws's evaluations, statics."""
    return reproduce_pinch()


def test_import_egws_does_not_import_mujoco() -> None:
    code = "import sys, egws, egws.simulate; print('mujoco' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


def test_missing_mujoco_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    from egws.simulate import require_mujoco

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    with pytest.raises(SimulationError) as info:
        require_mujoco()
    assert str(info.value) == MISSING_EXTRA
    assert "\n" not in str(info.value)


def test_bisect_brackets_a_threshold_to_one_percent() -> None:
    """A trial that holds below 3.7 N: from a guess of 1 N the bracket closes on 3.7 within 1 %."""
    result = bisect(lambda s: s <= 3.7, 1.0, 0.01, 16)
    assert result.low <= 3.7 < result.high
    assert result.high - result.low <= 0.01 * result.high
    assert bisect(lambda s: True, 1.0, 0.01, 4).force == np.inf
    assert bisect(lambda s: False, 1.0, 0.01, 4).force == 0.0


def test_model_builds_at_the_grasp_pose(pinch) -> None:
    """Root body at the grasp's base pose, one clamped servo per joint, each probe's surface at its contact."""
    from egws.simulate.model import build_model

    analyzer, grasp, predictions, _ = pinch
    settings = SimSettings()
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, 0.5, settings)
    model = sim.model
    assert model.nu == len(analyzer.hand.joint_names)
    np.testing.assert_allclose(
        model.actuator_forcerange[sim.actuators], np.c_[analyzer.hand.tau_min, analyzer.hand.tau_max]
    )
    data = mujoco.MjData(model)
    data.qpos[sim.qpos] = sim.q
    mujoco.mj_forward(model, data)
    (root,) = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0 and b != sim.object_body]
    np.testing.assert_allclose(data.xpos[root], np.asarray(grasp.base_pose)[:3, 3], atol=1e-12)
    assert len(sim.probes) == len(predictions.contacts)
    for probe, contact in zip(sim.probes, predictions.contacts, strict=True):
        centre = data.geom_xpos[probe]
        np.testing.assert_allclose(centre, contact.position - settings.probe_radius * contact.normal, atol=1e-9)
        gap = min(mujoco.mj_geomDistance(model, data, probe, g, 0.01, None) for g in sim.object_geoms)
        assert abs(gap) < 1e-7


def test_squeeze_balances_and_holds(pinch) -> None:
    """Net wrench ~ 0, torques within the limits, friction within 0.7 of the cone; MuJoCo settles < 0.1 mm."""
    from egws.simulate.model import build_model
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze

    analyzer, grasp, predictions, statics = pinch
    squeeze = balancing_squeeze(statics, cone_fraction=0.7)
    assert np.abs(squeeze.net_wrench).max() < 1e-6
    assert squeeze.min_normal_force > 1.0
    hand = analyzer.hand
    assert np.all(squeeze.torques <= hand.tau_max + 1e-7) and np.all(squeeze.torques >= hand.tau_min - 1e-7)
    tangential = np.linalg.norm(squeeze.forces[:, 1:], axis=1)
    assert np.all(tangential <= 0.7 * 0.5 * squeeze.forces[:, 0] + 1e-7)
    assert set(squeeze.to_dict()["joint_torques"]) == set(hand.joint_names)
    sim = build_model(hand, grasp, analyzer.object, predictions.contacts, 0.5, SimSettings())
    rest = Simulator(sim, squeeze.torques, SimSettings()).settled
    assert rest.drift < 1e-4
    np.testing.assert_allclose(rest.torques, squeeze.torques, atol=0.02)


def test_feed_forward_holds_the_coupled_force(pinch) -> None:
    """The box pinch's weakest push: the statics SOCP is egws's s_f; fed forward and under the squeeze alone."""
    from egws.simulate.check import _run_load
    from egws.simulate.loads import facet_load
    from egws.simulate.model import build_model
    from egws.simulate.observed import observed_statics
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze

    analyzer, grasp, predictions, statics = pinch
    settings = SimSettings()
    forces = predictions.facet_forces
    assert not np.isnan(forces["coupled"]).any() and not np.isnan(forces["paper_linf"]).any()  # every facet solved
    facet = int(predictions.coupled_evaluation.quality.weakest_facet)
    load = facet_load(analyzer.object, facet, "weakest coupled", forces)
    squeeze = balancing_squeeze(statics)
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, 0.5, settings)
    simulator = Simulator(sim, squeeze.torques, settings)

    def rebuild(state):  # noqa: ANN001, ANN202
        return observed_statics(analyzer.hand, grasp, statics, state, statics.palm_max_force)

    result = _run_load(simulator, (statics, statics, statics), squeeze, load, True, settings, rebuild)
    # MuJoCo's contacts at the largest load that held: every probe touches, hardly turned, and their own statics
    # holds the statics' s* (the feed-forward is within +-5 %, so the contacts neither moved nor redistributed)
    assert result.observed_lost == () and result.observed_turn < np.radians(1.0)
    assert 0.95 <= result.observed_limit / result.fed_statics <= 1.05
    assert result.statics == pytest.approx(load.predicted["coupled"], rel=1e-6)  # the SOCP is egws's s_f
    assert result.simulated_statics == result.statics == result.fed_statics  # no crease, nothing fading
    assert result.feed_forward_ratio == pytest.approx(result.feed_forward_q_ratio)
    assert 0.95 <= result.feed_forward_ratio <= 1.05
    assert result.simulated.force <= 1.05 * load.predicted["coupled"]


@pytest.mark.parametrize(
    "label",
    [
        "T1 box pinch (stable)",
        "T2 box spherical (stable)",
        "T1 cup spherical (stable)",
        "T1 cylinder spherical (stable)",
    ],
)
def test_feed_forward_is_within_five_percent_on_every_load(label: str) -> None:
    """Issue 8's target: with the coupled torques fed forward, every load breaks within +-5 % of egws's coupled s_f.

    The loads of ``benchmarks/validate_physics.py`` for one grasp: each model's weakest facet, the weakest facet on
    each side and gravity along -z. They include the three that missed before the feed-forward impedance and its
    tighter break criterion (the box pinch's push up at 0.88, the cup's rim pushes at 1.05 and 1.06) and the box
    spherical push that a pure torque source lets creep (0.79).
    """
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose
    from egws.simulate.check import Predictions, _feed_forward, _loads
    from egws.simulate.model import build_model
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze
    from egws.simulate.statics import coupled_hold, grasp_statics

    (case,) = [c for c in CASES if c.label == label]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(
            egws.barrett_hand(torque_limits=TORQUE_LIMIT), object_path(case.object), friction=FRICTION
        )
        grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
    predictions = Predictions(analyzer, grasp)
    settings = SimSettings()
    statics = grasp_statics(analyzer.hand, grasp, predictions.contacts, FRICTION, analyzer.object.center_of_mass)
    squeeze = balancing_squeeze(statics, settings.squeeze_cone_fraction)
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, FRICTION, settings)
    simulator = Simulator(sim, squeeze.torques, settings)
    ratios = {}
    for load in _loads(predictions, "weakest+faces", np.array([0.0, 0.0, -1.0])):
        fed, _ = _feed_forward(simulator, coupled_hold(statics, load.wrench), squeeze, load, settings, statics)
        assert fed is not None
        ratios[load.label] = fed.force / load.predicted["coupled"]
    assert len(ratios) >= 7
    assert all(0.95 <= r <= 1.05 for r in ratios.values()), ratios


def test_simulated_statics_near_creases() -> None:
    """The marginal box pinch touches near the box's edges, where the coupled model narrows the friction (the
    crease margin): the statics of the contacts as simulated have the analyzer's friction 0.5 and engagement 1 on
    every contact, so they hold at least egws's s* (more friction never lowers the
    SOCP's maximum) and equal the margin-free model's s* (the analyzer with ``crease_radius=0``) on the weakest
    facet."""
    from egws.reproduce import CASES, case_pose
    from egws.simulate.check import Predictions, _simulated_statics
    from egws.simulate.statics import coupled_hold, grasp_statics

    case = next(c for c in CASES if c.label == "T2 box pinch (marginal)")
    hand = egws.barrett_hand(torque_limits=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path("box"), friction=0.5)
        plain = egws.GraspAnalyzer(hand, object_path("box"), friction=0.5, crease_radius=0.0)
    grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
    predictions = Predictions(analyzer, grasp)
    com = analyzer.object.center_of_mass
    statics = grasp_statics(hand, grasp, predictions.contacts, 0.5, com)
    fed = _simulated_statics(predictions, grasp, statics)
    assert fed is not statics and min(statics.friction) < 0.5
    np.testing.assert_array_equal(fed.friction, 0.5)
    assert all(c.engagement == 1.0 for c in fed.contacts)
    evaluation = plain.evaluate(grasp)
    facet = int(evaluation.quality.weakest_facet)
    push = -np.asarray(analyzer.object.normals[facet])
    arm = np.asarray(analyzer.object.centroids[facet]) - com
    wrench = np.r_[push, np.cross(arm, push)]
    s_margin, s_fed = coupled_hold(statics, wrench).scale, coupled_hold(fed, wrench).scale
    assert s_fed >= s_margin * (1 - 1e-7)
    if all(c.engagement == 1.0 for c in evaluation.contacts):
        assert s_fed == pytest.approx(evaluation.quality.facet_forces[facet], rel=1e-5)


def test_simulated_statics_engage_every_contact(pinch) -> None:
    """A probe touches whatever its contact's engagement: the squeeze and the fed statics take every contact at
    weight 1. With one contact made to fade to w = 0.5, egws's statics pay 2 f for its force (its torque rows
    doubled, its normal force capped at F w / (1 - w) = F); the fed and the simulated statics are those of the
    contacts before the fading, row for row, and the squeeze solved on them is the squeeze of the unfaded grasp."""
    from dataclasses import replace
    from types import SimpleNamespace

    from egws.simulate.check import _simulated_statics, _touching_statics
    from egws.simulate.squeezing import balancing_squeeze
    from egws.simulate.statics import grasp_statics

    analyzer, grasp, predictions, statics = pinch
    faded = tuple(replace(c, engagement=0.5) if i == 0 else c for i, c in enumerate(predictions.contacts))
    fading = SimpleNamespace(
        contacts=faded,
        hand=predictions.hand,
        friction=predictions.friction,
        object=predictions.object,
        palm_max_force=predictions.palm_max_force,
    )
    egws_statics = grasp_statics(analyzer.hand, grasp, faded, 0.5, analyzer.object.center_of_mass)
    np.testing.assert_allclose(egws_statics.torque_maps[0], 2.0 * statics.torque_maps[0])
    assert egws_statics.caps
    for restated in (_simulated_statics(fading, grasp, egws_statics), _touching_statics(fading, grasp, egws_statics)):
        assert restated is not egws_statics and restated.caps == ()
        np.testing.assert_allclose(restated.torque_maps, statics.torque_maps)
    expected = balancing_squeeze(statics)
    got = balancing_squeeze(_touching_statics(fading, grasp, egws_statics))
    np.testing.assert_allclose(got.torques, expected.torques, atol=1e-6)


def test_bad_input_is_one_line() -> None:
    for bad in ({"contacts": "mesh"}, {"timestep": -1.0}, {"squeeze_cone_fraction": 1.5}, {"bracket_factor": 1.0}):
        with pytest.raises(InvalidInput) as info:
            SimSettings(**bad)
        assert "\n" not in str(info.value)
    for bad_loads in ("strongest", 0, "weakest+x"):
        with pytest.raises(InvalidInput):
            check_selection(bad_loads)
    assert check_selection("3") == 3
    assert check_selection("weakest+faces") == "weakest+faces"


def test_cli_bad_loads_exit_two(capsys: pytest.CaptureFixture[str]) -> None:
    from egws.cli import main

    status = main(["simulate", "--object", "box", "--grasp", "pinch", "--loads", "strongest"], io.StringIO())
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "loads must be" in err


def test_cli_json_gravity_only(capsys: pytest.CaptureFixture[str]) -> None:
    """``egws simulate --loads none --gravity 0,0,-1 --json``: one load, its three predictions and the squeeze."""
    from egws.cli import main

    out = io.StringIO()
    argv = ["simulate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--loads", "none"]
    status = main([*argv, "--gravity", "0,0,-1", "--json", "--no-progress"], out)
    assert status == 0, capsys.readouterr().err
    data = json.loads(out.getvalue())
    assert len(data["loads"]) == 1
    row = data["loads"][0]
    assert row["kind"] == "gravity"
    assert set(row["predicted"]) == {"coupled", "paper_l1", "paper_linf"}
    assert row["simulated"]["force"] > 0.0
    assert abs(sum(data["squeeze"]["net_wrench"])) < 1e-5
    assert (data["status"], data["reason"], data["squeeze"]["kind"]) == ("settled", "", "balanced")


def test_cup_pieces_follow_the_surface() -> None:
    """Every convex piece of the (non-convex) cup stays inside the wall; its facets' centroids lie on a piece.

    For 40 facets, the centroid is on the boundary of some piece (largest hull-plane distance 0 within 1e-9 m) and
    the point 0.1 mm outside the surface along the outward normal is outside every piece.
    """
    from scipy.spatial import ConvexHull

    from egws.simulate.shapes import collision_pieces, is_convex

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        cup = egws.load_object(object_path("cup"))
    box = egws.load_object(object_path("box"))
    assert is_convex(box) and len(collision_pieces(box, 2e-3)) == 1
    assert not is_convex(cup)
    planes = [ConvexHull(p).equations for p in collision_pieces(cup, 2e-3)]
    facets = np.random.default_rng(0).choice(np.flatnonzero(cup.valid), 40, replace=False)
    for f in facets:
        centre, outward = cup.centroids[f], cup.normals[f]
        depth = [float(np.max(eq[:, :3] @ centre + eq[:, 3])) for eq in planes]
        assert min(abs(d) for d in depth) < 1e-9
        outside = centre + 1e-4 * outward
        assert all(np.max(eq[:, :3] @ outside + eq[:, 3]) > 0.0 for eq in planes)


def test_links_near_the_object_are_reported(pinch) -> None:
    """The Barrett knuckle housings sit 1 mm above the box top after approach_pose: reported, not egws contacts."""
    from egws.simulate.check import _unexpected
    from egws.simulate.model import build_model
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze

    analyzer, grasp, predictions, statics = pinch
    settings = SimSettings()
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, 0.5, settings)
    simulator = Simulator(sim, balancing_squeeze(statics).torques, settings)
    near = dict(_unexpected(simulator, predictions.contacts, settings))
    assert set(near) == {"f1_knuckle", "f2_knuckle", "f3_knuckle"}
    assert all(0.0 < d < 2e-3 for d in near.values())


def test_model_builds_for_a_hand_with_mesh_geometry() -> None:
    """Any URDF hand egws loads: the Allegro's package:// meshes resolve and its grasp compiles with its servos."""
    from egws.hand.registry import load_hand
    from egws.simulate.check import Predictions
    from egws.simulate.hand_spec import mujoco_urdf
    from egws.simulate.model import build_model

    hand = load_hand("allegro")
    assert hand.source is not None
    text = mujoco_urdf(hand.source)
    assert "package://" not in text and "<compiler" in text
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path("box"), friction=0.5)
    grasp = analyzer.close("power", analyzer.scene.approach_pose("power", (0.0, 0.0, -1.0)))
    contacts = Predictions(analyzer, grasp).contacts
    sim = build_model(hand, grasp, analyzer.object, contacts, 0.5, SimSettings())
    assert sim.model.nu == len(hand.joint_names) and len(sim.probes) == len(contacts) > 0


def test_squeeze_needs_no_physics_engine(pinch, monkeypatch: pytest.MonkeyPatch) -> None:
    """``egws.simulate.squeeze`` solves the SOCP alone: it runs with mujoco unimportable and balances the box."""
    from egws.simulate import squeeze

    analyzer, grasp, _, _ = pinch
    monkeypatch.setitem(sys.modules, "mujoco", None)
    result = squeeze(analyzer, grasp)
    assert np.abs(result.net_wrench).max() < 1e-6
    assert set(result.joint_torques) == set(analyzer.hand.joint_names)


def test_simulate_refuses_bad_gravity_and_empty_grasps(pinch) -> None:
    """A zero gravity direction is InvalidInput; a hand that closed on nothing is one SimulationError line."""
    from egws.simulate import simulate

    analyzer, grasp, _, _ = pinch
    with pytest.raises(InvalidInput, match="gravity must be"):
        simulate(analyzer, grasp, gravity=(0.0, 0.0, 0.0))
    far = np.array(grasp.palm_pose, dtype=float)
    far[:3, 3] += np.asarray(grasp.palm_pose)[:3, 2] * -0.5  # half a metre back along the approach: nothing to touch
    empty = analyzer.close(grasp.preshape, far)
    assert not empty.contacts
    with pytest.raises(SimulationError) as info:
        simulate(analyzer, empty, loads="none")
    assert "no contact" in str(info.value) and "\n" not in str(info.value)


def test_probe_friction_is_the_contacts_friction(pinch) -> None:
    """The probes take priority over the object, so a probe's friction is its contact's in MuJoCo (without the
    priority MuJoCo takes the larger of the two geoms', 0.5); ``None`` restores the analyzer's, and the settled
    state (settled under 0.5) is the same either way."""
    from egws.simulate.model import build_model
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze

    analyzer, grasp, predictions, statics = pinch
    settings = SimSettings()
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, 0.5, settings)
    simulator = Simulator(sim, balancing_squeeze(statics).torques, settings)
    rest = simulator.settled.state.copy()
    wanted = np.linspace(0.2, 0.4, len(sim.probes))
    simulator.set_probe_friction(wanted)
    touching = {g: i for i, g in enumerate(sim.probes)}

    def contact_friction() -> dict[int, float]:
        simulator.holds(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.0)
        data = simulator.data
        return {
            touching[g]: float(c.friction[0])
            for c in data.contact[: data.ncon]
            for g in (c.geom1, c.geom2)
            if g in touching
        }

    got = contact_friction()
    assert got and all(value == pytest.approx(wanted[i]) for i, value in got.items())
    simulator.set_probe_friction(None)
    assert all(value == pytest.approx(0.5) for value in contact_friction().values())
    np.testing.assert_array_equal(simulator.settled.state, rest)
    with pytest.raises(InvalidInput, match="shape"):
        simulator.set_probe_friction(np.ones(len(sim.probes) + 1))
    with pytest.raises(InvalidInput, match="feed_forward_friction"):
        SimSettings(feed_forward_friction="half")


def test_contact_state_reproduces_the_servo_torques_and_balances(pinch) -> None:
    """At rest under the squeeze, and at the end of a trial run with ``observe`` (a 1 uN push), MuJoCo's probe
    forces read back (object frame, on the object) push into the object, balance (no load: net force ~ 0) and make
    the servos' torques through the hand's Jacobians at MuJoCo's joints (J^T f)."""
    from egws.simulate.model import build_model
    from egws.simulate.observed import observed_statics, torque_residual
    from egws.simulate.servo import Simulator
    from egws.simulate.squeezing import balancing_squeeze

    analyzer, grasp, predictions, statics = pinch
    settings = SimSettings()
    sim = build_model(analyzer.hand, grasp, analyzer.object, predictions.contacts, 0.5, settings)
    simulator = Simulator(sim, balancing_squeeze(statics).torques, settings)
    at_rest = simulator.contact_state(simulator.settled.state)
    assert simulator.holds(np.zeros(3), np.array([0.0, 0.0, 1.0]), 1e-6, observe=True)
    for state in (at_rest, simulator.observed):
        assert set(state.probes.tolist()) == set(range(len(predictions.contacts)))
        assert np.max(state.turns(statics)) < np.radians(1.0)
        rebuilt = observed_statics(analyzer.hand, grasp, statics, state, statics.palm_max_force)
        frames = np.stack([np.column_stack([c.normal, *c.frame()]) for c in rebuilt.contacts])
        local = np.einsum("kxc,kx->kc", frames, state.forces)  # contact-frame components
        assert np.all(local[:, 0] > 0.0)
        np.testing.assert_allclose(rebuilt.wrench(local)[:3], 0.0, atol=1e-3 * np.abs(state.forces).sum())
        # to 0.02 N*m, as the settled servos hold the squeeze (test_squeeze_balances_and_holds; at rest the spread
        # joints differ by about 0.012 N*m, the other six by under 0.003)
        np.testing.assert_allclose(rebuilt.torques(local), state.torques, atol=0.02)
        assert torque_residual(rebuilt, state) == pytest.approx(np.max(np.abs(rebuilt.torques(local) - state.torques)))
