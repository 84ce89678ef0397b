"""Q along fine sweeps of the palm pose (issue 20's <= 5 % per 0.25 mm and per 0.5 degree), default analyzer."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import egws
from egws.objects import object_path
from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_continuity import largest_step, swept  # noqa: E402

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
