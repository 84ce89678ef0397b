"""Errors that must never look like results: failed refine trials, a Qhull failure, an unfinished hand sweep,
solver noise read as a mass, and checks of options, outputs and ports made before the work starts.
"""

from __future__ import annotations

import io
import json
import re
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


# --- the hand sweep of a closing step -------------------------------------------------------------------------


def sweep_of(max_steps: int) -> tuple[Any, np.ndarray]:
    r"""One pair, one closing joint :math:`\theta \in [0, 1]`: true distance :math:`d = 0.01 - 0.0095\,\theta` [m].

    The sweep's speed bound is ten times loose (0.1 m per unit step), so conservative advancement creeps:
    :math:`s_{k+1} = s_k + (d(s_k) - \tau/2) / 0.1` with :math:`\tau = 10^{-3}` m, which reaches
    :math:`d \le \tau` (at :math:`\theta^* = 0.009 / 0.0095 = 0.947`) after about 30 evaluations.
    """
    from types import SimpleNamespace

    from egws.closing.sweep import HandPairs

    collision = SimpleNamespace(
        pair_distances=lambda pairs, q: np.full(len(pairs), 0.01 - 0.0095 * q[0]),
        pair_bounds=lambda pairs, q: np.zeros(0),
    )
    run = SimpleNamespace(tolerance=1e-3, self_collision=True, collision=collision, max_steps=max_steps)
    f = SimpleNamespace(
        pair_floor=np.zeros(1),
        pairs=np.array([[0, 1]]),
        pair_moves=np.ones((1, 1), dtype=bool),
        pair_lever=np.array([[0.1]]),
        pair_start=np.array([0.01]),
        q_index=np.array([0]),
    )
    q = np.zeros(1)
    return HandPairs(run, f, q, np.zeros(2, dtype=bool)), q  # type: ignore[arg-type]


def test_sweep_out_of_steps_cuts_the_step_at_the_last_clear_state() -> None:
    """Out of evaluations before the pair resolves: the step ends at the last state evaluated, not accepted whole."""
    pairs, q = sweep_of(max_steps=5)
    s, used = pairs.sweep(np.zeros(1), np.ones(1), np.ones(1), q)
    expected = 0.0
    for _ in range(used):  # the advancement by hand
        expected += (0.01 - 0.0095 * expected - 0.5e-3) / 0.1
    assert used == 5 and s == pytest.approx(expected)
    assert s < 0.009 / 0.0095 and q[0] == pytest.approx(s)
    assert pairs.d[0] == pytest.approx(0.01 - 0.0095 * s) and pairs.exact[0]


def test_sweep_with_enough_steps_finds_the_pair_within_the_tolerance() -> None:
    pairs, q = sweep_of(max_steps=1000)
    s, used = pairs.sweep(np.zeros(1), np.ones(1), np.ones(1), q)
    assert s is not None and 0.01 - 0.0095 * s <= 1e-3 and s >= 0.009 / 0.0095 - 1e-12 and used > 5


# --- solver noise is not a mass -------------------------------------------------------------------------------


def test_planner_rows_that_hold_nothing_have_mass_zero() -> None:
    """Rows that are not force closure hold exactly 0 kg (not 1e-12 to 1e-10 kg of solver noise), unless they hold
    a real weight along -z (an object resting on the fingers: more than a gram)."""
    from egws.planning import evaluate_batch, sample_candidates

    table = evaluate_batch("barrett", "box", sample_candidates(6, ("spherical", "pinch"), seed=1), workers=1)
    held = table["allowable_mass"][~table["force_closure"] & (table["status"] == "no_closure")]
    assert len(held) >= 6 and np.count_nonzero(held == 0.0) >= 5
    assert np.all((held == 0.0) | (held > 1e-3))


def test_gravity_noise_threshold_is_relative_to_the_contacts_reach() -> None:
    r"""Below :math:`10^{-6} R` a scale is noise (0); above it is kept. Two contacts of 10 N and 20 N, :math:`\mu =
    0.5`: :math:`R = 30 \sqrt{1.25} = 33.54` N."""
    from types import SimpleNamespace

    from egws.gravity import _resolved, force_reach

    space = SimpleNamespace(
        contacts=[SimpleNamespace(max_force=10.0, friction=0.5), SimpleNamespace(max_force=20.0, friction=0.5)]
    )
    assert force_reach(space) == pytest.approx(30.0 * np.sqrt(1.25))  # type: ignore[arg-type]
    assert _resolved(3.0e-5, space) == 0.0  # type: ignore[arg-type]
    assert _resolved(3.4e-5, space) == 3.4e-5  # type: ignore[arg-type]


# --- egws plan: outputs, pictures and ports -------------------------------------------------------------------

PLAN = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "4", "--seed", "3", "--workers", "1"]


def no_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make any batch run fail the test: the checks must come before the work."""

    def forbidden(*_: Any, **__: Any) -> Any:
        raise AssertionError("the batch ran before the bad option was refused")

    monkeypatch.setattr("egws.planning.batch.run_batch", forbidden)


def test_plan_keeps_the_plan_when_a_picture_cannot_be_drawn(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A picture's every-facet solve fails: exit 0, the JSON and the Parquet table, and a warning naming it."""
    from egws.analyzer import GraspAnalyzer

    evaluate = GraspAnalyzer.evaluate

    def failing(self: Any, grasp: Any, *, all_facets: bool = False, metrics: bool = True) -> Any:
        if all_facets:
            raise SolverFailed("ray SOCP", "insufficient_progress")
        return evaluate(self, grasp, all_facets=all_facets, metrics=metrics)

    monkeypatch.setattr(GraspAnalyzer, "evaluate", failing)
    out = io.StringIO()
    argv = [*PLAN, "--sampler", "lattice", "--top", "2", "--json", "--out", str(tmp_path / "plan")]  # closures
    assert main(argv, out=out) == 0
    data = json.loads(out.getvalue())
    assert (
        data["files"] == [str(tmp_path / "plan" / "grasps.parquet")]
        and (tmp_path / "plan" / "grasps.parquet").is_file()
    )
    closed = [row for row in data["top"] if row["status"] not in ("failed", "error")]
    assert len(data["warnings"]) == len(closed) > 0
    assert all("not drawn: SolverFailed: ray SOCP" in w for w in data["warnings"])


def test_plan_refuses_an_existing_file_as_out_before_the_batch(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "taken.txt"
    target.write_text("mine")
    no_batch(monkeypatch)
    assert main([*PLAN, "--out", str(target)], out=io.StringIO()) == 2
    err = capsys.readouterr().err
    assert err == f"egws: error: --out {target}: an existing file, not a directory; choose a directory\n"
    assert target.read_text() == "mine"


def test_plan_view_checks_the_port_before_the_batch(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("viser")
    no_batch(monkeypatch)
    assert main([*PLAN, "--view", "--port", "70000"], out=io.StringIO()) == 2
    assert capsys.readouterr().err == "egws: error: --port must be in [0, 65535], got 70000\n"


def test_view_checks_the_screenshot_folder_before_closing(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("viser")

    def forbidden(*_: Any, **__: Any) -> Any:
        raise AssertionError("the hand was closed before the screenshot path was checked")

    monkeypatch.setattr("egws.cli.view.run_grasp", forbidden)
    missing = tmp_path / "missing_dir" / "x.png"
    assert main(["view", "--object", "box", "--grasp", "pinch", "--screenshot", str(missing)], out=io.StringIO()) == 2
    assert (
        capsys.readouterr().err == f"egws: error: --screenshot {missing}: the folder {missing.parent} does not exist\n"
    )


def test_local_engine_caps_workers_at_the_cpus_with_a_warning() -> None:
    from egws.exceptions import EgwsWarning
    from egws.planning.engines import LocalEngine, available_cpus

    cpus = available_cpus()
    with pytest.warns(EgwsWarning, match=rf"--workers {cpus + 30} is more than the {cpus} CPUs here: using {cpus}"):
        engine = LocalEngine(workers=cpus + 30)
    assert engine.workers == cpus
    assert LocalEngine(workers=1).workers == 1


# --- egws dataset: a corrupted part ---------------------------------------------------------------------------

DATASET = ["dataset", "box", "--grasp", "spherical", "--samples-per-object", "3", "--chunk-size", "1", "--workers", "1"]


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_dataset_names_a_corrupt_part_and_redoes_it_on_request(
    damage: str, tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """A damaged chunk file stops the resume with one line naming it; ``--redo-corrupt`` drops and redoes it."""
    pytest.importorskip("pyarrow")
    from egws.planning import read_dataset

    out = tmp_path / "grasps.parquet"
    assert main([*DATASET, "--out", str(out)], out=io.StringIO()) == 0
    before = read_dataset(out)
    part = sorted(out.glob("part-*.parquet"))[1]
    data = part.read_bytes()
    part.write_bytes(data[: len(data) // 2] if damage == "truncated" else b"not a parquet file at all")
    capsys.readouterr()
    assert main([*DATASET, "--out", str(out)], out=io.StringIO()) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"egws: error: {part} is not a readable Parquet file (")
    assert "--redo-corrupt" in err
    text = io.StringIO()
    assert main([*DATASET, "--out", str(out), "--redo-corrupt"], out=text) == 0
    assert f"egws: warning: {part} could not be read" in capsys.readouterr().err
    assert text.getvalue().startswith(f"wrote 1 rows to {out} (2 already there, skipped)")
    after = read_dataset(out)
    assert list(after.candidate_id) == list(before.candidate_id)
    np.testing.assert_array_equal(after["q"], before["q"])


# --- what --gws changes ---------------------------------------------------------------------------------------


def test_gws_says_it_changes_epsilon_and_volume_under_the_coupled_model(capsys: pytest.CaptureFixture[str]) -> None:
    """The coupled Q is the same with l1 and linf; the table says so beside the echoed ``gws linf``."""
    grasp = ["evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90"]
    texts = {}
    for gws in ("l1", "linf"):
        out = io.StringIO()
        assert main([*grasp, "--gws", gws], out=out) == 0
        texts[gws] = out.getvalue()
    q = {gws: re.search(r"Q\s+(\S+) N", text)[1] for gws, text in texts.items()}  # type: ignore[index]
    assert q["l1"] == q["linf"]
    assert "gws linf (epsilon and volume; Q from the torque limits)" in texts["linf"]
    with pytest.raises(SystemExit):
        main(["plan", "--help"], out=io.StringIO())
    assert "coupled model's Q comes from the joint torque limits" in " ".join(capsys.readouterr().out.split())
