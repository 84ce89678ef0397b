"""Errors that must never look like results: failed refine trials, a Qhull failure, an unfinished hand sweep,
solver noise read as a mass, and checks of options, outputs and ports made before the work starts.
"""

from __future__ import annotations

import io
import json
from functools import cache
from typing import Any

import numpy as np
import pytest

import egws
from egws.cli import main
from egws.exceptions import EgwsError, InvalidInput, ProblemTooLarge, SolverFailed
from egws.explain.refine import refine_pose
from egws.objects import object_path
from egws.reproduce import CASES, case_pose


@cache
def box_pinch() -> tuple[Any, np.ndarray]:
    """The hull analyzer of the box and egws reproduce's box pinch pose."""
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), method="hull", force_model="paper")
    shipped = next(c for c in CASES if c.object == "box" and c.grasp == "pinch")
    return analyzer, np.asarray(case_pose(analyzer, shipped))


class Failing:
    """An analyzer whose evaluations after the first ``good`` raise ``error`` (every other call is the real one)."""

    def __init__(self, analyzer: Any, error: Exception, good: int = 1, every: int = 1) -> None:
        self._analyzer, self._error, self._good, self._every = analyzer, error, good, every
        self.calls = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._analyzer, name)

    def evaluate(self, grasp: Any, **kwargs: Any) -> Any:
        self.calls += 1
        if self.calls > self._good and (self.calls - self._good) % self._every == 0:
            raise self._error
        return self._analyzer.evaluate(grasp, **kwargs)


# --- egws refine ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "error",
    [ProblemTooLarge("the SOCP would hold 1e9 variables"), SolverFailed("ray SOCP", "numerical_error")],
    ids=["too-large", "solver"],
)
def test_refine_fails_when_no_trial_could_be_evaluated(error: Exception) -> None:
    """Every trial pose's evaluation fails: an error naming the reason, never "no better pose" (Q unchanged)."""
    analyzer, pose = box_pinch()
    failing = Failing(analyzer, error)
    with pytest.raises(EgwsError, match=r"no trial pose could be evaluated .*" + type(error).__name__):
        refine_pose(failing, "pinch", pose, steps=1)
    assert failing.calls > 1  # the start was evaluated, then trials were tried


def test_refine_counts_failed_trials_and_their_reasons() -> None:
    """Every second trial fails: the refinement goes on with the others and reports how many failed and why."""
    analyzer, pose = box_pinch()
    failing = Failing(analyzer, SolverFailed("ray SOCP", "numerical_error"), every=2)
    result = refine_pose(failing, "pinch", pose, steps=1)
    trials = failing.calls - 1
    assert len(result.failures) == trials // 2 > 0
    data = result.to_dict()
    assert data["failed_trials"] == len(result.failures)
    assert data["failure_reasons"] == {
        "evaluate: SolverFailed: ray SOCP: solver returned status 'numerical_error'": len(result.failures)
    }
    assert result.closings == failing.calls + data["blocked_trials"]


def test_refine_records_a_failed_gradient() -> None:
    """A gradient whose solve fails is a recorded failure; the pattern search still runs from there."""
    analyzer, pose = box_pinch()
    import egws.explain.refine as refine

    def broken(*_: Any, **__: Any) -> Any:
        raise SolverFailed("ray SOCP", "max_iterations")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(refine, "hand_gradient", broken)
        result = refine_pose(analyzer, "pinch", pose, steps=1)
    assert result.failures[0] == "gradient: SolverFailed: ray SOCP: solver returned status 'max_iterations'"
    assert result.moves in ((), ("pattern",))


@pytest.mark.parametrize(
    "option", [("--step-deg", "nan"), ("--step-mm", "inf"), ("--step-deg", "-1"), ("--steps", "-1")]
)
def test_cli_refine_refuses_bad_steps(option: tuple[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    """A non-finite or negative step is one line and exit 2, before the analyzer is built."""
    code = main(["refine", "--object", "box", "--grasp", "pinch", *option], out=io.StringIO())
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("egws: error: ")


def test_refine_rejects_nan_steps() -> None:
    analyzer, pose = box_pinch()
    with pytest.raises(InvalidInput, match="step_deg"):
        refine_pose(analyzer, "pinch", pose, step_deg=float("nan"))


def test_cli_refine_json_reports_failed_trials() -> None:
    out = io.StringIO()
    assert (
        main(["refine", "--object", "box", "--grasp", "pinch", "--roll", "90", "--steps", "1", "--json"], out=out) == 0
    )
    data = json.loads(out.getvalue())
    assert data["failed_trials"] == 0 and data["failure_reasons"] == {} and data["blocked_trials"] >= 0


# --- a Qhull failure is a failure, not Q = 0 ------------------------------------------------------------------


def qhull_fails(*_: Any) -> Any:
    from egws.polytope import DegenerateHull

    raise DegenerateHull("Qhull could not build the hull of 729 points in 6-D: QH6154 (injected)")


@pytest.fixture
def linf_qhull_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """The linf Minkowski hull fails in Qhull (the l1 closure hull, which decides force closure, still builds)."""
    import egws.gws

    monkeypatch.setitem(egws.gws.HULLS, "linf", qhull_fails)


@cache
def linf_analyzer() -> Any:
    return egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), method="hull", gws="linf", force_model="paper")


def test_qhull_failure_on_the_linf_hull_raises(linf_qhull_fails: None) -> None:
    """A force-closure grasp whose hull cannot be built has no Q: DegenerateHull, not force_closure=True, q=0."""
    from egws.polytope import DegenerateHull

    analyzer = linf_analyzer()
    _, pose = box_pinch()
    with pytest.raises(DegenerateHull, match="Q unknown: Qhull could not build"):
        analyzer.grasp("pinch", pose)


def test_qhull_failure_is_a_failed_planner_row(linf_qhull_fails: None) -> None:
    from egws.planning import Candidate
    from egws.planning.evaluate import evaluate_candidates

    analyzer = linf_analyzer()
    _, pose = box_pinch()
    table = evaluate_candidates(analyzer, [Candidate.from_pose("pinch", pose)])
    assert table["status"][0] == "failed" and np.isnan(table["q"][0])
    assert "Qhull could not build the grasp wrench space" in table["reason"][0]


def test_cli_evaluate_qhull_failure_is_one_line(linf_qhull_fails: None, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--gws", "linf", "--method", "hull"]
    code = main([*argv, "--force-model", "paper"], out=io.StringIO())
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "Q unknown: Qhull could not build" in err
