"""Distinct grasps: palm poses more than 5 mm or 10 degrees from every one kept before them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from egws.exceptions import InvalidInput
from egws.planning.distinct import MIN_ANGLE, MIN_DISTANCE, distinct_rows


def _pose(angle: float = 0.0, shift: float = 0.0) -> np.ndarray:
    """A pose turned by ``angle`` [rad] about z and moved by ``shift`` [m] along x."""
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3] = shift
    return T


def test_distance_or_angle_makes_a_grasp_distinct() -> None:
    """Hand-made cases about the thresholds (5 mm, 10 deg): 4 mm and 9 deg apart is a duplicate of the first pose;
    6 mm apart or 11 deg apart is a new grasp; a pose equal to the second kept one is a duplicate of it."""
    deg = math.radians
    poses = np.stack(
        [
            _pose(),
            _pose(deg(9.0), 0.004),  # near in both: a duplicate of 0
            _pose(0.0, 0.006),  # 6 mm from 0: distinct
            _pose(deg(11.0)),  # 11 deg from 0 (and 6 mm from 2): distinct
            _pose(0.0, 0.006),  # the same as 2
        ]
    )
    assert MIN_DISTANCE == 0.005 and MIN_ANGLE == pytest.approx(deg(10.0))
    np.testing.assert_array_equal(distinct_rows(poses), [0, 2, 3])


def test_order_keeps_the_first_visited_of_a_cluster_and_flat_poses_read() -> None:
    """Visited best first, the duplicate pair keeps the row visited first; the (N, 16) column reads the same."""
    poses = np.stack([_pose(), _pose(0.0, 0.001), _pose(0.0, 0.05)])
    np.testing.assert_array_equal(distinct_rows(poses, order=np.array([1, 0, 2])), [1, 2])
    np.testing.assert_array_equal(distinct_rows(poses.reshape(3, 16)), [0, 2])
    assert distinct_rows(np.zeros((0, 4, 4))).size == 0


def test_invariant_to_a_rigid_motion_of_every_pose() -> None:
    """Distances and relative angles do not change when every pose is moved by one rigid motion: same rows."""
    rng = np.random.default_rng(0)
    poses = np.stack([_pose(rng.uniform(0, 0.4), rng.uniform(0, 0.02)) for _ in range(30)])
    motion = _pose(1.3, 0.2)
    motion[:3, :3] = motion[:3, :3] @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    np.testing.assert_array_equal(distinct_rows(poses), distinct_rows(motion @ poses))


def test_bad_input_is_one_line() -> None:
    with pytest.raises(InvalidInput, match="shape"):
        distinct_rows(np.zeros((3, 3)))
    with pytest.raises(InvalidInput, match="distance"):
        distinct_rows(np.zeros((1, 4, 4)), distance=-1.0)
