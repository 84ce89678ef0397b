r"""A local ascent of Q over the palm pose, re-closing the hand at every trial pose.

Step :math:`k` from pose :math:`T_k` with quality :math:`Q_k`: the gradient :math:`g = \partial Q / \partial \xi`
of the evaluated grasp (contacts carried by their links, :func:`egws.explain.hand_gradients.hand_gradient`) gives
the direction :math:`u = D g / \|D g\|`, :math:`D = \mathrm{diag}(\ell_t I_3, \ell_r I_3)` with the step lengths
:math:`\ell_t` [m] and :math:`\ell_r` [rad]; the trial poses :math:`\exp(\alpha \widehat{D u})\, T_k`,
:math:`\alpha = 1, 1/2, 1/4`, are re-closed from the preshape and the first whose re-closed :math:`Q` exceeds
:math:`Q_k` is taken. The gradient sees the contacts fixed, while re-closing may change the contact set (Q jumps):
when no gradient step improves, the twelve axis steps :math:`\pm \alpha \ell e_i` are tried (a pattern search),
and when none does either the step lengths halve. A step is taken only if the re-closed grasp is better, so the
result is at least as good as the start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import FloatArray, frozen
from ..exceptions import EgwsError, InvalidInput
from .hand_gradients import hand_gradient, twist_pose

__all__ = ["Refinement", "refine_pose"]

#: Backtracking factors of a gradient step.
BACKTRACK = (1.0, 0.5, 0.25)

#: The search stops when the step lengths have halved this many times without an improvement.
MAX_HALVINGS = 3

Progress = Callable[[int, float, str], None]


@dataclass(frozen=True, eq=False)
class Refinement:
    """Outcome of :func:`refine_pose`.

    Attributes
    ----------
    qualities
        Q [N] at the start and after each step taken.
    poses
        The palm poses, shape (steps + 1, 4, 4).
    moves
        How each step was found (``"gradient"``, ``"pattern"``).
    evaluation
        The final :class:`~egws.evaluation.GraspQuality`.
    closings
        Hand closings run.
    """

    qualities: tuple[float, ...]
    poses: FloatArray
    moves: tuple[str, ...]
    evaluation: Any
    closings: int

    @property
    def improvement(self) -> float:
        """Final Q minus the start's [N] (never negative)."""
        return self.qualities[-1] - self.qualities[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: Q per step, the moves, the final pose and closings."""
        return {
            "q_per_step": list(self.qualities),
            "moves": list(self.moves),
            "start_q": self.qualities[0],
            "final_q": self.qualities[-1],
            "final_pose": np.asarray(self.poses[-1]).tolist(),
            "closings": self.closings,
        }


def refine_pose(
    analyzer: Any,
    preshape: str,
    pose: FloatArray,
    *,
    steps: int = 5,
    step_mm: float = 2.0,
    step_deg: float = 2.0,
    progress: Progress | None = None,
) -> Refinement:
    r"""Ascend Q over the palm pose from ``pose`` (see the module docstring).

    Parameters
    ----------
    analyzer
        The :class:`~egws.analyzer.GraspAnalyzer`; the gradient needs exact cones, so a ``"hull"`` analyzer's
        gradient is taken on its contacts with the conic ray problem while Q itself is the analyzer's.
    preshape
        The preshape the hand closes from.
    pose
        Start palm pose in the object frame, shape (4, 4).
    steps
        Most steps taken.
    step_mm, step_deg
        Step lengths :math:`\ell_t` [mm] and :math:`\ell_r` [deg].
    progress
        Called with (step, Q [N], move) at the start and after each step taken.
    """
    if steps < 0 or step_mm <= 0.0 or step_deg <= 0.0:
        raise InvalidInput(f"refine needs steps >= 0 and positive step lengths, got {steps}, {step_mm}, {step_deg}")
    scales = np.array([step_mm * 1e-3] * 3 + [np.radians(step_deg)] * 3)
    closings = 0

    def close(T: FloatArray) -> Any:
        nonlocal closings
        closings += 1
        try:
            return analyzer.evaluate(analyzer.close(preshape, T))
        except InvalidInput:  # a start pose inside the object: not a candidate
            return None

    current = close(np.asarray(pose, dtype=float))
    if current is None:
        raise InvalidInput("the start pose intersects the object; start from a clear pose")
    T = np.asarray(pose, dtype=float)
    qualities, poses = [float(current.q)], [T]
    moves: list[str] = []
    if progress is not None:
        progress(0, qualities[0], "start")
    halvings = 0
    while len(moves) < steps and halvings <= MAX_HALVINGS:
        found = _gradient_step(analyzer, current, T, scales, close) or _pattern_step(current, T, scales, close)
        if found is None:
            scales = scales / 2.0
            halvings += 1
            continue
        T, current, move = found
        qualities.append(float(current.q))
        poses.append(T)
        moves.append(move)
        if progress is not None:
            progress(len(moves), qualities[-1], move)
    return Refinement(tuple(qualities), frozen(np.stack(poses)), tuple(moves), current, closings)


def _gradient_step(
    analyzer: Any, current: Any, T: FloatArray, scales: FloatArray, close: Callable[[FloatArray], Any]
) -> tuple[FloatArray, Any, str] | None:
    """The first backtracked gradient step whose re-closed Q is larger, or None."""
    try:
        g = np.asarray(hand_gradient(analyzer, current).twist)
    except EgwsError:  # no weakest facet (Q = 0) or an unbounded facet: no gradient here
        return None
    scaled = scales * g
    norm = float(np.linalg.norm(scaled))
    if norm == 0.0:
        return None
    direction = scales * scaled / norm
    for alpha in BACKTRACK:
        trial = twist_pose(T, alpha * direction)
        result = close(trial)
        if result is not None and result.q > current.q:
            return trial, result, "gradient"
    return None


def _pattern_step(
    current: Any, T: FloatArray, scales: FloatArray, close: Callable[[FloatArray], Any]
) -> tuple[FloatArray, Any, str] | None:
    """The best of the twelve axis steps if it beats the current Q, or None."""
    best: tuple[FloatArray, Any, str] | None = None
    for axis in range(6):
        for sign in (1.0, -1.0):
            xi = np.zeros(6)
            xi[axis] = sign * scales[axis]
            trial = twist_pose(T, xi)
            result = close(trial)
            if result is not None and result.q > (current.q if best is None else best[1].q):
                best = (trial, result, "pattern")
    return best
