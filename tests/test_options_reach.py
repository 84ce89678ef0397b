"""Every option of every command reaches what it changes, or the command refuses it: an accepted option that changes
nothing is a defect (``egws plan --torque-model motors`` once reached no worker).

Three layers:
1. every settings option of every command reaches the analyzer the command builds (captured at its construction,
   the planner's workers included: ``--workers 1`` runs them in this process);
2. every field of :class:`egws.settings.Settings` changes the evaluation of a fixed grasp (or, where two methods
   must agree by design, the method that ran);
3. every other option of every command is covered: a check here, or a named test elsewhere that exercises it.
   An option added to a parser without an entry fails :func:`test_every_option_is_covered`.
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

import egws
from egws.cli import build_parser, main
from egws.cli.options import SETTINGS_OPTIONS, option_of
from egws.hand.barrett import barrett_urdf_path
from egws.objects import object_path
from egws.settings import Settings

#: The Barrett's URDF by path: a hand file, which takes --package-dir and --hand-root.
BARRETT = str(barrett_urdf_path())


class Reached(BaseException):
    """Raised by the capturing analyzer: the command got as far as building its analyzer (not an ``Exception``,
    so that no ``except`` of the command turns it into an exit status)."""


#: A non-default value of each settings option and the field value it must arrive as (with the options it needs).
SETTING_VALUES: dict[str, tuple[str, object] | tuple[str, object, tuple[str, ...]]] = {
    "--hand": ("allegro", "allegro"),
    "--torque-limit": ("0.7", 0.7),
    "--palm-frame": ("palm", "palm"),
    "--tip-frames": ("f1_tip,f2_tip", ("f1_tip", "f2_tip")),
    "--package-dir": (str(Path(__file__).parent), (str(Path(__file__).parent.resolve()),), ("--hand", BARRETT)),
    "--hand-root": ("bh_base_link", "bh_base_link", ("--hand", BARRETT)),
    "--palm-axis": ("-z", "-z"),
    "--units": ("cm", "cm"),
    "--scale": ("1.2", (1.2, 1.2, 1.2)),
    "--raw-mesh": ("", False),
    "--friction": ("0.3", 0.3),
    "--force-model": ("paper", "paper"),
    "--torque-model": ("motors", "motors"),
    "--bounds": ("lp", "lp"),
    "--patches": ("off", False),
    "--palm-max-force": ("4", 4.0),
    "--crease-radius": ("0", 0.0),
    "--engagement-band": ("0.001", 0.001),
    "--engagement-law": ("exponential", "exponential"),
    "--method": ("lp", "lp", ("--force-model", "paper")),
    "--gws": ("linf", "linf"),
    "--cone-edges": ("6", 6),
}

#: The smallest command line of each command that builds an analyzer.
BASES: dict[str, list[str]] = {
    "evaluate": ["--object", "cup", "--grasp", "flexion"],
    "render": ["--object", "cup", "--grasp", "flexion", "--out", "{tmp}/x.png"],
    "view": ["--object", "cup", "--grasp", "flexion", "--port", "0", "--screenshot", "{tmp}/x.png"],
    "simulate": ["--object", "cup", "--grasp", "flexion", "--no-progress"],
    "refine": ["--object", "cup", "--grasp", "flexion", "--steps", "1"],
    "robust": ["--object", "cup", "--grasp", "flexion", "--samples", "1"],
    "plan": ["--object", "cup", "--grasp", "flexion", "--samples", "1", "--workers", "1"],
    "dataset": ["cup", "--out", "{tmp}/d", "--grasp", "flexion", "--samples-per-object", "1", "--workers", "1"],
}

#: Settings options a command refuses on purpose, with the words of its one-line error.
REFUSED: dict[tuple[str, str], str] = {
    ("robust", "--torque-model"): "joint-torque model only",
}


def command_options(command: str) -> list[str]:
    """The long options (and positional destinations) of one command's parser."""
    parser = build_parser([command])
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    names = []
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        names.append(action.option_strings[-1] if action.option_strings else action.dest)
    return names


def _argv(command: str, tmp_path: Path, *extra: str) -> list[str]:
    base = [part.replace("{tmp}", str(tmp_path)) for part in BASES[command]]
    return [command, *base, *extra]


@pytest.fixture
def captured(monkeypatch):
    """Record the settings of the first analyzer built, then stop the command there."""
    seen: list[Settings] = []
    original = egws.GraspAnalyzer.__init__

    def capture(self, hand, mesh, settings=None, **kwargs):
        original(self, hand, mesh, settings, **kwargs)
        seen.append(self.settings)
        raise Reached

    monkeypatch.setattr(egws.GraspAnalyzer, "__init__", capture)
    return seen


SETTING_CASES = [
    (command, option)
    for command in BASES
    for option in command_options(command)
    if option in {option_of(name) for name in SETTINGS_OPTIONS}
]


@pytest.mark.parametrize(("command", "option"), SETTING_CASES)
def test_settings_options_reach_the_analyzer(command, option, captured, tmp_path, capsys) -> None:
    value, expected, *needs = SETTING_VALUES[option]
    field = next(name for name in SETTINGS_OPTIONS if option_of(name) == option)
    extra = [option, *([value] if value else []), *(needs[0] if needs else ())]
    if (command, option) in REFUSED:
        assert main(_argv(command, tmp_path, *extra), out=io.StringIO()) == 2
        assert REFUSED[command, option] in capsys.readouterr().err
        return
    with pytest.raises(Reached):
        main(_argv(command, tmp_path, *extra), out=io.StringIO())
    assert getattr(captured[0], field) == expected, f"{command} {option} {value} did not reach the analyzer"
    with pytest.raises(Reached):  # and the default run builds another analyzer: the option made the difference
        main(_argv(command, tmp_path), out=io.StringIO())
    assert getattr(captured[1], field) != expected


def test_every_settings_option_has_a_value() -> None:
    from egws.cli.options import option_of

    assert {option_of(name) for name in SETTINGS_OPTIONS} == set(SETTING_VALUES)


def test_options_of_hand_files_are_refused_for_a_shipped_hand(capsys) -> None:
    for option, value in (("--hand-root", "bh_base_link"), ("--package-dir", ".")):
        assert main(["evaluate", "--object", "box", "--grasp", "pinch", option, value], out=io.StringIO()) == 2
        assert "apply to a hand file, not to the shipped hand 'barrett'" in capsys.readouterr().err


# --- 2. every settings field changes the evaluation ------------------------------------------------------------


@pytest.fixture(scope="module")
def cup_grasp():
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path("cup"))
    return analyzer, analyzer.close("spherical", analyzer.palm_pose("spherical", approach=[0, 0, -1]))


def _evaluate(analyzer, grasp, **changes):
    other = egws.GraspAnalyzer(analyzer.hand, analyzer.object, analyzer.settings.replace(**changes))
    return other.evaluate(other.close(grasp.preshape, grasp.base_pose) if "patches" in changes else grasp)


def _differs(a: float, b: float) -> bool:
    return abs(a - b) > 1e-6 * max(abs(a), abs(b), 1e-12)


@pytest.mark.parametrize(
    ("changes", "what"),
    [
        ({"friction": 0.3}, "q"),
        ({"force_model": "paper"}, "q"),
        ({"torque_model": "motors"}, "q"),
        ({"torque_limit": 0.5}, "q"),
        ({"patches": False}, "q"),
        ({"force_model": "paper", "gws": "linf"}, "q"),
        ({"force_model": "paper", "cone_edges": 4}, "q"),
        ({"force_model": "paper", "method": "conic"}, "q"),
        # the coupled Q does not read the pyramids; epsilon and volume do (one contact per link: a linf hull of
        # 9^3 vertex sums; with six patch contacts it would be 9^6, too large, and a note says they are skipped)
        ({"patches": False, "gws": "linf"}, "epsilon"),
        ({"patches": False, "cone_edges": 4}, "epsilon"),
    ],
)
def test_each_setting_changes_the_evaluation(cup_grasp, changes, what) -> None:
    analyzer, grasp = cup_grasp
    base = {"patches": False} if changes.get("patches") is False and len(changes) > 1 else {}
    default = _evaluate(analyzer, grasp, **base) if base else analyzer.evaluate(grasp)
    if "torque_limit" in changes:
        other = egws.GraspAnalyzer(analyzer.hand, analyzer.object, analyzer.settings.replace(**changes))
        changed = other.evaluate(grasp)
    else:
        changed = _evaluate(analyzer, grasp, **changes)
    before, after = getattr(default.quality, what), getattr(changed.quality, what)
    assert np.isfinite(before) and np.isfinite(after) and _differs(before, after), (changes, before, after)


def test_palm_max_force_bounds_palm_contacts() -> None:
    """A palm contact's normal force is bounded by ``palm_max_force`` alone: its bound follows the setting.

    The box pinch from above, the palm moved 0.95 mm down from its clear pose: the fixed ``f3_knuckle`` (a link of
    no finger's joints, so the palm's) lands within the contact band.
    """
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), force_model="paper")
    grasp = analyzer.close("pinch", analyzer.palm_pose("pinch", approach=[0, 0, -1], offset=[0, 0, -0.00095]))
    default = analyzer.evaluate(grasp)
    assert {c.max_force for c in default.contacts if c.finger is None} == {10.0}  # the default bound
    low = egws.GraspAnalyzer(analyzer.hand, analyzer.object, palm_max_force=2.0, force_model="paper")
    assert {c.max_force for c in low.evaluate(grasp).contacts if c.finger is None} == {2.0}


def test_lp_bounds_are_the_method_that_runs(cup_grasp) -> None:
    """``bounds="lp"`` solves eq. (4) with the cvxpy reference: the same bounds as the closed form, by design."""
    from egws.evaluation import FORCE_BOUNDS

    analyzer, grasp = cup_grasp
    lp = egws.GraspAnalyzer(analyzer.hand, analyzer.object, force_model="paper", bounds="lp")
    assert type(lp._bound) is type(FORCE_BOUNDS["lp"]()) and lp._bound is not FORCE_BOUNDS["closed_form"]()
    closed = egws.GraspAnalyzer(analyzer.hand, analyzer.object, force_model="paper").evaluate(grasp)
    by_lp = lp.evaluate(grasp)
    np.testing.assert_allclose([c.max_force for c in by_lp.contacts], [c.max_force for c in closed.contacts], rtol=1e-5)


def test_gravity_setting_fills_the_allowable_mass_column() -> None:
    from egws.planning import evaluate_batch, sample_candidates

    candidates = sample_candidates(2, ("spherical",), seed=1)
    on = evaluate_batch("barrett", "cup", candidates, workers=1)
    off = evaluate_batch("barrett", "cup", candidates, workers=1, gravity=False)
    assert np.isfinite(on["allowable_mass"][on["force_closure"]]).all() and np.isnan(off["allowable_mass"]).all()


def test_settings_round_trip_and_refuse_unknown_keys() -> None:
    settings = Settings(force_model="paper", friction=0.3, tip_frames=("a", "b"))
    assert Settings.from_dict(settings.to_dict()) == settings and hash(Settings.from_dict(settings.to_dict()))
    with pytest.raises(egws.InvalidInput, match="unknown settings frictoin"):
        Settings.from_dict({"frictoin": 0.3})
    with pytest.raises(egws.InvalidInput, match="needs method='conic'"):
        Settings(method="hull")
    with pytest.raises(egws.InvalidInput, match="needs force_model='coupled'"):
        Settings(force_model="paper", torque_model="motors")
    assert Settings(force_model="paper").method == "hull" and Settings().replace(force_model="paper").method == "hull"


# --- 3. every other option of every command is covered ---------------------------------------------------------

#: The JSON run of each command that the options below are compared against.
JSON_BASES: dict[str, list[str]] = {
    "evaluate": ["evaluate", "--object", "cup", "--grasp", "spherical", "--json"],
    "plan": ["plan", "--object", "box", "--grasp", "spherical", "--samples", "3", "--workers", "1", "--json"],
    "refine": ["refine", "--object", "box", "--grasp", "pinch", "--roll", "90", "--steps", "1", "--json"],
    "robust": ["robust", "--object", "box", "--grasp", "pinch", "--roll", "90", "--samples", "2", "--json"],
    "dataset": ["dataset", "box", "--out", "{tmp}", "--grasp", "pinch", "--samples-per-object", "2", "--json"],
    "demo": ["demo", "--json"],
    "quality": ["quality", "--mesh", "{box}", "--contacts", "{demo}", "--json"],
}

#: (command, option, value, JSON key that must change). The base of the option is replaced where it has one.
DIFFERS: list[tuple[str, str, str, str]] = [
    ("evaluate", "--object", "box", "q"),
    ("evaluate", "--grasp", "cylindrical", "q"),
    ("evaluate", "--approach", "-1,0,0", "hand_pose"),
    ("evaluate", "--roll", "30", "hand_pose"),
    ("evaluate", "--offset", "0.002,0,0", "hand_pose"),
    ("evaluate", "--pose", "{pose}", "hand_pose"),
    ("evaluate", "--mass", "0.2", "mass"),
    ("evaluate", "--gravity", "1,0,0", "gravity_direction"),
    ("plan", "--object", "cup", "top"),
    ("plan", "--grasp", "cylindrical", "top"),
    ("plan", "--seed", "7", "top"),
    ("plan", "--standoff", "0.004,0.006", "top"),
    ("plan", "--max-offset", "0.01", "top"),
    ("plan", "--samples", "4", "candidates"),
    ("plan", "--top", "1", "top"),
    ("refine", "--object", "cup", "start_q"),
    ("refine", "--grasp", "spherical", "start_q"),
    ("refine", "--approach", "-1,0,0", "start_q"),
    ("refine", "--roll", "80", "start_q"),
    ("refine", "--offset", "0.001,0,0", "start_q"),
    ("refine", "--pose", "{pose}", "start_q"),
    ("refine", "--steps", "2", "q_per_step"),
    ("refine", "--step-mm", "5", "q_per_step"),
    ("refine", "--step-deg", "6", "q_per_step"),
    ("robust", "--object", "cup", "nominal_q"),
    ("robust", "--grasp", "spherical", "nominal_q"),
    ("robust", "--approach", "-1,0,0", "nominal_q"),
    ("robust", "--roll", "80", "nominal_q"),
    ("robust", "--offset", "0.001,0,0", "nominal_q"),
    ("robust", "--pose", "{pose}", "nominal_q"),
    ("robust", "--pose-noise", "5,5", "sample_q"),
    ("robust", "--friction-range", "0.2,0.3", "sample_q"),
    ("robust", "--samples", "3", "sample_q"),
    ("robust", "--seed", "4", "sample_q"),
    ("dataset", "objects", "cup", "file_names"),
    ("dataset", "--out", "{tmp}/other", "path"),
    ("dataset", "--grasp", "spherical", "file_names"),
    ("dataset", "--samples-per-object", "3", "written"),
    ("dataset", "--chunk-size", "1", "file_names"),
    ("dataset", "--seed", "3", "file_names"),
    ("dataset", "--standoff", "0.004,0.006", "file_names"),
    ("dataset", "--max-offset", "0.01", "file_names"),
    *[
        (command, option, value, key)
        for command in ("demo", "quality")
        for option, value, key in [
            ("--gws", "linf", "q"),
            ("--cone-edges", "4", "q"),
            ("--method", "conic", "q"),  # exact cones hold a little more than the pyramids
            ("--torque-length", "0.05", "torque_length"),
            ("--facets", "", "facet_forces"),
        ]
    ],
]

#: Options whose effect a test elsewhere checks: option -> "tests/file.py::test_name" (the test must exist and
#: compare what the option changes; each was read for that).
ELSEWHERE: dict[tuple[str, str], str] = {
    ("quality", "--mesh"): "tests/test_cli.py::test_quality_json_with_facets",
    ("quality", "--contacts"): "tests/test_cli.py::test_quality_json_with_facets",
    ("quality", "--surface-tolerance"): "tests/test_cli.py::test_quality_surface_options_as_a_user_types_them",
    ("quality", "--flip-normals"): "tests/test_cli.py::test_quality_surface_options_as_a_user_types_them",
    # demo is quality on shipped files: the same evaluate_file reads these options
    ("demo", "--surface-tolerance"): "tests/test_cli.py::test_quality_surface_options_as_a_user_types_them",
    ("demo", "--flip-normals"): "tests/test_cli.py::test_quality_surface_options_as_a_user_types_them",
    ("demo", "--plot"): "tests/test_cli.py::test_demo_plot_writes_a_png",
    ("quality", "--plot"): "tests/test_cli.py::test_demo_plot_writes_a_png",
    ("evaluate", "--plot"): "tests/test_analyzer.py::test_cli_pictures",
    ("evaluate", "--json"): "tests/test_analyzer.py::test_cli_evaluate_json",
    ("render", "--out"): "tests/test_analyzer.py::test_cli_pictures",
    ("reproduce", "--json"): "tests/test_analyzer.py::test_cli_reproduce_json",
    ("reproduce", "--out"): "tests/test_analyzer.py::test_cli_reproduce_out",
    ("plan", "--out"): "tests/test_planning.py::test_cli_plan_json",
    ("plan", "--verify"): "tests/test_planning.py::test_cli_plan_verify_simulates_the_best_grasp",
    ("simulate", "--test"): "tests/test_hold.py::test_cli_hold_json_has_six_entries",
    ("simulate", "--preset"): "tests/test_hold.py::test_cli_hold_options_reach_the_settings",
    ("simulate", "--mass"): "tests/test_hold.py::test_cli_hold_options_reach_the_settings",
    ("simulate", "--accel"): "tests/test_hold.py::test_cli_hold_options_reach_the_settings",
    ("simulate", "--translation"): "tests/test_hold.py::test_cli_hold_options_reach_the_settings",
    ("simulate", "--angle"): "tests/test_hold.py::test_cli_hold_options_reach_the_settings",
    ("plan", "--sampler"): "tests/test_hold.py::test_cli_plan_sampler_refine_and_export",
    ("plan", "--mass"): "tests/test_hold.py::test_plan_hold_column_is_the_capacity_against_m_a",
    ("plan", "--accel"): "tests/test_hold.py::test_plan_hold_column_is_the_capacity_against_m_a",
    ("plan", "--refine"): "tests/test_hold.py::test_cli_plan_sampler_refine_and_export",
    ("plan", "--refine-steps"): "tests/test_hold.py::test_cli_plan_sampler_refine_and_export",
    ("plan", "--export"): "tests/test_hold.py::test_cli_plan_sampler_refine_and_export",
    ("plan", "--view"): "tests/test_planning.py::test_cli_plan_view_serves_the_top_grasps_and_stops",
    ("plan", "--port"): "tests/test_planning.py::test_cli_plan_view_serves_the_top_grasps_and_stops",
    ("plan", "--host"): "tests/test_planning.py::test_cli_plan_view_serves_the_top_grasps_and_stops",
    ("plan", "--workers"): "tests/test_planning.py::test_one_and_two_workers_give_the_same_rows",
    ("plan", "--engine"): "tests/test_planning.py::test_ray_and_local_engines_write_the_same_rows",
    ("plan", "--address"): "tests/test_planning.py::test_ray_address_that_does_not_answer_is_one_error",
    ("plan", "--timeout"): "tests/test_planning.py::test_ray_address_that_does_not_answer_is_one_error",
    ("dataset", "--workers"): "tests/test_planning.py::test_one_and_two_workers_give_the_same_rows",
    ("dataset", "--engine"): "tests/test_planning.py::test_cli_bad_input_is_one_line_and_status_2",
    ("dataset", "--address"): "tests/test_planning.py::test_cli_bad_input_is_one_line_and_status_2",
    ("dataset", "--timeout"): "tests/test_planning.py::test_cli_bad_input_is_one_line_and_status_2",
    ("robust", "--workers"): "tests/test_explain.py::test_robust_quality_is_deterministic_over_workers",
    ("dataset", "--redo-corrupt"): "tests/test_errors.py::test_dataset_names_a_corrupt_part_and_redoes_it_on_request",
}

#: Options that only shape the output, not the numbers (a JSON object instead of a table, a progress bar).
OUTPUT_ONLY = {"--json", "--no-progress"}

#: What each option of ``egws simulate`` and ``egws view`` changes in the call that does the work (the physics,
#: the server), compared with the same command without it: (value, quantity, expected change or value).
PASSED_ON: dict[tuple[str, str], tuple[str, str, object]] = {
    ("simulate", "--object"): ("box", "object", "box"),
    ("simulate", "--grasp"): ("spherical", "preshape", "spherical"),
    ("simulate", "--approach"): ("-1,0,0", "approach", (-1.0, 0.0, 0.0)),
    ("simulate", "--roll"): ("30", "roll", 30.0),
    ("simulate", "--offset"): ("0.002,0,0", "dx", 0.002),
    ("simulate", "--pose"): ("{pose}", "dx", 0.001),
    ("simulate", "--loads"): ("faces", "loads", "faces"),
    ("simulate", "--gravity"): ("1,0,0", "gravity", (1.0, 0.0, 0.0)),
    ("simulate", "--feed-forward"): ("", "feed_forward", True),
    ("simulate", "--contacts"): ("geometry", "contacts", "geometry"),
    ("simulate", "--feed-forward-friction"): ("full", "feed_forward_friction", "full"),
    ("view", "--object"): ("box", "object", "box"),
    ("view", "--grasp"): ("spherical", "preshape", "spherical"),
    ("view", "--approach"): ("-1,0,0", "approach", (-1.0, 0.0, 0.0)),
    ("view", "--roll"): ("30", "roll", 30.0),
    ("view", "--offset"): ("0.002,0,0", "dx", 0.002),
    ("view", "--pose"): ("{pose}", "dx", 0.001),
    ("view", "--port"): ("8123", "port", 8123),
    ("view", "--host"): ("localhost", "host", "localhost"),
}
PASSED_ON.update(
    {("render", option): change for (command, option), change in list(PASSED_ON.items()) if command == "view"}
)
for _option in ("--port", "--host"):
    del PASSED_ON["render", _option]

#: Files written after the work, checked by a real run in this module.
WRITTEN = {("simulate", "--plot"): "test_simulate_plot_and_view_screenshot_are_written",
           ("view", "--screenshot"): "test_simulate_plot_and_view_screenshot_are_written"}  # fmt: skip


def _test_exists(reference: str) -> bool:
    path, name = reference.split("::")
    module = importlib.import_module(Path(path).with_suffix("").as_posix().replace("/", "."))
    return callable(getattr(module, name, None))


ALL_COMMANDS = (
    "quality", "demo", "evaluate", "render", "reproduce", "simulate", "view", "plan", "dataset", "refine", "robust"
)  # fmt: skip


def _covered(command: str, option: str) -> bool:
    settings = option in {option_of(name) for name in SETTINGS_OPTIONS} and command in BASES
    differs = any((c, o) == (command, option) for c, o, _, _ in DIFFERS)
    return settings or differs or any((command, option) in table for table in (ELSEWHERE, PASSED_ON, WRITTEN))


def test_every_option_is_covered() -> None:
    missing = [
        f"{command} {option}"
        for command in ALL_COMMANDS
        for option in command_options(command)
        if option not in OUTPUT_ONLY and not _covered(command, option)
    ]
    assert not missing, f"options with no test of their effect: {missing}"


@pytest.mark.parametrize("reference", sorted(set(ELSEWHERE.values())))
def test_named_tests_exist(reference) -> None:
    assert _test_exists(reference), f"{reference} is named as the test of an option but does not exist"


def _shifted_pose_json(tmp_path: Path, obj: str, preshape: str, roll_deg: float = 0.0) -> str:
    """A palm pose file: the pose from above of ``preshape`` on ``obj`` (rolled), moved 1 mm along x."""
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path(obj))
    pose = np.array(analyzer.palm_pose(preshape, approach=[0, 0, -1], roll=np.radians(roll_deg)))
    pose[0, 3] += 0.001
    path = tmp_path / f"pose_{obj}_{preshape}.json"
    path.write_text(json.dumps(pose.tolist()))
    return str(path)


def _run_json(argv: list[str]) -> dict:
    out = io.StringIO()
    assert main(argv, out=out) == 0, argv
    data = json.loads(out.getvalue())
    if "files" in data and argv[0] == "dataset":  # the parts' names (object tag, first candidate id), not folders
        data["file_names"] = sorted(Path(f).name for f in data["files"])
    return data


_BASE_RUNS: dict[tuple[str, ...], dict] = {}


def _base_json(argv: list[str]) -> dict:
    """The base run of a command, run once per session (its output does not depend on the case)."""
    key = tuple(argv)
    if key not in _BASE_RUNS:
        _BASE_RUNS[key] = _run_json(argv)
    return _BASE_RUNS[key]


def _with_option(base: list[str], option: str, value: str) -> list[str]:
    """``base`` with ``option value`` (replacing the option's value where ``base`` has it; a positional first)."""
    argv = list(base)
    if not option.startswith("--"):
        return [argv[0], value, *argv[2:]]
    if option in argv:
        argv[argv.index(option) + 1] = value
        return argv
    return [*argv, option, value]


@pytest.fixture(scope="module")
def base_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bases")


@pytest.mark.parametrize(("command", "option", "value", "key"), DIFFERS)
def test_options_change_the_json(command, option, value, key, tmp_path, base_dir) -> None:
    from egws.io import DEMO_CONTACTS

    names = {"{box}": str(object_path("box")), "{demo}": str(DEMO_CONTACTS)}
    base = [names.get(part, part.replace("{tmp}", str(base_dir / command))) for part in JSON_BASES[command]]
    value = names.get(value, value)
    if value == "{pose}":  # the base's own pose moved 1 mm, given instead of its approach and roll
        obj, preshape = base[base.index("--object") + 1], base[base.index("--grasp") + 1]
        roll = float(base[base.index("--roll") + 1]) if "--roll" in base else 0.0
        value = _shifted_pose_json(tmp_path, obj, preshape, roll)
    before = _base_json(base)
    if "--roll" in base and option == "--pose":
        base = base[: base.index("--roll")] + base[base.index("--roll") + 2 :]
    if "--out" in base and option != "--out":  # a dataset of other settings goes to its own directory
        base[base.index("--out") + 1] = str(tmp_path / "after")
    value = value.replace("{tmp}", str(tmp_path))
    after = _run_json(_with_option(base, option, value) if value else [*base, option])
    assert before.get(key) != after.get(key), f"{command} {option} {value} changed nothing in {key!r}"


@pytest.fixture
def stopped_work(monkeypatch):
    """Capture what ``egws simulate`` and ``egws view`` hand to the work (the physics, the server), then stop."""
    seen: list[dict[str, object]] = []

    def grasp_of(grasp, analyzer) -> dict[str, object]:
        axes = grasp.base_pose[:3, :3]
        return {
            "object": Path(str(analyzer.object.source)).stem,
            "preshape": grasp.preshape,
            "approach": tuple(float(round(x, 9)) + 0.0 for x in axes[:, 2]),
            "angle": float(np.degrees(np.arctan2(axes[1, 0], axes[0, 0]))),
            "x": float(grasp.base_pose[0, 3]),
        }

    def simulate(analyzer, grasp, *, loads, gravity, feed_forward, settings, **_):
        found = grasp_of(grasp, analyzer)
        found.update(loads=loads, feed_forward=feed_forward, contacts=settings.contacts)
        found.update(feed_forward_friction=settings.feed_forward_friction)
        found.update(gravity=None if gravity is None else tuple(float(g) for g in gravity))
        seen.append(found)
        raise Reached

    def show(evaluations, analyzer, *, port, host, **_):
        seen.append({**grasp_of(evaluations[0].grasp, analyzer), "port": port, "host": host})
        raise Reached

    original_grasp = egws.GraspAnalyzer.grasp

    def grasp(self, preshape, pose=None, *, all_facets=False, **placement):
        """The grasp of ``egws render`` and ``view`` without the picture's every-facet solve (the pose is all
        that is compared)."""
        return original_grasp(self, preshape, pose, all_facets=False, **placement)

    def render(grasp_run, *_):
        seen.append(grasp_of(grasp_run.evaluation.grasp, grasp_run.analyzer))
        raise Reached

    monkeypatch.setattr(egws.GraspAnalyzer, "grasp", grasp)
    monkeypatch.setattr(importlib.import_module("egws.cli.evaluate"), "_render", render)
    monkeypatch.setattr(importlib.import_module("egws.simulate"), "simulate", simulate)
    monkeypatch.setattr(importlib.import_module("egws.viewer"), "show", show)
    return seen


@pytest.mark.parametrize(("command", "option"), sorted(PASSED_ON))
def test_simulate_and_view_options_reach_the_work(command, option, stopped_work, tmp_path) -> None:
    value, what, expected = PASSED_ON[command, option]
    own = {"simulate": ["--no-progress"], "render": ["--out", str(tmp_path / "r.png")]}.get(command, [])
    base = [command, "--object", "cup", "--grasp", "flexion", *own]
    if option == "--feed-forward-friction":  # refused without the check it changes (test below)
        base.append("--feed-forward")
    if value == "{pose}":
        value = _shifted_pose_json(tmp_path, "cup", "flexion")
    argv = _with_option(base, option, value) if value else [*base, option]
    for line in (base, argv):
        with pytest.raises(Reached):
            main(line, out=io.StringIO())
    default, found = stopped_work
    if what == "dx":
        assert found["x"] - default["x"] == pytest.approx(expected, abs=1e-9)
    elif what == "roll":  # about the approach: the palm's x axis turns by the roll, either sense of the angle
        turn = (found["angle"] - default["angle"]) % 360.0
        assert min(turn, 360.0 - turn) == pytest.approx(expected)
    else:
        assert found[what] == expected and default[what] != expected, (command, option, found[what], default[what])


def test_feed_forward_friction_without_the_check_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    """``--feed-forward-friction`` changes only the ``--feed-forward`` check: alone it is one line and exit 2."""
    argv = ["simulate", "--object", "cup", "--grasp", "flexion", "--feed-forward-friction", "full"]
    assert main(argv, out=io.StringIO()) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "add --feed-forward" in err


@pytest.mark.slow
def test_simulate_plot_and_view_screenshot_are_written(tmp_path) -> None:
    """The files of ``egws simulate --plot`` and ``egws view --screenshot`` are written (real runs)."""
    from egws.viewer.browser import find_chromium

    if find_chromium() is None:
        pytest.skip("headless Chromium is not installed (apt-get install chromium); the page cannot be rendered")
    plot, shot = tmp_path / "sim.png", tmp_path / "view.png"
    simulate = ["simulate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--loads", "none", "--no-progress"]
    assert main([*simulate, "--gravity", "0,0,-1", "--plot", str(plot)], out=io.StringIO()) == 0
    view = ["view", "--object", "box", "--grasp", "pinch", "--roll", "90", "--port", "0", "--screenshot", str(shot)]
    assert main(view, out=io.StringIO()) == 0
    assert plot.read_bytes()[:8] == shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_json_echoes_the_settings_its_workers_used(tmp_path) -> None:
    out = io.StringIO()
    argv = ["plan", "--object", "box", "--grasp", "spherical", "--samples", "2", "--workers", "1", "--json"]
    assert main([*argv, "--torque-model", "motors", "--friction", "0.4"], out=out) == 0
    settings = json.loads(out.getvalue())["settings"]
    assert settings["torque_model"] == "motors" and settings["friction"] == 0.4 and settings["method"] == "conic"
