"""The coupled model's crease margin: creases of a mesh, a contact's normal uncertainty near one, its friction."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import egws
from egws.creases import CREASE_RADIUS, CREASE_ROLL, crease_friction, creases, normal_uncertainty
from egws.exceptions import InvalidInput
from egws.mesh import load_object
from egws.objects import box, cylinder, object_path
from egws.reproduce import CASES, case_pose

INWARD_X = np.array([[-1.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def box_creases():
    return creases(load_object(box()))


def test_creases_are_the_sharp_edges_only():
    """The box's 12 edges of 10 segments each are creases (120); the cylinder's are its two rims of 29 segments
    (58): its sides meet at 360/29 = 12.4 degrees, below the 30 degree crease angle (a tessellated smooth surface)."""
    assert len(creases(load_object(box()))) == 120
    assert len(creases(load_object(cylinder()))) == 58


@pytest.mark.parametrize(
    ("depth", "expected_deg"),
    [
        (0.0, 5.0),  # on the edge: the 90 degree dihedral, capped at the 5 degree roll
        (0.5 * CREASE_RADIUS, 2.5),  # w(1/2) = 1 - (3/4 - 2/8) = 1/2
        (0.8 * CREASE_RADIUS, 0.52),  # w(0.8) = 1 - (1.92 - 1.024) = 0.104
        (CREASE_RADIUS, 0.0),
        (0.02, 0.0),  # the face's middle
    ],
)
def test_uncertainty_near_a_box_edge(box_creases, depth, expected_deg):
    """A contact on the +x face of the 0.06 x 0.06 x 0.10 m box at ``depth`` below its top edge (z = 0.05 m), far
    from the other edges (y = 0): beta = min(90 deg, 5 deg) * w(depth / 2 mm)."""
    point = np.array([[0.03, 0.0, 0.05 - depth]])
    beta = normal_uncertainty(box_creases, point, INWARD_X)
    assert np.degrees(beta[0]) == pytest.approx(expected_deg, abs=1e-9)


def test_uncertainty_is_continuous_in_the_position(box_creases):
    """Along a line from the edge into the face, beta is C^1: steps of 1 um change it by at most
    max |dw/dt| * 5 deg * (1 um / 2 mm) = 1.5 * 5 / 2000 deg = 3.75e-3 deg, and it reaches 0 with zero slope."""
    depths = np.linspace(0.0, 3e-3, 3001)
    points = np.column_stack([np.full_like(depths, 0.03), np.zeros_like(depths), 0.05 - depths])
    beta = np.degrees(normal_uncertainty(box_creases, points, np.repeat(INWARD_X, len(depths), axis=0)))
    assert np.max(np.abs(np.diff(beta))) <= 3.75e-3 + 1e-12
    assert beta[0] == pytest.approx(np.degrees(CREASE_ROLL))
    assert np.all(beta[depths >= CREASE_RADIUS] == 0.0)


def test_crease_friction_closed_form():
    """mu' = tan(atan(0.5) - beta): 26.565 - 5 degrees gives tan(21.565 deg) = 0.39522, 10 degrees 0.29745; a beta
    beyond the cone's half-angle leaves no friction."""
    got = crease_friction(0.5, np.radians([0.0, 5.0, 10.0, 30.0]))
    assert got == pytest.approx([0.5, 0.3952226, 0.2974489, 0.0], abs=1e-7)


def _case(label):
    return next(c for c in CASES if c.label == label)


def test_analyzer_narrows_the_cones_of_contacts_near_creases():
    """The marginal box pinch touches near the box's edges: with the default margin those contacts get less
    friction and Q is lower than without the margin; the stable pinch (contacts mid-face) is unchanged, and the
    paper's model ignores the margin."""
    warnings.simplefilter("ignore", egws.EgwsWarning)
    hand = egws.barrett_hand(torque_limits=1.0)
    path = object_path("box")
    results = {}
    for radius in (0.0, CREASE_RADIUS):
        analyzer = egws.GraspAnalyzer(hand, path, friction=0.5, crease_radius=radius)
        for label in ("T2 box pinch (marginal)", "T1 box pinch (stable)"):
            case = _case(label)
            results[radius, label] = analyzer.grasp(case.grasp, case_pose(analyzer, case))
    marginal_off, marginal_on = (results[r, "T2 box pinch (marginal)"] for r in (0.0, CREASE_RADIUS))
    assert marginal_on.q < marginal_off.q
    assert min(c.friction for c in marginal_on.contacts) < 0.5
    assert all(c.friction <= 0.5 for c in marginal_on.contacts)
    stable_off, stable_on = (results[r, "T1 box pinch (stable)"] for r in (0.0, CREASE_RADIUS))
    assert stable_on.q == pytest.approx(stable_off.q, rel=1e-12)
    case = _case("T2 box pinch (marginal)")
    papers = [egws.GraspAnalyzer(hand, path, friction=0.5, force_model="paper", crease_radius=r) for r in (0.0, 0.01)]
    qs = [a.grasp(case.grasp, case_pose(a, case)).q for a in papers]
    assert qs[0] == qs[1]


def test_negative_crease_radius_is_refused():
    with pytest.raises(InvalidInput, match="crease_radius"):
        egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), crease_radius=-1e-3)
