"""The planner's fast paths agree with the reference paths: the hold capacities read from Q's own axis rays."""

from __future__ import annotations

import numpy as np
import pytest

from egws.analyzer import grasp_wrench_space
from egws.planning import sample_candidates
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.simulate.hold import HOLD_DIRECTIONS, axis_capacities, direction_capacities, hold_capacities


def test_axis_capacities_pick_the_ray_opposite_each_push() -> None:
    r"""The push :math:`d` is held by the ray :math:`-[d; 0]`: +x reads the -e_1 ray (index 6), -x the +e_1 ray (0).

    Twelve distinct scales 1..12 (+e_1..+e_6 are 1..6, -e_1..-e_6 are 7..12) make the mapping visible: the pushes
    -x, +x, -y, +y, -z, +z read 1, 7, 2, 8, 3, 9.
    """
    assert list(HOLD_DIRECTIONS) == ["-x", "+x", "-y", "+y", "-z", "+z"]
    np.testing.assert_array_equal(axis_capacities(np.arange(1.0, 13.0)), [1.0, 7.0, 2.0, 8.0, 3.0, 9.0])


@pytest.fixture(scope="module")
def closed_box_grasps():
    """Guided Barrett candidates on the shipped box, closed and evaluated (about 2 s)."""
    analyzer = analyzer_for(AnalyzerSpec(hand="barrett", object="box"))
    candidates = sample_candidates(
        4, ("pinch", "spherical", "cylindrical"), seed=0, sampler="guided", scene=analyzer.scene
    )
    evaluations = [analyzer.grasp(c.preshape, c.palm_pose(analyzer.scene), metrics=False) for c in candidates]
    return analyzer, evaluations


def test_hold_capacities_from_q_agree_with_their_own_solve(closed_box_grasps) -> None:
    """Fast path (Q's axis rays) and reference path (the six pushes solved on their own) agree to 1e-6 relative.

    The reference is :func:`direction_capacities` on the grasp's wrench space with its force limits, the path of
    a grasp without Q's axis rays; the two are different Clarabel programs of the same rays.
    """
    analyzer, evaluations = closed_box_grasps
    closed = [e for e in evaluations if e.force_closure]
    assert len(closed) >= 3
    for evaluation in closed:
        assert evaluation.quality.axis_scales is not None
        fast = hold_capacities(analyzer, evaluation)
        reference = direction_capacities(grasp_wrench_space(analyzer, evaluation), analyzer.method, evaluation.limits)
        assert np.all(reference > 0.0)
        np.testing.assert_allclose(fast, reference, rtol=1e-6)


def test_axis_scales_only_where_the_exact_cones_solved_them(closed_box_grasps) -> None:
    """A grasp that is not force closure has no axis scales (its capacities are solved), a closed one twelve."""
    analyzer, evaluations = closed_box_grasps
    for evaluation in evaluations:
        axes = evaluation.quality.axis_scales
        if evaluation.force_closure:
            assert axes is not None and axes.shape == (12,) and np.all(axes > 0.0)
        else:
            assert axes is None
    assert any(not e.force_closure for e in evaluations)
