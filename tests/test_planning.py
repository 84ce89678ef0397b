"""Planning: sampling, batch evaluation over processes, the columnar table, resumable datasets, engines, CLI."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from egws import GraspAnalyzer, barrett_hand
from egws.cli import main
from egws.exceptions import InvalidInput
from egws.objects import object_path
from egws.planning import (
    Candidate,
    DatasetSettings,
    EngineUnavailable,
    GraspTable,
    evaluate_batch,
    fibonacci_sphere,
    read_dataset,
    sample_candidates,
    write_dataset,
)
from egws.planning.dataset import METADATA, DatasetMismatch
from egws.planning.evaluate import AnalyzerSpec, analyzer_for
from egws.planning.table import COLUMNS, egws_version

#: A few candidates on the box: cheap to close (about 30 ms each) and with both outcomes among them.
BOX_CANDIDATES = sample_candidates(4, ("spherical", "pinch"), seed=3)


def rows_equal(a: GraspTable, b: GraspTable) -> None:
    """Every column but the timings identical (NaN equal to NaN)."""
    assert len(a) == len(b)
    assert a.joint_names == b.joint_names
    for name in COLUMNS:
        if name.startswith("t_"):
            continue
        x, y = a[name], b[name]
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


@pytest.fixture(scope="module")
def box_table() -> GraspTable:
    return evaluate_batch("barrett", "box", BOX_CANDIDATES, workers=1)


# --- sampling -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [50, 400])
def test_fibonacci_sphere_is_even(n: int) -> None:
    r"""Unit points, centroid at the origin, equal-area bands, and nearest neighbours all about :math:`\sqrt{4\pi/n}`.

    The cap :math:`z > 1/2` has a quarter of the sphere's area (:math:`2\pi(1 - 1/2) / 4\pi`), so it holds n/4
    points. For random points the smallest nearest-neighbour distance falls near 0.01 of the spacing, far under 0.8.
    """
    p = fibonacci_sphere(n)
    assert p.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0)
    assert np.linalg.norm(p.mean(axis=0)) < 1.0 / n
    assert abs(np.count_nonzero(p[:, 2] > 0.5) - n / 4) <= 1
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1) / math.sqrt(4 * math.pi / n)
    assert nearest.min() > 0.8 and nearest.max() < 1.1


def test_sampling_is_deterministic_and_even_for_every_seed() -> None:
    a = sample_candidates(40, ("spherical", "pinch"), seed=7, standoff=(0.001, 0.004), max_offset=0.01)
    b = sample_candidates(40, ("spherical", "pinch"), seed=7, standoff=(0.001, 0.004), max_offset=0.01)
    c = sample_candidates(40, ("spherical", "pinch"), seed=8, standoff=(0.001, 0.004), max_offset=0.01)
    assert a == b and [x.id for x in a] == [x.id for x in b]
    assert {x.id for x in a}.isdisjoint(x.id for x in c)
    assert a[13:57] == sample_candidates(
        40, ("spherical", "pinch"), seed=7, standoff=(0.001, 0.004), max_offset=0.01, start=13, stop=57
    )
    assert [x.preshape for x in a] == ["spherical"] * 40 + ["pinch"] * 40
    directions = np.array([x.approach for x in a[:40]])
    d = np.linalg.norm(directions[:, None] - directions[None], axis=2)
    np.fill_diagonal(d, np.inf)
    spacing = math.sqrt(4 * math.pi / 40)
    assert d.min(axis=1).min() > 0.8 * spacing  # a rotated lattice stays a lattice
    for x in a:
        assert 0.001 <= x.standoff <= 0.004 and 0.0 <= x.roll < 2 * math.pi
        assert np.linalg.norm(x.offset) <= 0.01 + 1e-12
        assert abs(np.dot(x.offset, x.approach)) < 1e-12  # offsets lie in the plane normal to the approach


def test_candidate_values_and_id() -> None:
    c = Candidate("spherical", (0.0, 0.0, -2.0), 0.5)
    assert c.approach == (0.0, 0.0, -1.0)
    # the id is a hash of the exact values, the same in every process and version (no Python hash seed)
    assert c.id == "6f90a188f69ab92d"
    assert Candidate("spherical", (0.0, 0.0, -1.0), 0.5).id == c.id
    assert Candidate("spherical", (0.0, 0.0, -1.0), 0.5000001).id != c.id
    assert Candidate.from_pose("pinch", np.eye(4)).pose == tuple(np.eye(4).ravel())
    with pytest.raises(InvalidInput, match="exactly one"):
        Candidate("spherical", (0, 0, 1), pose=tuple(np.eye(4).ravel()))
    with pytest.raises(InvalidInput, match="non-zero"):
        Candidate("spherical", (0, 0, 0))
    with pytest.raises(InvalidInput, match="standoff"):
        Candidate("spherical", (0, 0, 1), standoff=-1e-3)
    with pytest.raises(InvalidInput, match="count"):
        sample_candidates(0)


# --- batch ----------------------------------------------------------------------------------------------------


def test_one_and_two_workers_give_the_same_rows(box_table: GraspTable) -> None:
    two = evaluate_batch("barrett", "box", BOX_CANDIDATES, workers=2)
    rows_equal(box_table, two)
    assert list(box_table.candidate_id) == [c.id for c in BOX_CANDIDATES]  # input order
    assert set(box_table["status"]) <= {"ok", "no_closure"}
    assert np.all(np.isfinite(box_table.q))


def test_batch_rows_match_the_analyzer(box_table: GraspTable) -> None:
    """Each row holds what closing and evaluating its candidate one at a time gives."""
    from egws.planning import evaluate_candidate
    from egws.planning.evaluate import AnalyzerSpec, analyzer_for

    analyzer = analyzer_for(AnalyzerSpec(hand="barrett", object="box"))
    for row, candidate in enumerate(BOX_CANDIDATES[:3]):
        result = evaluate_candidate(analyzer, candidate)
        assert box_table.q[row] == result.q
        np.testing.assert_array_equal(box_table["joint_positions"][row], result.grasp.q)
        np.testing.assert_array_equal(box_table.palm_pose(row), result.grasp.palm_pose)
        assert box_table["allowable_mass"][row] == analyzer.gravity(result).allowable_mass


def test_candidates_on_an_analyzer_built_by_hand(box_table: GraspTable) -> None:
    """evaluate_candidates on any GraspAnalyzer (the facade's in-process path) gives the batch's rows."""
    from egws.planning import evaluate_candidates

    analyzer = GraspAnalyzer(barrett_hand(torque_limits=1.0), object_path("box"))
    table = evaluate_candidates(analyzer, BOX_CANDIDATES)
    np.testing.assert_array_equal(table.q, box_table.q)
    np.testing.assert_array_equal(table["pose"], box_table["pose"])
    assert table["hand"][0] == analyzer.hand.name and table["object"][0].endswith("box.obj")


def test_a_failing_candidate_is_a_row_with_its_reason() -> None:
    inside = Candidate.from_pose("spherical", np.eye(4))  # palm at the box's centre: the hand starts inside
    far = np.eye(4)
    far[:3, 3] = (0.0, 0.0, 1.0)  # one metre above: the hand closes on nothing
    candidates = [BOX_CANDIDATES[0], inside, Candidate.from_pose("spherical", far)]
    table = evaluate_batch("barrett", "box", candidates, workers=1)
    assert list(table["status"][1:]) == ["failed", "no_closure"]
    assert table["reason"][1].startswith("grasp: the hand intersects the object") and np.isnan(table.q[1])
    assert np.isnan(table["joint_positions"][1]).all() and not table["force_closure"][1]
    assert table.q[2] == 0.0 and "no contact" in table["reason"][2]
    assert table["n_contacts"][2] == 0 and table["weakest_facet"][2] == -1
    assert table.ranking()[-1] == 1  # a failed row ranks last
    with pytest.raises(InvalidInput, match="preshape"):  # bad input fails once, before any candidate
        evaluate_batch("barrett", "box", [Candidate("nonsense", (0, 0, -1))], workers=1)


def test_solver_failures_and_bugs_are_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    """An EgwsError (a solver that fails) is status "failed", any other exception "error"; the other rows stay."""
    from egws.exceptions import SolverFailed
    from egws.planning import evaluate_candidates

    analyzer = GraspAnalyzer(barrett_hand(torque_limits=1.0), object_path("box"))
    middle = evaluate_candidates(analyzer, BOX_CANDIDATES[1:2])
    real = analyzer.grasp
    calls = iter([SolverFailed("ray LP", "infeasible_inaccurate"), None, ZeroDivisionError("boom")])

    def flaky(*args: object, **kwargs: object) -> object:
        failure = next(calls)
        if failure is not None:
            raise failure
        return real(*args, **kwargs)

    monkeypatch.setattr(analyzer, "grasp", flaky)
    table = evaluate_candidates(analyzer, BOX_CANDIDATES[:3])
    assert list(table["status"]) == ["failed", middle["status"][0], "error"] and table.q[1] == middle.q[0]
    assert "infeasible_inaccurate" in table["reason"][0] and table["reason"][2] == "grasp: ZeroDivisionError: boom"
    assert np.isfinite(table.q[1]) and np.isnan(table.q[[0, 2]]).all()


def test_table_converts_to_pandas_and_arrow(box_table: GraspTable) -> None:
    frame = box_table.to_pandas()
    assert len(frame) == len(box_table)
    np.testing.assert_array_equal(frame["q"].to_numpy(), box_table.q)
    np.testing.assert_array_equal(frame["pose_23"].to_numpy(), box_table["pose"][:, 11])
    assert frame["q"].dtype == np.float64 and frame["force_closure"].dtype == bool
    assert [f"q_{j}" for j in box_table.joint_names] == [c for c in frame.columns if c.startswith("q_")]
    arrow = box_table.to_arrow()
    assert arrow.num_rows == len(box_table) and arrow.schema.field("pose").type.list_size == 16
    rows_equal(GraspTable.from_arrow(arrow), box_table)
    assert not box_table.q.flags.writeable
    top = box_table.top(2)
    assert top.q[0] == np.nanmax(box_table.q) and top.q[0] >= top.q[1]


# --- datasets -------------------------------------------------------------------------------------------------

SETTINGS = DatasetSettings(preshapes=("spherical",), samples_per_object=3, chunk_size=2)


def test_dataset_resume_skips_written_rows(tmp_path: Path) -> None:
    out = tmp_path / "grasps.parquet"
    first = write_dataset(["box", "cup"], out, SETTINGS, workers=1)
    assert (first.written, first.skipped, len(first.files)) == (6, 0, 4)
    again = write_dataset(["box", "cup"], out, SETTINGS, workers=1)
    assert (again.written, again.skipped, again.files) == (0, 6, ())
    full = read_dataset(out)
    # an interrupted run: one chunk lost, a temporary file left behind
    first.files[1].unlink()
    (out / ".part-x.parquet.tmp").write_bytes(b"partial")
    resumed = write_dataset(["box", "cup"], out, SETTINGS, workers=1)
    assert (resumed.written, resumed.skipped) == (1, 5)
    assert not (out / ".part-x.parquet.tmp").exists()
    rows_equal(read_dataset(out), full)
    assert sorted(set(full["object"])) == ["box", "cup"] and len(set(full.candidate_id)) == 3


def test_dataset_from_before_a_setting_was_added_resumes_under_its_old_value(tmp_path: Path) -> None:
    """Metadata without ``engagement_law`` (written before the setting existed, with the smoothstep) resumes under
    the smoothstep and is refused under the exponential law, naming the setting."""
    out = tmp_path / "grasps.parquet"
    settings = DatasetSettings(preshapes=("pinch",), samples_per_object=1)
    write_dataset(["box"], out, settings, workers=1)
    meta = json.loads((out / METADATA).read_text())
    del meta["settings"]["engagement_law"]
    (out / METADATA).write_text(json.dumps(meta))
    again = write_dataset(["box"], out, settings, workers=1)
    assert (again.written, again.skipped) == (0, 1)
    with pytest.raises(DatasetMismatch, match="engagement_law='smoothstep' \\(now 'exponential'\\)"):
        write_dataset(["box"], out, settings.replace(engagement_law="exponential"), workers=1)


def test_interrupted_dataset_run_resumes(tmp_path: Path) -> None:
    """A run stopped after its first chunk keeps that chunk; the rerun writes the rest and nothing twice."""
    out = tmp_path / "grasps.parquet"

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_dataset(["box"], out, SETTINGS, workers=1, progress=stop)
    assert len(read_dataset(out)) == 2  # the first chunk, whole
    resumed = write_dataset(["box"], out, SETTINGS, workers=1)
    assert (resumed.written, resumed.skipped) == (1, 2)
    table = read_dataset(out)
    assert len(table) == 3 and len(set(table.candidate_id)) == 3


def test_dataset_of_other_version_or_settings_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "grasps.parquet"
    write_dataset(["box"], out, DatasetSettings(preshapes=("pinch",), samples_per_object=1), workers=1)
    with pytest.raises(DatasetMismatch, match="other settings: seed=0 \\(now 1\\)"):
        write_dataset(["box"], out, DatasetSettings(preshapes=("pinch",), samples_per_object=1, seed=1), workers=1)
    meta = json.loads((out / METADATA).read_text())
    meta["egws_version"] = "0.0.1"
    (out / METADATA).write_text(json.dumps(meta))
    with pytest.raises(DatasetMismatch, match="written by egws 0.0.1"):
        write_dataset(["box"], out, DatasetSettings(preshapes=("pinch",), samples_per_object=1), workers=1)
    # format 2 stored engagement_band null for the hard rule, which now means the engaged default: refused
    meta = json.loads((out / METADATA).read_text())
    meta["egws_version"] = egws_version()
    meta["format"] = 2
    (out / METADATA).write_text(json.dumps(meta))
    with pytest.raises(DatasetMismatch, match=r"\(format 2\), this is egws .* \(format 3\)"):
        write_dataset(["box"], out, DatasetSettings(preshapes=("pinch",), samples_per_object=1), workers=1)
    (tmp_path / "file.parquet").write_bytes(b"x")
    with pytest.raises(DatasetMismatch, match="is a file"):
        write_dataset(["box"], tmp_path / "file.parquet", SETTINGS, workers=1)


def test_ray_and_local_engines_write_the_same_rows(tmp_path: Path) -> None:
    """A local Ray instance on 127.0.0.1 (one CPU, small object store), started and stopped here."""
    ray = pytest.importorskip("ray")
    settings = DatasetSettings(preshapes=("pinch",), samples_per_object=2, chunk_size=1)
    write_dataset(["box"], tmp_path / "local", settings, workers=1)
    ray.init(
        address="local",
        num_cpus=1,
        include_dashboard=False,
        _node_ip_address="127.0.0.1",
        object_store_memory=80 * 1024**2,
        log_to_driver=False,
    )
    try:
        summary = write_dataset(["box"], tmp_path / "ray", settings, engine="ray", workers=1)
    finally:
        ray.shutdown()
    assert summary.written == 2
    rows_equal(read_dataset(tmp_path / "ray"), read_dataset(tmp_path / "local"))


def test_ray_address_that_does_not_answer_is_one_error() -> None:
    pytest.importorskip("ray")
    with pytest.raises(EngineUnavailable, match="no Ray cluster answers at 127.0.0.1:1 within 0.5 s"):
        evaluate_batch("barrett", "box", BOX_CANDIDATES[:1], engine="ray", address="127.0.0.1:1", timeout=0.5)
    with pytest.raises(InvalidInput, match="unknown engine 'spark'; available: local, ray"):
        evaluate_batch("barrett", "box", BOX_CANDIDATES[:1], engine="spark")


# --- command line ---------------------------------------------------------------------------------------------


def run_cli(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    return main(argv, out=out), out.getvalue()


def test_cli_plan_json(tmp_path: Path) -> None:
    argv = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "4", "--seed", "3", "--workers", "1"]
    code, text = run_cli([*argv, "--top", "2", "--json", "--out", str(tmp_path)])
    assert code == 0
    data = json.loads(text)
    assert data["candidates"] == 4 and len(data["top"]) == 2
    best = data["top"][0]
    scene = analyzer_for(AnalyzerSpec(hand="barrett", object="box")).scene  # the default sampler is the guided one
    guided = sample_candidates(4, ("spherical",), seed=3, sampler="guided", scene=scene)
    expected = evaluate_batch("barrett", "box", guided, workers=1)
    assert best["q"] == np.max(expected.q) and best["id"] in set(expected.candidate_id)
    assert np.asarray(best["pose"]).shape == (4, 4) and len(best["joint_positions"]) == 8
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "grasps.parquet").num_rows == 4
    assert len(list(tmp_path.glob("top-*.png"))) == 2


def test_cli_plan_verify_simulates_the_best_grasp() -> None:
    """--verify after --refine simulates the refined grasp: its Q is the refined row's, not the sampled pose's."""
    pytest.importorskip("mujoco")
    argv = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "6", "--workers", "1", "--top", "1"]
    code, text = run_cli([*argv, "--json"])
    sampled = json.loads(text)["top"][0]
    code, text = run_cli([*argv, "--verify", "1", "--refine", "1", "--refine-steps", "2", "--json"])
    data = json.loads(text)
    assert code == 0 and data["top"][0]["force_closure"] and data["refined_rows"] == 1
    assert data["top"][0]["id"] == sampled["id"] and data["top"][0]["q"] > sampled["q"]  # the refinement moved it
    (verified,) = data["verified"]
    assert verified["id"] == data["top"][0]["id"] and verified["q"] == data["top"][0]["q"]
    assert verified["simulated"] > 0 and set(verified["predicted"]) >= {"coupled", "paper_l1"}


def test_cli_dataset_json_and_resume(tmp_path: Path) -> None:
    argv = ["dataset", "box", "--out", str(tmp_path / "d"), "--samples-per-object", "2", "--grasp", "pinch"]
    code, text = run_cli([*argv, "--workers", "1", "--json"])
    assert code == 0 and json.loads(text)["written"] == 2
    code, text = run_cli([*argv, "--workers", "1", "--json"])
    assert code == 0 and (json.loads(text)["written"], json.loads(text)["skipped"]) == (0, 2)
    code, _ = run_cli([*argv, "--seed", "5"])  # other settings on the same dataset
    assert code == 2


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "--object", "box", "--samples", "0"], "--samples must be >= 1"),
        (["plan", "--object", "sphere"], "--object must be one of"),
        (["plan", "--object", "box", "--grasp", "fist"], "has the preshapes"),
        (["plan", "--object", "box", "--hand", "shadow"], "unknown hand"),
        (["dataset", "box", "--out", "{tmp}", "--engine", "ray", "--address", "127.0.0.1:1", "--timeout", "1"], "Ray"),
    ],
)
def test_cli_bad_input_is_one_line_and_status_2(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if "ray" in argv:
        pytest.importorskip("ray")
    code, _ = run_cli([a.replace("{tmp}", str(tmp_path / "d")) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "d").exists()  # nothing written for a run that could not start


def test_cli_plan_view_serves_the_top_grasps_and_stops(monkeypatch) -> None:
    """``egws plan --view`` serves the best grasps on the loopback interface; Ctrl-C (here at once) stops it."""
    pytest.importorskip("viser")
    import socket
    import time

    import egws.viewer.server as server_module

    served: list[str] = []

    monkeypatch.setattr(server_module.ViewerServer, "serve_forever", server_module.ViewerServer.stop)  # Ctrl-C at once
    original_show = __import__("egws.viewer", fromlist=["show"]).show

    def spy(*args, **kwargs):
        server = original_show(*args, **kwargs)
        served.append(server.url)
        return server

    monkeypatch.setattr("egws.viewer.show", spy)
    argv = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "4", "--seed", "3", "--workers", "1"]
    code, text = run_cli([*argv, "--top", "2", "--view", "--port", "0"])
    assert code == 0 and served and served[0].startswith("http://127.0.0.1:")
    assert f"egws plan --view: {served[0]}" in text
    port = int(served[0].rstrip("/").rsplit(":", 1)[1])
    time.sleep(0.2)
    with socket.socket() as probe:  # the server released its port
        probe.bind(("127.0.0.1", port))


def test_every_column_is_an_attribute(box_table: GraspTable) -> None:
    """What a planner reads is named: ``table.force_closure``, ``table.status``... are the columns themselves."""
    from egws.planning.table import COLUMNS

    for name in COLUMNS:
        assert getattr(box_table, name) is box_table[name]
    np.testing.assert_array_equal(box_table.palm_pose(0), box_table.pose[0].reshape(4, 4))
    with pytest.raises(AttributeError, match="no attribute or column 'qq'"):
        _ = box_table.qq
    assert {"force_closure", "allowable_mass", "q"} <= set(dir(box_table))
