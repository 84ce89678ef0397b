r"""The rigid statics of a fed torque schedule (:func:`egws.simulate.schedule.schedule_limit`), on a pinch whose
answer is a closed form.

Two contacts at :math:`(\pm a, 0, 0)` push along :math:`\mp x`, each on its own joint at lever :math:`r = 0.05` m
(:math:`\tau_j = r f_{n,j}`), friction :math:`\mu`; the load pushes along +y at the centre. The x balance makes the
normal forces equal, the moment about z makes the tangential forces equal, so with the torques :math:`\tau`
exerted the pinch holds :math:`s \le 2 \mu \tau / r` (20 N per N*m at :math:`\mu = 0.5`). Along the schedule
:math:`\tau(s) = t_0 + (s / S)(t_1 - t_0)` that is the fixed point
:math:`s = c\, t_0 / (1 - c (t_1 - t_0) / S)` with :math:`c = 2 \mu / r`, as long as no joint clamps.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _statics import one_joint_per_contact

import egws
from egws.arrays import frozen
from egws.contacts import Contact
from egws.exceptions import InvalidInput
from egws.simulate.schedule import REACH, schedule_limit
from egws.simulate.squeezing import balancing_squeeze
from egws.simulate.statics import GraspStatics, coupled_hold

LEVER = 0.05
PUSH = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])


def pinch(friction: float = 0.5, tau_max: float = 1.0, a: float = 0.03) -> GraspStatics:
    """The pinch of the module docstring."""
    contacts = tuple(
        Contact((x, 0.0, 0.0), (-np.sign(x), 0.0, 0.0), friction, 1.0, link=f"l{j}") for j, x in enumerate((a, -a))
    )
    return one_joint_per_contact(contacts, LEVER, 0.0, tau_max)


def both(t: float) -> np.ndarray:
    return np.array([t, t])


def test_schedule_ending_at_the_statics_solution_stops_there() -> None:
    """From 0.2 to 0.5 N*m at S = 10 N: s = 20 (0.2 + 0.03 s) gives s = 10 N, the torques' own statics."""
    assert schedule_limit(pinch(), both(0.2), both(0.5), 10.0, PUSH) == pytest.approx(10.0, rel=1e-6)


def test_more_friction_holds_the_extrapolated_schedule_further() -> None:
    r"""Torques of a narrower cone (from 0.2 to 0.4 N*m at S = 6.32 N, what :math:`\mu' = 0.395` holds) on contacts
    with the full :math:`\mu = 0.5`: :math:`s = 4 / (1 - 20 \cdot 0.2 / 6.32) = 10.898` N, 1.72 S; on contacts with
    :math:`\mu' = 0.395` (c = 15.8) the schedule stops at its own S."""
    expected = 4.0 / (1.0 - 20.0 * 0.2 / 6.32)
    assert schedule_limit(pinch(), both(0.2), both(0.4), 6.32, PUSH) == pytest.approx(expected, rel=1e-6)
    assert schedule_limit(pinch(0.395), both(0.2), both(0.4), 6.32, PUSH) == pytest.approx(6.32, rel=1e-6)


def test_a_clamped_joint_bends_the_schedule() -> None:
    """From 0.5 to 0.8 N*m at S = 10 N the unclamped fixed point is 25 N, but both joints reach 1 N*m at 16.67 N;
    from there the torques stay at 1 N*m and the pinch holds 20 N."""
    assert schedule_limit(pinch(), both(0.5), both(0.8), 10.0, PUSH) == pytest.approx(20.0, rel=1e-6)


def test_slack_adds_its_torque_and_an_unbalanced_start_holds_nothing() -> None:
    """Constant 0.4 N*m with 0.05 N*m of slack: 20 x 0.45 = 9 N. Unequal torques 0.2 and 0.3 N*m press unequal
    normal forces that cannot balance in x: nothing holds (0) without slack; 0.05 N*m lets both meet at 0.25."""
    assert schedule_limit(pinch(), both(0.4), both(0.4), 5.0, PUSH, slack=0.05) == pytest.approx(9.0, rel=1e-6)
    unequal = np.array([0.2, 0.3])
    assert schedule_limit(pinch(), unequal, unequal, 5.0, PUSH) == 0.0
    assert schedule_limit(pinch(), unequal, unequal, 5.0, PUSH, slack=0.05) == pytest.approx(5.0, rel=1e-6)


def test_a_schedule_that_outgrows_the_load_is_unbounded() -> None:
    """With limits of 1000 N*m the torques 0.2 + 0.05 s always hold 20 (0.2 + 0.05 s) > s: ``inf`` past REACH."""
    assert schedule_limit(pinch(tau_max=1000.0), both(0.2), both(0.7), 10.0, PUSH) == np.inf
    assert REACH > 1.0


def test_bad_schedule_is_one_line() -> None:
    with pytest.raises(InvalidInput, match="shape"):
        schedule_limit(pinch(), np.zeros(3), both(0.5), 10.0, PUSH)
    with pytest.raises(InvalidInput, match="positive"):
        schedule_limit(pinch(), both(0.2), both(0.5), 0.0, PUSH)
    with pytest.raises(InvalidInput, match="slack"):
        schedule_limit(pinch(), both(0.2), both(0.5), 10.0, PUSH, slack=-1.0)


def test_the_coupled_schedule_of_a_real_grasp_stops_at_its_own_scale() -> None:
    """The box pinch of the paper (Barrett, +-1 N*m): the squeeze to the coupled statics' torques, on the contacts
    they were solved for, holds exactly their s* on the weakest facet (no MuJoCo needed)."""
    from egws.objects import object_path
    from egws.reproduce import CASES, FRICTION, case_pose
    from egws.simulate.statics import grasp_statics

    case = CASES[0]
    hand = egws.barrett_hand(torque_limits=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path(case.object), friction=FRICTION)
    grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
    evaluation = analyzer.evaluate(grasp)
    com = analyzer.object.center_of_mass
    statics = grasp_statics(hand, grasp, evaluation.contacts, FRICTION, com)
    facet = int(evaluation.quality.weakest_facet)
    push = -np.asarray(analyzer.object.normals[facet])
    wrench = np.r_[push, np.cross(np.asarray(analyzer.object.centroids[facet]) - com, push)]
    hold = coupled_hold(statics, wrench)
    squeeze = balancing_squeeze(statics)
    got = schedule_limit(statics, squeeze.torques, hold.torques, hold.scale, wrench)
    assert got == pytest.approx(hold.scale, rel=1e-4)


def test_a_rigid_palm_drops_the_structural_cap() -> None:
    """Make the second contact a palm contact (no joint, structural cap 5 N): the finger's constant 0.4 N*m presses
    8 N, which the capped palm cannot return (nothing holds, 0); a rigid palm (``caps=False``, as MuJoCo's welded
    palm) returns it and the pinch holds 2 x 0.5 x 8 = 8 N."""
    statics = pinch()
    maps = np.array(statics.torque_maps)
    maps[1] = 0.0
    palm = GraspStatics(**{**statics.__dict__, "torque_maps": frozen(maps), "palm": (1,), "palm_max_force": 5.0})
    torques = np.array([0.4, 0.0])
    assert schedule_limit(palm, torques, torques, 5.0, PUSH) == 0.0
    assert schedule_limit(palm, torques, torques, 5.0, PUSH, caps=False) == pytest.approx(8.0, rel=1e-6)


def test_feed_forward_kinds_read_the_result_against_rigid_statics() -> None:
    """The planner benchmark's reading of a feed-forward result (s* = 10 N): 10.2 N is within 5 %; 12 N above it
    but under 1.05 x the slack schedule's 11.8 N is the controller's slack; 13 N above 1.05 x 11 N is beyond rigid
    statics; 5 N with the exact schedule at 5 N agrees with it. 5 N with the exact schedule at 10 N is below rigid
    statics' limit, read on MuJoCo's contacts at the largest load held: they hold 5.2 N (under 1.05 x 5 N: the
    contacts moved), 9.8 N (at least 0.95 s*: another distribution), 7.5 N (both), or were not read."""
    import sys
    from pathlib import Path
    from types import SimpleNamespace

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from _physics_planner import feed_forward_kind, feed_forward_kinds

    def row(
        ratio: float, exact: float = 10.0, slack: float = 10.0, full: float = 10.0, observed: float = float("nan")
    ) -> SimpleNamespace:
        return SimpleNamespace(
            feed_forward_ratio=ratio,
            fed_statics=10.0,
            fed_schedule=exact,
            fed_schedule_slack=slack,
            simulated_statics=full,
            observed_limit=observed,
        )

    rows = [row(1.02), row(1.2, slack=11.8, full=12.0), row(1.3, slack=11.0), row(0.5), row(0.5, exact=5.0)]
    kinds = [feed_forward_kind(r) for r in rows]
    assert kinds == ["within", "slack", "above statics", "below", "below statics"]
    read = [feed_forward_kind(row(0.5, observed=v)) for v in (5.2, 9.8, 7.5)]
    assert read == ["below: moved", "below: distribution", "below: both"]
    assert feed_forward_kind(row(float("nan"))) == "-"
    lines = feed_forward_kinds([*rows, row(float("nan"))])
    assert lines[-1].startswith("consistent with rigid statics") and "2/5 (40 %)" in lines[-1]
    assert "1 / 0" in lines[3]  # the slack row: its load's margin binds (full friction 12 N > 1.01 x 10 N)
