"""The egws command line: demo and quality output (table and JSON), one-line errors for bad input, and options
typed the way people type them (negative vectors, URDF hands and their frames, torque limits)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from egws import grasp_quality
from egws.cli import build_parser, main
from egws.cli.common import join_negative_values, value_options
from egws.cli.options import load_hand
from egws.exceptions import ProblemTooLarge, SolverFailed
from egws.io import DEMO_CONTACTS, read_contacts
from egws.io import write_contacts as save_contacts
from egws.objects import object_path

RESULT_KEYS = {
    "q",
    "force_closure",
    "reason",
    "weakest_facet",
    "weakest_facets",
    "notes",
    "weakest_point",
    "direction",
    "facet_count",
    "method",
    "gws",
    "cone_edges",
    "epsilon",
    "volume",
    "torque_length",
    "skipped_facets",
    "time_s",
}


def run(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    code = main(argv, out=out)
    return code, out.getvalue()


def run_json(argv: list[str]) -> dict:
    code, text = run(argv)
    assert code == 0
    assert text.endswith("\n") and text.count("\n") == 1  # one JSON object on one line
    return json.loads(text)


def one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "Traceback" not in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("egws: error: ")
    return lines[0]


def write_contacts(tmp_path: Path, data: object, name: str = "contacts.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


# --- successful runs ------------------------------------------------------------------------------------------


def test_demo_table() -> None:
    code, text = run(["demo"])
    assert code == 0
    assert "force closure" in text
    assert "weakest facet" in text
    assert "1200 facets; method hull, gws l1, 8 cone edges" in text
    result = grasp_quality(object_path("box"), read_contacts(DEMO_CONTACTS))
    assert f"Q               {result.q:.6g} N" in text


def test_demo_json() -> None:
    data = run_json(["demo", "--json"])
    assert set(data) == RESULT_KEYS
    assert data["facet_count"] == 1200
    assert data["force_closure"] is True and data["reason"] is None
    result = grasp_quality(object_path("box"), read_contacts(DEMO_CONTACTS))
    assert data["q"] == pytest.approx(result.q, rel=1e-12)
    assert data["weakest_facet"] == result.weakest_facet


def test_entry_point_runs_as_a_module() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "egws.cli", "demo", "--json"], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    data = json.loads(proc.stdout)
    assert set(data) == RESULT_KEYS and data["q"] > 0.0


def test_quality_json_with_facets(vector: dict) -> None:
    data = run_json(
        ["quality", "--mesh", str(vector["mesh"]), "--contacts", str(vector["contacts_path"]), "--json", "--facets"]
    )
    assert set(data) == RESULT_KEYS | {"facet_forces"}
    assert len(data["facet_forces"]) == data["facet_count"] == 48
    result = grasp_quality(vector["mesh"], vector["contacts"])
    np.testing.assert_allclose(data["facet_forces"], result.facet_forces, rtol=1e-12)
    assert data["q"] == pytest.approx(result.q, rel=1e-12)


def test_quality_json_facets_null_where_not_finite(tmp_path: Path, vector: dict) -> None:
    """A zero-area facet (index 2 of the OBJ) has no force: JSON null there, numbers elsewhere."""
    box = trimesh.creation.box(extents=[0.06] * 3)
    faces = np.insert(np.asarray(box.faces), 2, [0, 0, 1], axis=0)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices] + [
        f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces
    ]
    mesh = tmp_path / "box_with_sliver.obj"
    mesh.write_text("\n".join(lines) + "\n")
    data = run_json(["quality", "--mesh", str(mesh), "--contacts", str(vector["contacts_path"]), "--json", "--facets"])
    assert len(data["facet_forces"]) == 13
    assert data["facet_forces"][2] is None
    assert all(isinstance(v, float) for k, v in enumerate(data["facet_forces"]) if k != 2)
    assert data["skipped_facets"] == [2]


def test_quality_table_with_facets(vector: dict) -> None:
    code, text = run(["quality", "--mesh", str(vector["mesh"]), "--contacts", str(vector["contacts_path"]), "--facets"])
    assert code == 0
    assert "facet  force [N]" in text
    rows = text.split("facet  force [N]\n")[1].strip().splitlines()
    assert len(rows) == 48 and rows[0].split()[0] == "0"


def test_quality_method_lp(vector: dict) -> None:
    data = run_json(
        [
            "quality",
            "--mesh",
            str(vector["mesh"]),
            "--contacts",
            str(vector["contacts_path"]),
            "--json",
            "--method",
            "lp",
        ]
    )
    assert data["method"] == "lp"
    result = grasp_quality(vector["mesh"], vector["contacts"], method="lp")
    assert data["q"] == pytest.approx(result.q, rel=1e-9)
    assert data["weakest_facet"] == result.weakest_facet


def test_quality_torque_length(vector: dict) -> None:
    """--torque-length changes L (and epsilon) but not Q."""
    argv = ["quality", "--mesh", str(vector["mesh"]), "--contacts", str(vector["contacts_path"]), "--json"]
    default = run_json(argv)
    custom = run_json(argv + ["--torque-length", "0.2"])
    assert default["torque_length"] == pytest.approx(0.03, rel=1e-12)
    assert custom["torque_length"] == 0.2
    assert custom["q"] == pytest.approx(default["q"], rel=1e-9)
    assert custom["epsilon"] != pytest.approx(default["epsilon"], rel=1e-3)


# --- errors ---------------------------------------------------------------------------------------------------


def test_missing_mesh_file(tmp_path: Path, vector: dict, capsys) -> None:
    missing = tmp_path / "missing.obj"
    code, text = run(["quality", "--mesh", str(missing), "--contacts", str(vector["contacts_path"])])
    assert code == 2 and text == ""
    assert one_error_line(capsys) == f"egws: error: mesh file not found: {missing}"


def test_missing_contacts_file(tmp_path: Path, vector: dict, capsys) -> None:
    missing = tmp_path / "missing.json"
    code, _ = run(["quality", "--mesh", str(vector["mesh"]), "--contacts", str(missing)])
    assert code == 2
    assert one_error_line(capsys) == f"egws: error: contacts file not found: {missing}"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"contacts": [', "is not valid JSON: "),
        ("[]", 'expected an object {"contacts": [...]}, got list'),
        ('{"contacts": 3}', 'expected an object {"contacts": [...]}'),
        (
            '{"contacts": [{"position": [0, 0], "normal": [1, 0, 0], "friction": 0.5, "max_force": 1}]}',
            "contact 0: position must have shape (3,), got (2,)",
        ),
        (
            '{"contacts": [{"position": [0, 0, 0], "normal": [1, 0, 0], "friction": -1, "max_force": 1}]}',
            "contact 0: friction must be finite and >= 0, got -1.0",
        ),
        ('{"contacts": [{"position": [0, 0, 0], "normal": [1, 0, 0]}]}', "contact 0: contact is missing friction"),
        ('{"contacts": [7]}', "contact 0: a contact must be an object"),
        ('{"contacts": []}', "at least one contact is needed, got none"),
    ],
    ids=[
        "bad-json",
        "top-level-list",
        "contacts-not-a-list",
        "bad-shape",
        "bad-friction",
        "missing-keys",
        "not-an-object",
        "empty",
    ],
)
def test_bad_contacts_file(tmp_path: Path, vector: dict, capsys, content: str, message: str) -> None:
    path = tmp_path / "contacts.json"
    path.write_text(content)
    code, _ = run(["quality", "--mesh", str(vector["mesh"]), "--contacts", str(path)])
    assert code == 2
    assert message in one_error_line(capsys)


def test_contacts_not_a_list_names_what_came(tmp_path: Path, vector: dict, capsys) -> None:
    path = write_contacts(tmp_path, {"contacts": 3})
    run(["quality", "--mesh", str(vector["mesh"]), "--contacts", str(path)])
    assert "int" in one_error_line(capsys)


def test_unreadable_mesh(tmp_path: Path, vector: dict, capsys) -> None:
    mesh = tmp_path / "broken.ply"
    mesh.write_text("ply\nbroken")
    code, _ = run(["quality", "--mesh", str(mesh), "--contacts", str(vector["contacts_path"])])
    assert code == 2
    assert one_error_line(capsys).startswith(f"egws: error: cannot read mesh {mesh}: ")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["demo", "--method", "qhull"], "argument --method: invalid choice: 'qhull'"),
        (["demo", "--gws", "l2"], "argument --gws: invalid choice: 'l2'"),
        (["demo", "--cone-edges", "many"], "argument --cone-edges: invalid int value: 'many'"),
        (["quality", "--contacts", "c.json"], "the following arguments are required: --mesh"),
        (["polish"], "argument COMMAND: invalid choice: 'polish'"),
    ],
)
def test_bad_arguments(capsys, argv: list[str], message: str) -> None:
    with pytest.raises(SystemExit) as info:
        run(argv)
    assert info.value.code == 2
    line = one_error_line(capsys)
    assert message in line
    assert line.endswith("(see 'egws --help')")


def test_bad_cone_edges_value(capsys) -> None:
    code, _ = run(["demo", "--cone-edges", "2"])
    assert code == 2
    assert one_error_line(capsys) == "egws: error: cone_edges must be an integer >= 3, got 2"


def test_no_command_prints_help(capsys) -> None:
    code, _ = run([])
    assert code == 2
    assert "usage: egws" in capsys.readouterr().err


def test_demo_plot_writes_a_png(tmp_path: Path, capsys) -> None:
    target = tmp_path / "demo.png"
    code, _ = run(["demo", "--plot", str(target)])
    assert code == 0 and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_contacts_file_round_trip(tmp_path: Path) -> None:
    contacts = read_contacts(DEMO_CONTACTS)
    again = read_contacts(save_contacts(tmp_path / "again.json", contacts))
    assert [c.to_dict() for c in again] == [c.to_dict() for c in contacts]
    assert main(["quality", "--mesh", str(object_path("box")), "--contacts", str(tmp_path / "again.json")]) == 0


def test_python_dash_m_egws_works_like_egws() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "egws", "demo", "--json"], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["q"] == pytest.approx(run_json(["demo", "--json"])["q"], rel=1e-12)


def test_help_lists_every_command_and_each_hands_preshapes(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in ("quality", "demo", "evaluate", "render", "reproduce"))
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = capsys.readouterr().out
    assert "preshapes: pinch, spherical, cylindrical, flexion" in text  # the Barrett
    assert "--palm-frame" in text and "--tip-frames" in text and "urdf|TAU" in text


# --- options typed as people type them ------------------------------------------------------------------------


def test_negative_vector_values_are_joined_to_their_option() -> None:
    options = value_options(build_parser(["evaluate"]))
    assert {"--approach", "--offset", "--gravity", "--pose", "--roll"} <= options and "--json" not in options
    argv = ["evaluate", "--approach", "-1,0,0", "--offset", "-.01,0,0", "--roll", "-30", "--json", "--", "-1"]
    assert join_negative_values(argv, options) == [
        "evaluate",
        "--approach=-1,0,0",
        "--offset=-.01,0,0",
        "--roll=-30",
        "--json",
        "--",
        "-1",
    ]


def test_negative_vectors_parse_as_typed() -> None:
    """``--offset -0.01,0,0 --gravity -1,0,0`` failed with 'expected one argument'; typed with '=' it worked."""
    base = ["evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--json"]
    typed = run_json([*base, "--offset", "-0.01,0,0", "--gravity", "-1,0,0", "--approach", "-0,0,-1"])
    joined = run_json([*base, "--offset=-0.01,0,0", "--gravity=-1,0,0"])
    assert typed["gravity_direction"] == [-1.0, 0.0, 0.0]
    assert typed["q"] == pytest.approx(joined["q"], rel=1e-12) and typed["q"] > 0.0
    np.testing.assert_allclose(typed["hand_pose"], joined["hand_pose"], atol=1e-12)


def test_approach_from_minus_x_parses_as_typed() -> None:
    data = run_json(["evaluate", "--object", "cylinder", "--grasp", "spherical", "--approach", "-1,0,0", "--json"])
    pose = np.asarray(data["hand_pose"])
    np.testing.assert_allclose(pose[:3, 2], [-1.0, 0.0, 0.0], atol=1e-12)  # the palm's z axis is the approach
    assert pose[0, 3] > 0.03  # the palm starts on the +x side of the cylinder and moves toward -x


def test_missing_urdf_is_named_in_the_users_words(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "hands" / "my_hand.urdf"
    code, _ = run(["evaluate", "--object", "box", "--grasp", "flexion", "--hand", str(missing)])
    assert code == 2
    assert one_error_line(capsys).startswith(f"egws: error: --hand: file not found: {missing}")
    code, _ = run(["evaluate", "--object", "box", "--grasp", "flexion", "--hand", "shadow"])
    assert code == 2 and "--hand: unknown hand 'shadow'" in one_error_line(capsys)


def _hand(argv: list[str]):
    args = build_parser(["evaluate"]).parse_args(["evaluate", "--object", "box", "--grasp", "flexion", *argv])
    return load_hand(args)


def test_urdf_hand_palm_and_tip_frames(capsys) -> None:
    """The Allegro URDF of example-robot-data has no frame 'palm': --palm-frame names its palm, and a wrong name
    gives one line that lists the frames there are."""
    from egws.hand.allegro import ALLEGRO_RIGHT_TIP_FRAMES, allegro_urdf_path

    urdf = str(allegro_urdf_path())
    hand = _hand(["--hand", urdf, "--palm-frame", "palm_link", "--tip-frames", ",".join(ALLEGRO_RIGHT_TIP_FRAMES[:2])])
    assert hand.palm_frame == "palm_link" and [f.tip_frame for f in hand.fingers] == list(ALLEGRO_RIGHT_TIP_FRAMES[:2])
    code, _ = run(["evaluate", "--object", "box", "--grasp", "flexion", "--hand", urdf, "--palm-frame", "palm"])
    assert code == 2
    line = one_error_line(capsys)
    assert "'palm' is not in the model; available: " in line and "link_3.0_tip" in line


def test_torque_limit_defaults_to_each_hands_own() -> None:
    """The Barrett gets the paper's 1 N*m; the Allegro keeps its URDF's 15 N*m unless told (urdf or a value)."""
    np.testing.assert_allclose(_hand([]).tau_max, 1.0)
    allegro = _hand(["--hand", "allegro"])
    assert np.all(allegro.tau_max > 1.0)
    np.testing.assert_allclose(_hand(["--hand", "allegro", "--torque-limit", "urdf"]).tau_max, allegro.tau_max)
    np.testing.assert_allclose(_hand(["--hand", "allegro", "--torque-limit", "0.5"]).tau_max, 0.5)
    np.testing.assert_allclose(_hand(["--torque-limit", "2"]).tau_max, 2.0)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("-1", "--torque-limit must be finite and > 0 [N*m] (or 'default', 'urdf'), got -1.0"),
        ("lots", "'urdf' or a torque"),
    ],
)
def test_bad_torque_limit(capsys, value: str, message: str) -> None:
    code, _ = run(["evaluate", "--object", "box", "--grasp", "pinch", "--torque-limit", value])
    assert code == 2 and message in one_error_line(capsys)


def test_q_zero_table_names_no_weakest_facet(tmp_path: Path) -> None:
    """Two opposed contacts on the box resist no torque about their line: Q = 0 and no facet is the weakest (the
    table used to say 'facet 400 (tied with 799 more)')."""
    path = write_contacts(
        tmp_path,
        {
            "contacts": [
                {"position": [0.03, 0, 0], "normal": [-1, 0, 0], "friction": 0.5, "max_force": 2.0},
                {"position": [-0.03, 0, 0], "normal": [1, 0, 0], "friction": 0.5, "max_force": 2.0},
            ]
        },
    )
    code, text = run(["quality", "--mesh", str(object_path("box")), "--contacts", str(path)])
    assert code == 0
    assert "weakest facet   none: Q = 0" in text and "tied with" not in text and "direction" not in text
    data = run_json(["quality", "--mesh", str(object_path("box")), "--contacts", str(path), "--json"])
    assert data["q"] == 0.0 and data["weakest_facet"] is None and data["weakest_facets"] == []


def test_reproduce_ends_with_why_its_values_differ() -> None:
    code, text = run(["reproduce"])
    assert code == 0
    last = text.strip().splitlines()[-1]
    assert "does not publish" in last and "geometry" in last and "poses" in last and "friction" in last
    assert "differ" in last


def test_help_loads_no_heavy_dependency() -> None:
    """``egws --help`` imports every command module but none of Pinocchio, coal, cvxpy, trimesh or matplotlib."""
    script = (
        "import sys, contextlib, io\n"
        "from egws.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.suppress(SystemExit):\n"
        "    main(['--help'])\n"
        "assert 'reproduce' in out.getvalue()\n"
        "print(sorted(m for m in ('pinocchio', 'coal', 'cvxpy', 'trimesh', 'matplotlib') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True)
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("error", "status", "message"),
    [
        (MemoryError(), 1, "egws: error: out of memory; try a smaller problem"),
        (SolverFailed("ray LP", "infeasible"), 1, "egws: error: ray LP: solver returned status 'infeasible'"),
        (ProblemTooLarge("the linf hull would have 1e12 facets"), 2, "egws: error: the linf hull would have"),
    ],
)
def test_failures_are_one_line_with_their_status(monkeypatch, capsys, error, status, message) -> None:
    """A failed computation exits with 1, input too large to compute with 2; never a traceback."""
    import egws.cli.quality

    def fail(*_args: object) -> int:
        raise error

    monkeypatch.setattr(egws.cli.quality, "evaluate_file", fail)
    code, _ = run(["demo"])
    assert code == status
    assert one_error_line(capsys).startswith(message)


def test_a_warning_is_one_line_once(capsys) -> None:
    """Friction 100 is warned about by the analyzer and again by the quality: the user reads it once."""
    code, _ = run(["evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--friction", "100"])
    assert code == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("egws: warning: friction 100 is above")


def test_coupled_force_model_needs_no_method(capsys) -> None:
    """``--force-model coupled`` is solved with the conic backend unless told otherwise; told hull, it refuses."""
    data = run_json(
        ["evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--force-model", "coupled", "--json"]
    )
    assert data["method"] == "conic" and data["q"] > 0.0
    assert (
        run(["evaluate", "--object", "box", "--grasp", "pinch", "--force-model", "coupled", "--method", "hull"])[0] == 2
    )
    assert "needs method='conic'" in one_error_line(capsys)


def test_names_written_out_for_a_light_import_are_the_registries() -> None:
    """The settings check names without importing the robot libraries; they must stay the registries' keys."""
    from egws.evaluation import FORCE_BOUNDS
    from egws.force_models import TORQUE_MODEL_NAMES
    from egws.hand.axis import PALM_AXES
    from egws.hand.transmission import TORQUE_MODELS
    from egws.settings import BOUND_NAMES, PALM_AXIS_NAMES

    assert set(PALM_AXIS_NAMES) == set(PALM_AXES)
    assert TORQUE_MODEL_NAMES == tuple(TORQUE_MODELS)
    assert BOUND_NAMES == tuple(FORCE_BOUNDS)


def test_quality_surface_options_as_a_user_types_them(tmp_path, capsys) -> None:
    """--flip-normals reverses an outward normal (a warning, the same Q); --surface-tolerance admits a contact off."""
    import dataclasses

    box = str(object_path("box"))
    contacts = read_contacts(DEMO_CONTACTS)
    flipped = [dataclasses.replace(contacts[0], normal=-contacts[0].normal), *contacts[1:]]
    path = save_contacts(tmp_path / "flipped.json", flipped)
    assert run(["quality", "--mesh", box, "--contacts", str(path), "--json"])[0] == 2
    assert "points out of the object" in one_error_line(capsys)
    code, text = run(["quality", "--mesh", box, "--contacts", str(path), "--json", "--flip-normals"])
    reference = run_json(["quality", "--mesh", box, "--contacts", str(DEMO_CONTACTS), "--json"])
    assert code == 0 and json.loads(text)["q"] == pytest.approx(reference["q"], rel=1e-12)
    assert "flipped" in capsys.readouterr().err
    off = [dataclasses.replace(contacts[0], position=contacts[0].position + [0.003, 0, 0]), *contacts[1:]]
    path = save_contacts(tmp_path / "off.json", off)
    assert run(["quality", "--mesh", box, "--contacts", str(path), "--json"])[0] == 2
    capsys.readouterr()
    assert run(["quality", "--mesh", box, "--contacts", str(path), "--json", "--surface-tolerance", "0.005"])[0] == 0
