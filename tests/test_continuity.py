"""Q along fine sweeps of the palm pose (issue 20's <= 5 % per 0.25 mm and per 0.5 degree), default analyzer."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import egws
from egws.objects import object_path
from egws.planning import sample_candidates
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_continuity import largest_step, relative_change, rounded, swept  # noqa: E402

#: The issue's target: Q changes by at most this fraction between poses 0.25 mm or 0.5 degree apart.
TARGET = 0.05


def _sweep(analyzer: egws.GraspAnalyzer, preshape: str, pose: np.ndarray, turn: bool, axis: int) -> np.ndarray:
    """Q [N] at the nine poses -4..4 steps of 0.25 mm along the palm's axis ``axis``, or of 0.5 deg of roll."""
    step = np.radians(0.5) if turn else 0.25e-3
    return np.array(
        [analyzer.grasp(preshape, swept(pose, pose[:3, axis], k * step, turn), metrics=False).q for k in range(-4, 5)]
    )


@pytest.mark.parametrize(
    "label",
    [
        "T1 box pinch (stable)",
        "T1 cylinder spherical (stable)",
        "T1 cup spherical (stable)",
        "T1 arbitrary spherical (stable)",
    ],
)
def test_q_changes_little_along_offset_and_roll_sweeps(label: str) -> None:
    """The reproduce grasps on the shipped objects, the palm moved by +-1 mm along its x and y axes in 0.25 mm
    steps and rolled by +-2 deg in 0.5 deg steps: Q stays positive and neighbours differ by at most 5 % (relative
    to the larger; measured on 2026-12-23: at most 0.6 % offset, 1.8 % roll). The box pinch's roll is left out:
    its fingertips lie flat on the face at the pose and a tilt of 0.25 deg lifts a tip's edge by the 50 um slab
    of its patch, so Q halves per 0.25 deg (2.38 N to 1.18 N; docs/closing.md)."""
    (case,) = [c for c in CASES if c.label == label]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(
            egws.barrett_hand(torque_limits=TORQUE_LIMIT), object_path(case.object), friction=FRICTION
        )
        pose = np.asarray(case_pose(analyzer, case))
    sweeps = [(False, 0), (False, 1)] + ([] if case.grasp == "pinch" else [(True, 0)])
    for turn, axis in sweeps:
        values = _sweep(analyzer, case.grasp, pose, turn, axis)
        assert values.min() > 0.0
        assert largest_step(values) <= TARGET, (turn, axis, values)


def _candidate_pose(analyzer: egws.GraspAnalyzer, index: int) -> tuple[str, np.ndarray]:
    """The preshape and palm pose of candidate ``index`` of the 1000 that bench_continuity.py plans (seed 0)."""
    candidate = sample_candidates(1000, ("spherical",), seed=0)[index]
    return candidate.preshape, np.asarray(candidate.palm_pose(analyzer.scene))


def test_a_fingertip_along_the_cup_wall_keeps_q_under_rounding(barrett: egws.Hand) -> None:
    """Cup candidate 169 of bench_continuity.py's plan: a fingertip lies across the faceted wall, its lowest point
    over one facet standing over another. The rounds of the exact separation alone left its closest point 1.4 um
    too far and sliding along the fingertip, 7e-8 m between the pose and its 9-digit rounding, and Q moved by
    3.2e-5 relative; the search over the faces and edges near (egws.closing.features.nearest_feature) finds the
    exact point: Q moves by 7.8e-8 (measured on 2026-12-24), asserted within 1e-6."""
    analyzer = egws.GraspAnalyzer(barrett, object_path("cup"))
    preshape, pose = _candidate_pose(analyzer, 169)
    q, q_rounded = (analyzer.grasp(preshape, p, metrics=False).q for p in (pose, rounded(pose, 9)))
    assert q > 0.1
    assert relative_change(q, q_rounded) <= 1e-6


def test_a_rim_passing_a_vertex_of_the_cylinder_rim_moves_continuously(barrett: egws.Hand) -> None:
    """Cylinder candidate 236 (a top grasp of the plan) moved along the palm's x by -0.94695854201 mm and by
    4.7e-14 m more: F1's fingertip rim lies over the cylinder's bottom rim at one of its vertices, and its closest
    point jumped by 0.19 mm between the two (from the middle of a rim edge to the vertex) and Q from 4.11 to 3.28 N.
    At a vertex the faces and edges meeting there are searched too: the two Q agree to 1e-9 relative and the
    contact points to 1e-9 m."""
    analyzer = egws.GraspAnalyzer(barrett, object_path("cylinder"))
    preshape, pose = _candidate_pose(analyzer, 236)
    a, b = (
        analyzer.grasp(preshape, swept(pose, pose[:3, 0], s, False), metrics=False)
        for s in (-0.0009469585420098155, -0.0009469585419632494)
    )
    assert a.q > 3.0
    assert relative_change(a.q, b.q) <= 1e-9
    assert [c.link for c in a.contacts] == [c.link for c in b.contacts]
    assert (
        max(float(np.linalg.norm(x.position - y.position)) for x, y in zip(a.contacts, b.contacts, strict=True)) <= 1e-9
    )
