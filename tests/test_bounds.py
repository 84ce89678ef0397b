import numpy as np
import pytest

import egws
from egws.backends import scales_conic
from egws.bounds import (
    ContactKinematics,
    ForceBoundLP,
    box_maximum,
    coupled_limits,
    max_normal_force,
    normal_force_gain,
)
from egws.gws import ForceLimits, GraspWrenchSpace


def test_lp_matches_the_closed_form_box_maximum():
    """eq. (4) is a linear objective over a box: max c.tau = sum_j max(c_j lo_j, c_j hi_j)."""
    rng = np.random.default_rng(3)
    lp = ForceBoundLP()
    for n in (1, 2, 3, 4):
        for _ in range(5):
            J = rng.normal(size=(3, n)) * 0.05
            normal = rng.normal(size=3)
            normal /= np.linalg.norm(normal)
            lo, hi = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
            expected = box_maximum(normal_force_gain(J, normal), lo, hi)
            assert lp.max_normal_force(J, normal, lo, hi) == pytest.approx(expected, rel=1e-7, abs=1e-9)


def test_closed_form_hot_path_matches_the_reference_lp():
    """max_normal_force (closed form, the hot path) and ForceBoundLP (eq. (4) solved by Clarabel) agree to 1e-7 on
    random Jacobians of 1 to 4 joints, rank-deficient ones included, and with asymmetric torque limits."""
    rng = np.random.default_rng(11)
    lp = ForceBoundLP()
    for n in (1, 2, 3, 4):
        for trial in range(6):
            J = rng.normal(size=(3, n)) * rng.uniform(0.01, 0.2)
            if trial == 0 and n >= 2:
                J[:, -1] = 0.0  # a joint that does not move the contact point
            normal = rng.normal(size=3)
            normal /= np.linalg.norm(normal)
            lo, hi = -rng.uniform(0.1, 3.0, n), rng.uniform(0.1, 3.0, n)
            fast = max_normal_force(J, normal, lo, hi)
            assert fast == pytest.approx(lp.max_normal_force(J, normal, lo, hi), rel=1e-7, abs=1e-9)
    with pytest.raises(egws.InvalidInput, match="no joint column"):
        max_normal_force(np.zeros((3, 0)), np.array([0, 0, 1.0]), np.zeros(0), np.zeros(0))


def test_gain_is_the_pseudo_inverse_and_handles_a_singular_jacobian():
    """For invertible J, f = J^-T tau, so n.f = (J^-1 n).tau; a rank-2 J (proximal contact) uses the pinv."""
    rng = np.random.default_rng(4)
    J = rng.normal(size=(3, 3))
    normal = np.array([0.0, 0.0, 1.0])
    assert np.allclose(normal_force_gain(J, normal), np.linalg.solve(J, normal))
    J_singular = np.column_stack([J[:, 0], J[:, 1], np.zeros(3)])  # distal joint does not move the point
    gain = normal_force_gain(J_singular, normal)
    assert np.all(np.isfinite(gain)) and gain[2] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(gain, np.linalg.pinv(J_singular.T).T @ normal)


def test_jacobian_without_columns_is_rejected():
    with pytest.raises(egws.InvalidInput, match="no joint column"):
        ForceBoundLP().max_normal_force(np.zeros((3, 0)), np.array([0, 0, 1.0]), np.zeros(0), np.zeros(0))


def _cube_face_contacts(a: float, mu: float) -> tuple[egws.Contact, ...]:
    axes = np.vstack([np.eye(3), -np.eye(3)])
    return tuple(egws.Contact(a * e, -e, mu, 1.0) for e in axes)


def _kinematics(contact: egws.Contact, columns: tuple[int, ...]) -> ContactKinematics:
    t1, t2 = contact.frame()
    return ContactKinematics(np.eye(3), contact.normal, t1, t2, columns)


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_coupled_one_finger_versus_separate_fingers(mu):
    """Six contacts at the face centres of a cube (half-size a), each on a Cartesian finger, J = I, |tau_j| <= T.

    The push into the +x face centre, w = [-x; 0], needs the resultant [s x; 0].
    - All six contacts on ONE finger: its torques are the sum of the contact forces, tau = sum_i f_i, which is
      the resultant force s x; |tau_x| <= T gives s <= T, and the -x contact pushing T x alone reaches it: s = T.
    - Each contact on its OWN finger: tau_i = f_i, so every component of every force is within T; the -x contact
      gives T, each of the four side contacts a friction force mu f_n <= mu T along x, paired so that their
      torques cancel: s = T (1 + 4 mu), the linf value of the per-contact model (f_c,max = |n|_1 T = T).
    """
    a, T = 0.03, 1.0
    contacts = _cube_face_contacts(a, mu)
    gws = GraspWrenchSpace.build(contacts, np.zeros(3), "linf", 8, a)
    W = gws.scale(np.array([[-1.0, 0, 0, 0, 0, 0]]))
    shared = coupled_limits([_kinematics(c, (0, 1, 2)) for c in contacts], -T * np.ones(3), T * np.ones(3))
    separate = coupled_limits(
        [_kinematics(c, (3 * i, 3 * i + 1, 3 * i + 2)) for i, c in enumerate(contacts)],
        -T * np.ones(18),
        T * np.ones(18),
    )
    assert scales_conic(gws, W, limits=shared)[0] == pytest.approx(T, rel=1e-6)
    assert scales_conic(gws, W, limits=separate)[0] == pytest.approx(T * (1 + 4 * mu), rel=1e-6)
    assert scales_conic(gws, W, limits=ForceLimits.linf(contacts))[0] == pytest.approx(T * (1 + 4 * mu), rel=1e-6)


def test_palm_contacts_get_the_structural_bound():
    contact = egws.Contact([0, 0, 0.03], [0, 0, -1], 0.5, 1.0)
    t1, t2 = contact.frame()
    limits = coupled_limits(
        [ContactKinematics(np.zeros((3, 0)), contact.normal, t1, t2, ())], np.zeros(0), np.zeros(0), palm_max_force=7.0
    )
    assert limits.normal.tolist() == [[1.0]] and limits.upper.tolist() == [7.0]


def test_force_limits_must_admit_zero():
    with pytest.raises(egws.InvalidInput, match="lower < 0 < upper"):
        ForceLimits(np.ones((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.array([0.0]), np.array([1.0]))
    with pytest.raises(egws.InvalidInput, match="must have shape"):
        ForceLimits(np.ones((2, 1)), np.zeros((1, 1)), np.zeros((2, 1)), np.array([-1.0]), np.array([1.0]))


def test_limits_must_match_the_contacts(tmp_path):
    import trimesh

    contacts = _cube_face_contacts(0.03, 0.5)
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.06))
    with pytest.raises(egws.InvalidInput, match="one row per contact"):
        egws.grasp_quality(box, contacts, method="conic", limits=ForceLimits.linf(contacts[:2]))
