"""The BH8's motors: transmission, motor torque limits on the contact forces, and Q under them."""

from __future__ import annotations

import numpy as np
import pytest

import egws
from egws import InvalidHand, InvalidInput
from egws.evaluation import bound_contacts, closed_form_bounds
from egws.hand import Hand
from egws.hand.panda import panda_hand
from egws.hand.transmission import (
    TORQUE_MODELS,
    Transmission,
    barrett_transmission,
    hand_transmission,
    identity_transmission,
    motor_limits,
)
from egws.limits import PALM_MAX_FORCE, ContactKinematics
from egws.objects import object_path
from egws.quality import grasp_quality
from egws.reproduce import CASES, case_pose

EX, EY, EZ = np.eye(3)


def _kin(jacobian: list[list[float]], v_indices: tuple[int, ...]) -> ContactKinematics:
    """A contact pushing along x (tangents y, z) with the given Jacobian (3, n)."""
    return ContactKinematics(np.array(jacobian, dtype=float), EX, EY, EZ, v_indices)


def test_barrett_transmission_matrix(barrett: Hand) -> None:
    """q = T theta: the spread motor turns both spread joints by its angle, finger k's its proximal by it and its
    distal by a third of it; so the motor torques are mu = T^T tau."""
    T = barrett_transmission(barrett)
    assert T.motors == ("spread", "f1", "f2", "f3") and T.joints == barrett.joint_names
    tau = np.arange(1.0, 9.0)  # f1_spread 1, f1_proximal 2, f1_distal 3, f2_spread 4, ..., f3_distal 8
    np.testing.assert_allclose(T.motor_torques(tau), [1 + 4, 2 + 3 / 3, 5 + 6 / 3, 7 + 8 / 3])
    np.testing.assert_array_equal(T.upper, np.ones(4))
    np.testing.assert_array_equal(T.with_limits(2.5).lower, np.full(4, -2.5))


def test_finger_motor_limit_by_hand(barrett: Hand) -> None:
    r"""One F3 contact with J^T n = (0.1, 0.05) m (proximal, distal): its motor's torque is 0.1 f + 0.05 f / 3, so the
    1 N*m motor allows f_n <= 1 / (0.1 + 0.05 / 3) = 8.571 N; the joint model allowed min(1 / 0.1, 1 / 0.05) = 10 N.
    The tangential rows are J^T t composed the same way."""
    kin = ContactKinematics(np.array([[0.1, 0.05], [0.02, 0.0], [0.0, 0.03]]), EX, EY, EZ, barrett.fingers[2].v_indices)
    limits = motor_limits([kin], barrett_transmission(barrett))
    np.testing.assert_allclose(limits.normal, [[0.1 + 0.05 / 3]])
    np.testing.assert_allclose(limits.tangent1, [[0.02]])
    np.testing.assert_allclose(limits.tangent2, [[0.03 / 3]])
    np.testing.assert_allclose(limits.upper, [1.0])
    assert limits.upper[0] / limits.normal[0, 0] == pytest.approx(8.5714285714)
    joints = motor_limits([kin], identity_transmission(barrett))
    assert min(joints.upper / joints.normal[0]) == pytest.approx(10.0)


def test_spread_motor_is_shared_by_f1_and_f2(barrett: Hand) -> None:
    """Contacts on F1 and F2 with spread-column gains 0.02 and 0.03 m load one spread row: 0.02 f1 + 0.03 f2 <= 1;
    each finger's flexion motor sees only its own contact; a palm contact gets the structural row."""
    f1, f2 = barrett.fingers[0].v_indices, barrett.fingers[1].v_indices
    kins = [
        _kin([[0.02, 0.1, 0.06], [0, 0, 0], [0, 0, 0]], f1),
        _kin([[0.03, 0.2, 0.03], [0, 0, 0], [0, 0, 0]], f2),
        ContactKinematics(np.zeros((3, 0)), EX, EY, EZ, ()),
    ]
    limits = motor_limits(kins, barrett_transmission(barrett), palm_max_force=7.0)
    np.testing.assert_allclose(
        limits.normal,
        [[0.02, 0.1 + 0.06 / 3, 0.0, 0.0], [0.03, 0.0, 0.2 + 0.03 / 3, 0.0], [0.0, 0.0, 0.0, 1.0]],
    )
    np.testing.assert_allclose(limits.upper, [1.0, 1.0, 1.0, 7.0])  # spread, f1, f2 (f3 unloaded: no row), palm
    assert np.all(np.isinf(limits.lower[3:]))


@pytest.fixture(scope="module")
def box_pinch(barrett: Hand) -> tuple[egws.GraspAnalyzer, egws.Grasp]:
    """The paper's Table 1 box pinch, closed once, evaluated by a coupled (exact-cone) analyzer."""
    case = CASES[0]
    analyzer = egws.GraspAnalyzer(
        barrett, object_path(case.object), friction=0.5, force_model="coupled", method="conic"
    )
    return analyzer, analyzer.close(case.grasp, case_pose(analyzer, case))


def _motor_q(analyzer: egws.GraspAnalyzer, grasp: egws.Grasp, transmission: Transmission) -> float:
    bounded = bound_contacts(
        analyzer.hand.state(), grasp.with_patch_contacts(), analyzer.friction, PALM_MAX_FORCE, closed_form_bounds
    )
    limits = motor_limits(bounded.kinematics, transmission, PALM_MAX_FORCE)
    contacts = list(bounded.contacts)
    return grasp_quality(analyzer.object, contacts, method="conic", limits=limits).q


def test_one_motor_per_joint_is_the_joint_model(box_pinch: tuple[egws.GraspAnalyzer, egws.Grasp]) -> None:
    """The identity transmission with the joint limits gives the coupled joint-torque model's Q exactly."""
    analyzer, grasp = box_pinch
    joints = analyzer.evaluate(grasp).q
    assert joints > 0.0
    assert _motor_q(analyzer, grasp, identity_transmission(analyzer.hand)) == pytest.approx(joints, rel=1e-6)


def test_torque_models_registry(box_pinch: tuple[egws.GraspAnalyzer, egws.Grasp]) -> None:
    """TORQUE_MODELS["joints"] is the coupled joint model; ["motors"] the BH8's four motor rows (all loaded)."""
    analyzer, grasp = box_pinch
    bounded = bound_contacts(
        analyzer.hand.state(), grasp.with_patch_contacts(), analyzer.friction, PALM_MAX_FORCE, closed_form_bounds
    )
    joints = TORQUE_MODELS["joints"](analyzer.hand, bounded.kinematics, PALM_MAX_FORCE)
    np.testing.assert_array_equal(joints.normal, analyzer.evaluate(grasp).limits.normal)  # type: ignore[union-attr]
    motors = TORQUE_MODELS["motors"](analyzer.hand, bounded.kinematics, PALM_MAX_FORCE)
    assert motors.normal.shape == (len(bounded.kinematics), 4)


def test_motor_q_is_linear_in_the_motor_limits(box_pinch: tuple[egws.GraspAnalyzer, egws.Grasp]) -> None:
    analyzer, grasp = box_pinch
    motors = barrett_transmission(analyzer.hand)
    one = _motor_q(analyzer, grasp, motors)
    assert one > 0.0
    assert _motor_q(analyzer, grasp, motors.with_limits(3.0)) == pytest.approx(3.0 * one, rel=1e-5)


def test_hands_without_a_transmission() -> None:
    panda = panda_hand()
    with pytest.raises(InvalidInput, match="has no motor transmission.*barrett_bh8"):
        hand_transmission(panda)
    with pytest.raises(InvalidHand, match="is not a Barrett BH8: it lacks the joints f1_spread"):
        barrett_transmission(panda)
    with pytest.raises(InvalidInput, match="drive no joint"):
        Transmission(("a",), ("m1", "m2"), np.array([[1.0, 0.0]]), -np.ones(2), np.ones(2))
