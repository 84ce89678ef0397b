r"""MuJoCo's contacts read back into statics (:mod:`egws.simulate.observed`), without a physics engine.

On the reproduce box pinch (Barrett, +-1 N*m, friction 0.5): a contact state that is egws's own contacts at the
grasp's joints, with the fed torques at a load :math:`s_{obs}` and the forces of the fed schedule there
(:math:`f_0 + (s_{obs} / s^\star)(f^\star - f_0)`, whose torques are those), is the fed schedule itself: its
torque residual is 0 and without slack it holds exactly the statics' :math:`s^\star` whatever :math:`s_{obs}`; a
probe touching with two rows of the same point and normal, each with half the force (a probe on a tessellation
edge), holds the same; the slack can only add; forces that miss the torques by 0.1 N*m widen it by that much.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _statics import reproduce_pinch

from egws.exceptions import InvalidInput
from egws.simulate import observed as observed_module
from egws.simulate.observed import ContactState, observed_limit, observed_statics, torque_residual


@pytest.fixture(scope="module")
def pinch():
    """The box pinch: hand, grasp, its statics, squeeze and the hold of the push along -x on the facet centre."""
    from egws.simulate.squeezing import balancing_squeeze
    from egws.simulate.statics import coupled_hold

    analyzer, grasp, _, statics = reproduce_pinch()
    hand = analyzer.hand
    squeeze = balancing_squeeze(statics)
    wrench = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    return hand, grasp, statics, squeeze, coupled_hold(statics, wrench), wrench


def own_state(pinch, s_obs: float, rows: list[int] | None = None) -> ContactState:
    """egws's contacts (``rows``: which contact each row is, default one row each; a contact's force shared by its
    rows) at the grasp's joints, with the fed schedule's torques and forces at ``s_obs`` [N]."""
    _, grasp, statics, squeeze, hold, _ = pinch
    rows = list(range(len(statics.contacts))) if rows is None else rows
    forces = statics.world_forces(squeeze.forces + (s_obs / hold.scale) * (hold.forces - squeeze.forces))
    share = np.array([rows.count(i) for i in rows], dtype=float)
    return ContactState(
        probes=np.array(rows),
        positions=np.array([statics.contacts[i].position for i in rows]),
        normals=np.array([statics.contacts[i].normal for i in rows]),
        forces=forces[rows] / share[:, None],
        joints=np.asarray(grasp.q, dtype=float),
        torques=hold.feed_forward(squeeze, s_obs),
    )


def test_own_contacts_hold_the_statics_scale(pinch, monkeypatch: pytest.MonkeyPatch) -> None:
    hand, grasp, statics, squeeze, hold, wrench = pinch
    assert np.isfinite(hold.scale) and hold.scale > 0.0
    monkeypatch.setattr(observed_module, "TORQUE_SLACK", 0.0)
    for fraction in (0.0, 0.5, 1.0):
        s_obs = fraction * hold.scale
        state = own_state(pinch, s_obs)
        rebuilt = observed_statics(hand, grasp, statics, state, statics.palm_max_force)
        np.testing.assert_allclose(rebuilt.torque_maps, statics.torque_maps, atol=1e-12)
        assert torque_residual(rebuilt, state) < 1e-6
        assert observed_limit(rebuilt, state, squeeze, hold, s_obs, wrench) == pytest.approx(hold.scale, rel=1e-5)
    doubled = own_state(pinch, 0.0, rows=[0, *range(len(statics.contacts))])
    rebuilt = observed_statics(hand, grasp, statics, doubled, statics.palm_max_force)
    assert torque_residual(rebuilt, doubled) < 1e-6
    assert observed_limit(rebuilt, doubled, squeeze, hold, 0.0, wrench) == pytest.approx(hold.scale, rel=1e-5)


def test_slack_only_adds_and_no_hold_is_nan(pinch) -> None:
    hand, grasp, statics, squeeze, hold, wrench = pinch
    state = own_state(pinch, 0.0)
    rebuilt = observed_statics(hand, grasp, statics, state, statics.palm_max_force)
    assert observed_limit(rebuilt, state, squeeze, hold, 0.0, wrench) >= hold.scale * (1.0 - 1e-6)
    off = replace(state, torques=np.asarray(state.torques) + 0.1 * (np.arange(len(state.torques)) == 1))
    assert torque_residual(rebuilt, off) == pytest.approx(0.1, abs=1e-6)
    unbounded = type(hold)(float("inf"), hold.forces, hold.torques)
    assert np.isnan(observed_limit(rebuilt, state, squeeze, unbounded, 0.0, wrench))


def test_turns_and_probe_forces() -> None:
    """Rows 0 and 1 on probe 0, row 2 on probe 2 of 3: their forces add up per probe; a normal tilted by 0.1 rad
    about y from +z turns 0.1 rad."""
    from egws.contacts import Contact
    from egws.simulate.statics import GraspStatics

    contacts = tuple(Contact((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.5, 1.0) for _ in range(3))
    statics = GraspStatics(
        contacts, np.zeros((3, 6, 3)), np.zeros((3, 3, 1)), np.zeros(1), np.ones(1), (), 1.0, ("j",), np.zeros(3)
    )
    tilted = (np.sin(0.1), 0.0, np.cos(0.1))
    state = ContactState(
        probes=np.array([0, 0, 2]),
        positions=np.zeros((3, 3)),
        normals=np.array([(0.0, 0.0, 1.0), tilted, (0.0, 0.0, 1.0)]),
        forces=np.array([(1.0, 0.0, 2.0), (0.5, 0.0, 3.0), (0.0, 0.0, 4.0)]),
        joints=np.zeros(1),
        torques=np.zeros(1),
    )
    np.testing.assert_allclose(state.turns(statics), [0.0, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(state.probe_forces(3), [(1.5, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 0.0, 4.0)])
    with pytest.raises(InvalidInput, match="contact state"):
        ContactState(np.array([0]), np.zeros((2, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros(1))
