"""The hold test: analytic capacities of a two-contact pinch, the analyzer's capacities, MuJoCo's outcome, the CLI."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import egws
from egws.contacts import Contact
from egws.exceptions import InvalidInput
from egws.gws import GraspWrenchSpace
from egws.objects import object_path
from egws.simulate.hold import (
    HOLD_DIRECTIONS,
    HOLD_PRESETS,
    HoldSettings,
    direction_capacities,
    hold_capacities,
    hold_settings,
    predict_hold,
)

TAU, LEVER, MU, HALF = 1.0, 0.08, 0.5, 0.03


def pinch_space(aggregation: str) -> GraspWrenchSpace:
    """Two fingertips pinching a box at x = -+3 cm, each a 1 N*m joint 8 cm away: f_max = tau / r = 12.5 N."""
    f_max = TAU / LEVER
    contacts = (
        Contact([-HALF, 0.0, 0.0], [1.0, 0.0, 0.0], MU, f_max),
        Contact([HALF, 0.0, 0.0], [-1.0, 0.0, 0.0], MU, f_max),
    )
    return GraspWrenchSpace.build(contacts, np.zeros(3), aggregation, 8, 0.05)


@pytest.mark.parametrize("method", ["lp", "hull"])
def test_pinch_capacities_are_the_torque_limited_forces(method: str) -> None:
    r"""Capacities of the pinch, by hand.

    Along +-x one finger pushes alone: f_max = 12.5 N under both aggregations. Along y or z both fingers must
    press equally (their normal forces cancel) and friction carries the load: with l1 (sum f_n / f_max <= 1)
    each presses f_max / 2, so mu f_max = 6.25 N; with linf each presses f_max: 2 mu f_max = 12.5 N (the
    8-edge pyramid has edges along y and z, so the linearised set is exact there).
    """
    f_max = TAU / LEVER
    np.testing.assert_allclose(
        direction_capacities(pinch_space("l1"), method), [f_max, f_max] + [MU * f_max] * 4, rtol=1e-6
    )
    np.testing.assert_allclose(direction_capacities(pinch_space("linf"), method), [f_max] * 6, rtol=1e-6)


def test_pinch_passes_below_its_capacity_and_fails_above() -> None:
    """At 0.9 of mu f_max every push passes; at 1.1 of it the four friction pushes fail and +-x still pass."""
    capacity = direction_capacities(pinch_space("l1"), "lp")
    weakest = MU * TAU / LEVER
    below = predict_hold(capacity, HoldSettings(mass=0.9 * weakest / 10.0, accel=10.0))
    above = predict_hold(capacity, HoldSettings(mass=1.1 * weakest / 10.0, accel=10.0))
    assert all(d.predicted for d in below)
    assert [d.predicted for d in above] == [True, True, False, False, False, False]
    assert [d.direction for d in above] == list(HOLD_DIRECTIONS)


def test_settings_validate_and_presets_override() -> None:
    assert HoldSettings().force == pytest.approx(1.0)
    with pytest.raises(InvalidInput, match="mass"):
        HoldSettings(mass=-1.0)
    with pytest.raises(InvalidInput, match="accel"):
        HoldSettings(accel=float("nan"))
    bench = hold_settings("dexgraspbench", mass=0.03)
    assert bench.mass == 0.03 and bench.translation == HOLD_PRESETS["dexgraspbench"].translation
    with pytest.raises(InvalidInput, match="preset"):
        hold_settings("nope")


@pytest.fixture(scope="module")
def box_pinch():
    """The reproduce box pinch (Barrett, +-1 N*m, friction 0.5, coupled model)."""
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose

    case = CASES[0]
    hand = egws.barrett_hand(torque_limits=TORQUE_LIMIT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path(case.object), friction=FRICTION)
    return analyzer, analyzer.close(case.grasp, case_pose(analyzer, case))


def test_capacities_are_the_allowable_weights_of_each_direction(box_pinch) -> None:
    """The six capacities are g m_max(d) of egws.gravity along each axis, the same model as Q.

    They are read from Q's own axis rays (another Clarabel program than gravity's one-ray SOCPs): equal to the
    solver's tolerance (gaps of 1e-8), not to the last bits.
    """
    analyzer, grasp = box_pinch
    evaluation = analyzer.evaluate(grasp)
    expected = [
        analyzer.gravity(evaluation, direction=np.array(d), worst=False).allowable_mass * 9.80665
        for d in HOLD_DIRECTIONS.values()
    ]
    # Q's own axis rays against the gravity SOCP: two Clarabel programs of one capacity, equal to solver tolerance
    np.testing.assert_allclose(hold_capacities(analyzer, evaluation), expected, rtol=1e-7)
    assert min(expected) > 0.0


def test_mujoco_agrees_on_both_sides_of_the_capacities(box_pinch) -> None:
    """A force between the weakest and the strongest capacity: MuJoCo holds exactly the pushes egws predicts."""
    pytest.importorskip("mujoco")
    from egws.simulate.hold import hold_test

    analyzer, grasp = box_pinch
    capacity = hold_capacities(analyzer, analyzer.evaluate(grasp))
    force = 1.5 * capacity.min()
    assert force < capacity.max()  # some pushes must pass and some fail
    report = hold_test(analyzer, grasp, HoldSettings(mass=force / 10.0))
    predicted = [d.predicted for d in report.directions]
    assert True in predicted and False in predicted
    assert [d.simulated for d in report.directions] == predicted
    assert report.simulated is False and report.predicted is False


def test_simulated_squeeze_presses_every_contact_fully_engaged(box_pinch, monkeypatch: pytest.MonkeyPatch) -> None:
    """A MuJoCo probe touches whatever its contact's engagement: with one contact faded to w = 0.5 (egws's statics
    would pay 2 f for its force), the hold test's squeeze is solved on the contacts at weight 1, row for row the
    statics of the unfaded grasp."""
    pytest.importorskip("mujoco")
    from dataclasses import replace
    from types import SimpleNamespace

    import egws.simulate.squeezing as squeezing_module
    from egws.simulate.hold import simulate_hold
    from egws.simulate.statics import grasp_statics

    analyzer, grasp = box_pinch
    contacts = analyzer.evaluate(grasp, metrics=False).contacts
    faded = SimpleNamespace(contacts=tuple(replace(c, engagement=0.5) if i == 0 else c for i, c in enumerate(contacts)))
    seen = []

    class Stop(Exception):
        pass

    def capture(statics, *args, **kwargs):
        seen.append(statics)
        raise Stop

    monkeypatch.setattr(squeezing_module, "balancing_squeeze", capture)
    with pytest.raises(Stop):
        simulate_hold(analyzer, grasp, faded, HoldSettings())
    unfaded = grasp_statics(
        analyzer.hand, grasp, contacts, analyzer.friction, analyzer.object.center_of_mass, analyzer.palm_max_force
    )
    np.testing.assert_allclose(seen[0].torque_maps, unfaded.torque_maps)
    assert seen[0].caps == ()


def test_cli_hold_json_has_six_entries(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mujoco")
    from egws.cli import main

    code = main(["simulate", "--object", "box", "--grasp", "pinch", "--test", "hold", "--mass", "2", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert [row["direction"] for row in data["hold"]] == list(HOLD_DIRECTIONS)
    for row in data["hold"]:
        assert row["predicted"] in ("pass", "fail") and row["simulated"] in ("pass", "fail")
        assert row["predicted"] == ("pass" if row["capacity"] >= 20.0 else "fail")
    assert data["force"] == pytest.approx(20.0)


def test_cli_bad_hold_numbers_exit_two(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("mujoco")
    from egws.cli import main

    assert main(["simulate", "--object", "box", "--grasp", "pinch", "--test", "hold", "--angle", "-3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "angle" in err and "\n" not in err
    assert math.isclose(HoldSettings().angle, math.radians(15.0))


def test_plan_hold_column_is_the_capacity_against_m_a(capsys: pytest.CaptureFixture[str]) -> None:
    from egws.cli import main

    argv = ["plan", "--object", "box", "--hand", "panda", "--grasp", "parallel", "--samples", "4", "--workers", "1"]
    assert main([*argv, "--mass", "0.5", "--accel", "12", "--top", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["hold_force"] == pytest.approx(6.0)
    for row in data["top"]:
        assert row["hold"] == ("pass" if (row["hold_capacity"] or 0.0) >= 6.0 else "fail")
    assert main([*argv, "--refine", "-1"]) == 2
    assert main([*argv, "--export", "nope", "x"]) == 2


def test_cli_hold_options_reach_the_settings() -> None:
    """--preset, --mass, --accel, --translation and --angle [deg] arrive in the HoldSettings given to hold_test."""
    from egws.cli import build_parser
    from egws.cli.simulate import hold_settings_of

    base = ["simulate", "--object", "box", "--grasp", "pinch", "--test", "hold"]
    args = build_parser(["simulate"]).parse_args([*base, "--preset", "dexgraspbench", "--accel", "9"])
    assert hold_settings_of(args) == HoldSettings(mass=0.1, accel=9.0, translation=0.10, angle=math.pi)
    args = build_parser(["simulate"]).parse_args([*base, "--mass", "0.3", "--translation", "0.05", "--angle", "10"])
    assert hold_settings_of(args) == HoldSettings(mass=0.3, translation=0.05, angle=math.radians(10.0))


def test_cli_plan_sampler_refine_and_export(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    """--sampler guided gives the guided candidates; --refine K refines K rows (never a lower Q); --export writes."""
    from egws.cli import main
    from egws.planning import sample_candidates
    from egws.planning.evaluate import AnalyzerSpec, analyzer_for

    argv = ["plan", "--object", "box", "--hand", "panda", "--grasp", "parallel", "--samples", "3", "--workers", "1"]
    assert main([*argv, "--sampler", "guided", "--top", "3", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    scene = analyzer_for(AnalyzerSpec(hand="panda", object="box")).scene
    guided = {c.id for c in sample_candidates(3, ("parallel",), sampler="guided", scene=scene)}
    assert plain["sampler"] == "guided" and {row["id"] for row in plain["top"]} == guided
    extra = ["--refine", "1", "--refine-steps", "1", "--export", "dexgraspbench", str(tmp_path)]
    assert main([*argv, "--sampler", "guided", "--top", "3", "--json", *extra]) == 0
    refined = json.loads(capsys.readouterr().out)
    assert refined["refined_rows"] == 1 and plain["refined_rows"] == 0
    before = {row["id"]: row["q"] for row in plain["top"]}
    assert all(row["q"] >= before[row["id"]] for row in refined["top"])
    files = sorted(tmp_path.glob("*.npy"))
    assert files and len(files) <= sum(row["force_closure"] for row in refined["top"])  # no squeeze: not written
    assert "squeeze_qpos" in np.load(files[0], allow_pickle=True).item()
