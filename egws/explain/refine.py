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

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import FloatArray, frozen
from ..exceptions import EgwsError, InvalidInput
from ..validation import positive_scalar
from .hand_gradients import hand_gradient, twist_pose
from .rays import NoWeakestFacet

__all__ = ["Refinement", "check_steps", "refine_pose"]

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
    blocked
        Trial poses the closing refused (the hand intersects the object there): not candidates.
    failures
        Why each trial pose or gradient that could not be evaluated failed (``"evaluate: SolverFailed: ..."``),
        in the order met; a failed trial is never read as "no better pose" silently.
    """

    qualities: tuple[float, ...]
    poses: FloatArray
    moves: tuple[str, ...]
    evaluation: Any
    closings: int
    blocked: int = 0
    failures: tuple[str, ...] = ()

    @property
    def improvement(self) -> float:
        """Final Q minus the start's [N] (never negative)."""
        return self.qualities[-1] - self.qualities[0]

    def failure_counts(self) -> dict[str, int]:
        """Each distinct failure reason and how many trials it ended."""
        return dict(Counter(self.failures))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: Q per step, the moves, the final pose, closings, blocked and failed trials with reasons."""
        return {
            "q_per_step": list(self.qualities),
            "moves": list(self.moves),
            "start_q": self.qualities[0],
            "final_q": self.qualities[-1],
            "final_pose": np.asarray(self.poses[-1]).tolist(),
            "closings": self.closings,
            "blocked_trials": self.blocked,
            "failed_trials": len(self.failures),
            "failure_reasons": self.failure_counts(),
        }


class _Trials:
    """Closes and evaluates trial poses, counting the closings, the blocked poses and the failures with reasons."""

    def __init__(self, analyzer: Any, preshape: str, metrics: bool = True) -> None:
        self.analyzer, self.preshape, self.metrics = analyzer, preshape, metrics
        self.closings = self.blocked = self.evaluated = 0
        self.failures: list[str] = []

    def start(self, pose: FloatArray) -> Any:
        """The start pose's evaluation; any error (a pose inside the object, a failed solve) is raised as is."""
        self.closings += 1
        return self.analyzer.evaluate(self.analyzer.close(self.preshape, pose), metrics=self.metrics)

    def __call__(self, pose: FloatArray) -> Any:
        """The evaluation at a trial pose, or None (blocked by the object, or failed: recorded)."""
        self.closings += 1
        try:
            grasp = self.analyzer.close(self.preshape, pose)
        except InvalidInput:  # the start closed, so a trial the closing refuses intersects the object
            self.blocked += 1
            return None
        try:
            result = self.analyzer.evaluate(grasp, metrics=self.metrics)
        except EgwsError as exn:  # too large, off the surface, a solver that failed...: a failure, not a score
            self.failures.append(_reason("evaluate", exn))
            return None
        self.evaluated += 1
        return result

    def gradient(self, current: Any) -> FloatArray | None:
        """The hand gradient of Q, or None: none at Q = 0 (no weakest facet), or a failed solve (recorded)."""
        try:
            return np.asarray(hand_gradient(self.analyzer, current).twist)
        except NoWeakestFacet:  # Q = 0 or an unbounded facet: no gradient here, the pattern search decides
            return None
        except EgwsError as exn:
            self.failures.append(_reason("gradient", exn))
            return None

    def check(self) -> None:
        """Raise :class:`~egws.exceptions.EgwsError` when trials failed and none could be evaluated."""
        if self.failures and not self.evaluated:
            counts = "; ".join(f"{reason} (x{n})" for reason, n in Counter(self.failures).items())
            raise EgwsError(
                f"refine: no trial pose could be evaluated ({len(self.failures)} failed, {self.blocked} inside the "
                f"object): {counts}"
            )


def _reason(stage: str, exn: Exception) -> str:
    """``stage: Type: first line of the message``."""
    text = str(exn).strip().splitlines()
    return f"{stage}: {type(exn).__name__}: {text[0] if text else ''}".rstrip(": ")


def check_steps(steps: int, step_mm: float, step_deg: float) -> None:
    """Raise :class:`~egws.exceptions.InvalidInput` unless ``steps >= 0`` and both step lengths are finite, > 0."""
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise InvalidInput(f"refine needs an integer number of steps >= 0, got {steps!r}")
    positive_scalar(step_mm, "step_mm", unit="mm")
    positive_scalar(step_deg, "step_deg", unit="deg")


def refine_pose(
    analyzer: Any,
    preshape: str,
    pose: FloatArray,
    *,
    steps: int = 5,
    step_mm: float = 2.0,
    step_deg: float = 2.0,
    progress: Progress | None = None,
    metrics: bool = True,
    start: Any = None,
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
        Step lengths :math:`\ell_t` [mm] and :math:`\ell_r` [deg], finite and positive.
    progress
        Called with (step, Q [N], move) at the start and after each step taken.
    metrics
        Compute each trial's Ferrari-Canny epsilon and GWS volume (``False``: ``nan``, as
        :meth:`~egws.analyzer.GraspAnalyzer.evaluate` says; the ascent reads Q and its gradient only).
    start
        The evaluation already made at ``pose`` with these settings (a :class:`~egws.analyzer.GraspQuality`), or
        ``None``: the hand is closed and evaluated there first.

    Raises
    ------
    InvalidInput
        Negative ``steps``, step lengths that are not finite and positive, or a start pose the hand cannot close
        from (inside the object).
    EgwsError
        The start pose cannot be evaluated, or trial poses failed and none could be evaluated (the reasons are
        in the message). Trials that fail while others are evaluated are counted in :attr:`Refinement.failures`.
    """
    check_steps(steps, step_mm, step_deg)
    scales = np.array([step_mm * 1e-3] * 3 + [np.radians(step_deg)] * 3)
    trials = _Trials(analyzer, preshape, metrics)
    T = np.asarray(pose, dtype=float)
    current = trials.start(T) if start is None else start
    qualities, poses = [float(current.q)], [T]
    moves: list[str] = []
    if progress is not None:
        progress(0, qualities[0], "start")
    halvings = 0
    while len(moves) < steps and halvings <= MAX_HALVINGS:
        found = _gradient_step(trials, current, T, scales) or _pattern_step(current, T, scales, trials)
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
    trials.check()
    return Refinement(
        tuple(qualities),
        frozen(np.stack(poses)),
        tuple(moves),
        current,
        trials.closings,
        trials.blocked,
        tuple(trials.failures),
    )


def _gradient_step(
    trials: _Trials, current: Any, T: FloatArray, scales: FloatArray
) -> tuple[FloatArray, Any, str] | None:
    """The first backtracked gradient step whose re-closed Q is larger, or None."""
    g = trials.gradient(current)
    if g is None:
        return None
    scaled = scales * g
    norm = float(np.linalg.norm(scaled))
    if norm == 0.0:
        return None
    direction = scales * scaled / norm
    for alpha in BACKTRACK:
        trial = twist_pose(T, alpha * direction)
        result = trials(trial)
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
