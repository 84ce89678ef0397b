"""What ``egws simulate`` says happened: the squeeze it could find, whether the grasp settled, the exit code."""

from __future__ import annotations

import functools
import io
import json
import warnings

import numpy as np
import pytest
from _statics import one_joint_per_contact

import egws
from egws.arrays import frozen
from egws.cli.common import read_pose
from egws.contacts import Contact
from egws.objects import object_path
from egws.simulate import SimSettings, SimulationError
from egws.simulate.squeezing import balancing_squeeze, best_squeeze, least_violation_squeeze
from egws.simulate.statics import GraspStatics, grasp_statics

#: A force-closure spherical grasp of the shipped cylinder (Barrett, +-1 N*m, friction 0.5; a planner candidate)
#: with no balancing squeeze: no internal force presses all of its contacts within 0.7 of their cones.
CYLINDER_POSE = (
    "-0.07288156407330501,-0.997135497928495,-0.020225636927457075,0.0016259954590942451,0.9556224601270769,"
    "-0.07562257583254843,0.2847225662379503,-0.022889642558385926,-0.28543649261946563,0.0014229530361334203,"
    "0.9583965692163943,-0.07704817776969952,0.0,0.0,0.0,1.0"
)


def synthetic_statics(tau_min: float = -1.0) -> GraspStatics:
    r"""Two contacts at :math:`(0, \pm a, 0)`, both pushing along +x, each on its own joint with a 0.05 m lever
    (:math:`\tau_j = 0.05 f_{n,j}`), limits :math:`[\tau_{\min}, 1]` N*m, about the origin."""
    a, lever = 0.02, 0.05
    contacts = tuple(Contact((0.0, y, 0.0), (1.0, 0.0, 0.0), 0.5, 1.0, link=f"l{j}") for j, y in enumerate((a, -a)))
    return one_joint_per_contact(contacts, lever, tau_min, 1.0)


def test_least_violation_squeeze_of_two_parallel_pushes() -> None:
    r"""Both contacts push along +x: no internal force exists. With :math:`f_n \ge 1` the net force is at least
    (2, 0, 0) N, reached with no tangential force (the moments :math:`\pm a \times x` cancel); scaled until a joint
    reaches 1 N*m at 0.05 m: :math:`\lambda = 20` N per contact, net wrench (40, 0, 0, 0, 0, 0)."""
    statics = synthetic_statics()
    with pytest.raises(SimulationError, match="no balancing squeeze"):
        balancing_squeeze(statics)
    squeeze = best_squeeze(statics)
    assert squeeze.kind == "least violation" and squeeze.to_dict()["kind"] == "least violation"
    np.testing.assert_allclose(squeeze.forces, [[20.0, 0.0, 0.0], [20.0, 0.0, 0.0]], atol=1e-5)
    np.testing.assert_allclose(squeeze.net_wrench, [40.0, 0, 0, 0, 0, 0], atol=1e-4)
    np.testing.assert_allclose(squeeze.torques, [1.0, 1.0], atol=1e-6)
    assert squeeze.min_normal_force == pytest.approx(20.0, abs=1e-5)


def test_no_squeeze_when_a_joint_cannot_push() -> None:
    """With a joint that can only pull (tau_min = 0 and a negative lever), no force presses its contact."""
    with pytest.raises(SimulationError, match="no squeeze") as info:
        least_violation_squeeze(synthetic_statics_without_push())
    assert "\n" not in str(info.value)


@pytest.fixture(scope="module")
def cylinder():
    """The cylinder grasp of :data:`CYLINDER_POSE`: analyzer, grasp and statics."""
    hand = egws.barrett_hand(torque_limits=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path("cylinder"), friction=0.5)
    grasp = analyzer.close("spherical", read_pose(CYLINDER_POSE))
    evaluation = analyzer.evaluate(grasp)
    assert evaluation.force_closure
    statics = grasp_statics(hand, grasp, evaluation.contacts, 0.5, analyzer.object.center_of_mass)
    return analyzer, grasp, statics


def test_a_force_closure_grasp_without_balance_gets_the_least_violation(cylinder) -> None:
    r"""The least-violation squeeze of a real grasp: divided by its smallest normal force it is the optimum of
    :math:`\min \|D \sum_i G_i f_i\|` over :math:`f_n \ge 1` within 0.7 of the cones, so no seeded feasible force
    leaves less; its cones hold; and it is scaled to the limits (one joint at 1 N*m)."""
    _, _, statics = cylinder
    with pytest.raises(SimulationError):
        balancing_squeeze(statics)
    squeeze = best_squeeze(statics)
    assert squeeze.kind == "least violation"
    positions = np.array([c.position for c in statics.contacts])
    lever = np.max(np.linalg.norm(positions - statics.reference, axis=1))
    D = np.r_[np.ones(3), np.full(3, 1.0 / lever)]
    unit = np.asarray(squeeze.forces) / squeeze.min_normal_force
    best = np.linalg.norm(D * statics.wrench(unit))
    assert best > 1e-3  # it does not balance
    mu = 0.7 * statics.friction
    assert np.all(np.linalg.norm(squeeze.forces[:, 1:], axis=1) <= mu * squeeze.forces[:, 0] + 1e-6)
    assert np.max(np.abs(squeeze.torques)) == pytest.approx(1.0, abs=1e-6)
    rng = np.random.default_rng(5)
    k = len(statics.contacts)
    for _ in range(300):
        normal = rng.uniform(1.0, 3.0, size=k)
        angle, radius = rng.uniform(0, 2 * np.pi, size=k), rng.uniform(0, 1, size=k) * mu * normal
        trial = np.column_stack([normal, radius * np.cos(angle), radius * np.sin(angle)])
        assert np.linalg.norm(D * statics.wrench(trial)) >= best - 1e-6


mujoco = pytest.importorskip("mujoco")


def test_the_least_violation_squeeze_is_simulated(cylinder) -> None:
    """The grasp without a balancing squeeze is simulated under its least-violation squeeze: it settles (under
    the break criterion), the report says which squeeze it held and its net wrench, and the load is measured."""
    from egws.simulate import simulate

    analyzer, grasp, _ = cylinder
    report = simulate(analyzer, grasp, loads="none", gravity=(0.0, 0.0, -1.0))
    assert report.status == "settled" and report.measured and report.reason == ""
    assert report.squeeze is not None and report.squeeze.kind == "least violation"
    assert report.drift <= report.settings.break_distance
    (row,) = report.loads
    assert row.simulated is not None and row.force > 0.0
    assert "squeeze (least violation)" in report.table().splitlines()[0]
    assert "net force" in report.table().splitlines()[0]


def test_a_grasp_that_drifts_past_the_break_distance_did_not_settle() -> None:
    """With a break distance of 1e-7 m the box pinch's settling drift (about 1e-5 m) breaks it before any load:
    status "did not settle" with the drift in the reason, every load unsimulated (no force, NaN ratios, no
    feed-forward), and the JSON says so too."""
    from egws.reproduce import CASES, case_pose
    from egws.simulate import simulate

    hand = egws.barrett_hand(torque_limits=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path(CASES[0].object), friction=0.5)
    grasp = analyzer.close(CASES[0].grasp, case_pose(analyzer, CASES[0]))
    settings = SimSettings(break_distance=1e-7)
    report = simulate(analyzer, grasp, loads="weakest", gravity=(0, 0, -1), feed_forward=True, settings=settings)
    assert report.status == "did not settle" and not report.measured
    assert report.drift > 1e-7 and f"{1e3 * report.drift:.3g} mm" in report.reason
    assert len(report.loads) >= 2
    for row in report.loads:
        assert row.simulated is None and row.feed_forward is None and np.isnan(row.force)
        assert all(np.isnan(v) for v in row.ratio.values())
        assert np.isfinite(row.statics) and row.statics > 0.0  # egws's coupled statics are still solved
    data = json.loads(json.dumps(report.to_dict(), allow_nan=False))
    assert data["status"] == "did not settle" and data["reason"] == report.reason
    assert all(row["simulated"] is None for row in data["loads"])
    assert report.table().splitlines()[0].startswith(f"{report.label}: did not settle, no load simulated")


def test_cli_exit_code_three_when_nothing_was_measured(monkeypatch: pytest.MonkeyPatch) -> None:
    """``egws simulate`` exits 3 and prints its JSON when the grasp did not settle (a break distance below the
    drift), and when there is no squeeze at all (a least-violation problem that cannot press every contact)."""
    import egws.simulate
    import egws.simulate.check
    from egws.cli import main

    argv = ["simulate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--loads", "none", "--no-progress"]
    monkeypatch.setattr(egws.simulate, "SimSettings", functools.partial(SimSettings, break_distance=1e-7))
    out = io.StringIO()
    assert main([*argv, "--json"], out) == 3
    assert json.loads(out.getvalue())["status"] == "did not settle"

    def no_squeeze(*args: object) -> None:
        least_violation_squeeze(synthetic_statics_without_push())

    monkeypatch.setattr(egws.simulate.check, "best_squeeze", no_squeeze)
    out = io.StringIO()
    assert main([*argv, "--gravity", "0,0,-1"], out) == 3
    first = out.getvalue().splitlines()[0]
    assert "no squeeze, nothing simulated (no squeeze: no force presses every contact" in first


def synthetic_statics_without_push() -> GraspStatics:
    """:func:`synthetic_statics` with a joint that can only pull against its contact's push."""
    statics = synthetic_statics(tau_min=0.0)
    negative = np.array(statics.torque_maps)
    negative[0, 0, 0] = -0.05
    return GraspStatics(**{**statics.__dict__, "torque_maps": frozen(negative)})


def test_plan_verify_reports_a_grasp_that_did_not_settle(monkeypatch: pytest.MonkeyPatch) -> None:
    """``egws plan --verify`` never fails on what the simulation found: a grasp that did not settle is a verified
    row with its status and reason and no simulated force, the command exits 0, and the text says so."""
    import egws.simulate.check
    from egws.cli import main
    from egws.cli.plan import format_plan

    monkeypatch.setattr(egws.simulate.check, "SimSettings", functools.partial(SimSettings, break_distance=1e-7))
    argv = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "6", "--workers", "1", "--top", "1"]
    out = io.StringIO()
    assert main([*argv, "--verify", "1", "--json"], out) == 0
    summary = json.loads(out.getvalue())
    (verified,) = summary["verified"]
    assert verified["status"] == "did not settle" and verified["simulated"] is None and verified["reason"]
    assert f"simulated #{verified['rank']}: {verified['load']} did not settle, not simulated" in format_plan(summary)
