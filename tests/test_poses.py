"""Poses printed and read back: full precision, the orthonormality tolerance, ``--pose`` text and files."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egws.cli import main
from egws.cli.common import CliError, read_pose
from egws.cli.plan import format_plan
from egws.closing.poses import POSE_ORTHONORMAL, check_pose, format_pose
from egws.exceptions import InvalidInput


def run_cli(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    return main(argv, out=out), out.getvalue()


def random_pose(seed: int) -> np.ndarray:
    """A seeded rotation with a translation of a few centimetres, (4, 4)."""
    rng = np.random.default_rng(seed)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = rng.normal(scale=0.05, size=3)
    return T


def test_a_printed_plan_pose_evaluates_to_the_plan_q() -> None:
    """``egws plan``'s text (:func:`format_plan` of its JSON summary, what the text mode prints) gives each top
    row's pose in full; fed to ``egws evaluate --pose`` it closes the hand in the same place: the same Q, bit for
    bit. The pose strings run past 250 characters (a file name's limit)."""
    argv = ["plan", "--object", "cylinder", "--samples", "3", "--seed", "1", "--workers", "1", "--top", "3", "--json"]
    code, text = run_cli(argv)
    assert code == 0
    summary = json.loads(text)
    printed = re.findall(r"^pose #(\d+) \(egws evaluate --grasp (\w+) --pose\): (\S+)$", format_plan(summary), re.M)
    rows = {row["rank"]: row for row in summary["top"]}
    assert len(printed) == len([r for r in rows.values() if r["pose"] is not None]) >= 2
    assert any(r["force_closure"] for r in rows.values())
    for rank, preshape, pose in printed:
        row = rows[int(rank)]
        np.testing.assert_array_equal(read_pose(pose), np.asarray(row["pose"]))
        code, text = run_cli(["evaluate", "--object", "cylinder", "--grasp", preshape, "--pose", pose, "--json"])
        assert code == 0 and preshape == row["preshape"]
        assert json.loads(text)["q"] == row["q"]


@pytest.mark.parametrize("seed", range(4))
def test_format_pose_round_trips_exactly(seed: int) -> None:
    """Every float's shortest repr parses back to itself: the printed pose is the pose, bit for bit."""
    T = random_pose(seed)
    T[0, 3] = -0.0
    back = read_pose(format_pose(T))
    np.testing.assert_array_equal(back, T)
    assert np.signbit(back[0, 3])
    np.testing.assert_array_equal(check_pose(back), T)  # orthonormal to rounding: kept as given


@pytest.mark.parametrize("seed", range(4))
def test_a_pose_printed_to_six_digits_is_projected_onto_a_rotation(seed: int) -> None:
    r"""A rotation rounded to 6 significant digits is off by at most :math:`2\sqrt{3} \cdot 5 \cdot 10^{-7}`:
    accepted, replaced by the nearest rotation (orthonormal to 1e-14, det +1, and then kept as it is), which lies
    within 2e-6 of both the rounded entries and the exact rotation; the translation is kept as given."""
    T = random_pose(seed)
    rounded = np.array([float(f"{x:.6g}") for x in T.ravel()]).reshape(4, 4)
    R0 = rounded[:3, :3]
    assert 1e-12 < np.max(np.abs(R0.T @ R0 - np.eye(3))) < 2e-6
    fixed = check_pose(rounded)
    R = fixed[:3, :3]
    assert np.max(np.abs(R.T @ R - np.eye(3))) < 1e-14 and np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_array_equal(check_pose(fixed), fixed)
    assert np.max(np.abs(R - R0)) < 2e-6 and np.max(np.abs(R - T[:3, :3])) < 2e-6
    np.testing.assert_array_equal(fixed[:, 3], rounded[:, 3])


def test_a_rotation_far_from_orthonormal_is_refused() -> None:
    """Three digits (error about 1e-3) and a stretched axis are refused with the measured error and the bound."""
    T = random_pose(9)
    coarse = np.array([float(f"{x:.3g}") for x in T.ravel()]).reshape(4, 4)
    with pytest.raises(InvalidInput, match=rf"not orthonormal \(max \|R\^T R - I\| = .* > {POSE_ORTHONORMAL:g}\)"):
        check_pose(coarse)
    stretched = np.diag([1.0, 1.0 + 2 * POSE_ORTHONORMAL, 1.0, 1.0])
    with pytest.raises(InvalidInput, match="at least 6 significant digits"):
        check_pose(stretched)
    reflection = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(InvalidInput, match="determinant -1"):
        check_pose(reflection)


def test_long_pose_text_is_read_as_numbers_and_bad_text_is_one_line(tmp_path: Path) -> None:
    """A 16-number string of over 360 characters (padded with zeros) is numbers, not a file name; text without a
    comma that names no file, 300 characters long, is a one-line error (exit 2), as is a missing JSON file."""
    T = random_pose(2)
    padded = ",".join(f"{x:.20f}" for x in T.ravel())
    assert len(padded) > 360
    np.testing.assert_allclose(read_pose(padded), T, rtol=0, atol=1e-19)
    with pytest.raises(CliError, match="16 comma-separated numbers"):
        read_pose("x" * 300)
    with pytest.raises(CliError, match="pose file not found"):
        read_pose(str(tmp_path / "missing.json"))
    path = tmp_path / "pose"
    path.write_text(json.dumps(T.tolist()))
    np.testing.assert_array_equal(read_pose(str(path)), T)  # a file without a suffix is still read
    out = io.StringIO()
    code = main(["evaluate", "--object", "box", "--grasp", "pinch", "--pose", "y" * 300], out=out)
    assert code == 2
