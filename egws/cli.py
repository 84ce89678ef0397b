"""The ``egws`` command line: ``quality``, ``demo``, ``evaluate``, ``render`` and ``reproduce``."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TextIO

import numpy as np

from .backends import METHODS
from .contacts import Contact
from .exceptions import EgwsError, InvalidContact, InvalidInput
from .gws import AGGREGATIONS
from .quality import QualityResult, grasp_quality

if TYPE_CHECKING:
    from .analyzer import GraspAnalyzer, GraspQuality
    from .gravity import GravityResult
    from .hand import Hand
    from .reproduce import CaseResult

DEMO_CONTACTS = Path(__file__).parent / "data" / "demo" / "box_pinch_contacts.json"


class CliError(Exception):
    """A problem with the command line's input, printed as one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"egws: error: {message} (see 'egws --help')\n")


def read_contacts(path: str | Path) -> list[Contact]:
    """Read a contacts file ``{"contacts": [{"position", "normal", "friction", "max_force"}, ...]}``.

    Raises
    ------
    CliError
        The file is missing or is not JSON.
    InvalidContact
        The JSON does not describe valid contacts.
    """
    file = Path(path)
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError as exn:
        raise CliError(f"contacts file not found: {file}") from exn
    except (OSError, UnicodeDecodeError) as exn:
        raise CliError(f"cannot read contacts file {file}: {exn}") from exn
    except json.JSONDecodeError as exn:
        raise CliError(f"contacts file {file} is not valid JSON: {exn.msg} at line {exn.lineno}") from exn
    if not isinstance(data, dict) or "contacts" not in data:
        what = f"an object with keys {sorted(data)}" if isinstance(data, dict) else type(data).__name__
        raise InvalidContact(f'{file}: expected an object {{"contacts": [...]}}, got {what}')
    if not isinstance(data["contacts"], list):
        raise InvalidContact(
            f'{file}: expected an object {{"contacts": [...]}} whose "contacts" is a list, '
            f"got {type(data['contacts']).__name__}"
        )
    contacts = []
    for k, item in enumerate(data["contacts"]):
        try:
            contacts.append(Contact.from_dict(item))
        except InvalidContact as exn:
            raise InvalidContact(f"{file}: contact {k}: {exn}") from exn
    return contacts


def _vector(values: Any, digits: int = 4) -> str:
    if values is None:
        return "-"
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def format_table(result: QualityResult, title: str = "") -> str:
    """A short human-readable summary of a quality result."""
    lines = [title] if title else []
    status = "force closure" if result.force_closure else f"Q = 0: {result.reason}"
    lines.append(f"  Q               {result.q:.6g} N   ({status})")
    evaluated = int(np.count_nonzero(~np.isnan(result.facet_forces)))
    if result.weakest_facet is not None and len(result.weakest_facets) == evaluated > 1:
        lines.append(
            f"  weakest facet   none: all {evaluated} facets tie at {result.facet_forces[result.weakest_facet]:.4g} N"
        )
    elif result.weakest_facet is not None:
        ties = len(result.weakest_facets)
        tied = f" (tied with {ties - 1} more)" if ties > 1 else ""
        lines.append(f"  weakest facet   {result.weakest_facet}{tied} at {_vector(result.weakest_point)} m")
        direction = result.direction if result.direction is not None else np.zeros(6)
        names = ("X", "Y", "Z", "Rx", "Ry", "Rz")
        lines.append("  direction       " + "  ".join(f"{n} {v:+.4f}" for n, v in zip(names, direction, strict=True)))
    lines.append(
        f"  epsilon         {result.epsilon:.6g} N   volume {result.volume:.6g}   "
        f"torque length {result.torque_length:.4g} m"
    )
    skipped = f", {len(result.skipped_facets)} zero-area skipped" if result.skipped_facets else ""
    lines.append(
        f"  {result.facet_count} facets{skipped}; method {result.method}, gws {result.gws}, "
        f"{result.cone_edges} cone edges; {1e3 * result.timings.get('total', float('nan')):.2f} ms"
    )
    return "\n".join(lines)


def _add_quality_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gws", choices=AGGREGATIONS, default="l1", help="aggregation of the contacts (default l1)")
    parser.add_argument("--cone-edges", type=int, default=8, metavar="M", help="friction pyramid edges (default 8)")
    parser.add_argument("--method", choices=METHODS, default="hull", help="ray-shooting backend (default hull)")
    parser.add_argument(
        "--torque-length",
        type=float,
        default=None,
        metavar="L",
        help="torque-scaling length [m] for epsilon and volume (default: Dex-Net's, from the mesh)",
    )
    parser.add_argument("--facets", action="store_true", help="also print every facet's force (JSON: facet_forces)")
    parser.add_argument("--plot", default=None, metavar="PNG", help="also draw the object coloured by facet forces")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _run_quality(args: argparse.Namespace, out: TextIO, mesh: str | Path, contacts_path: str | Path) -> int:
    contacts = read_contacts(contacts_path)
    result = grasp_quality(
        mesh,
        contacts,
        gws=args.gws,
        cone_edges=args.cone_edges,
        method=args.method,
        torque_length=args.torque_length,
    )
    if args.plot is not None:
        from .plotting import render_quality

        picture = render_quality(
            mesh, result, contacts, args.plot, title=f"{Path(mesh).name}: {len(contacts)} contacts"
        )
        if not args.json:
            out.write(f"wrote {picture}\n")
    if args.json:
        json.dump(result.to_dict(facets=args.facets), out)
        out.write("\n")
        return 0
    out.write(format_table(result, f"{mesh} with {len(contacts)} contacts ({contacts_path})") + "\n")
    if args.facets:
        out.write("  facet  force [N]\n")
        for k, value in enumerate(result.facet_forces):
            out.write(f"  {k:5d}  {value:.6g}\n")
    return 0


def cmd_quality(args: argparse.Namespace, out: TextIO) -> int:
    """``egws quality``: Q of the grasp described by a mesh file and a contacts file."""
    return _run_quality(args, out, args.mesh, args.contacts)


def cmd_demo(args: argparse.Namespace, out: TextIO) -> int:
    """``egws demo``: Q of a shipped three-finger pinch on the paper's 1200-facet box."""
    from .objects import object_path

    return _run_quality(args, out, object_path("box"), DEMO_CONTACTS)


def _numbers(text: str, count: int, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError as exn:
        raise CliError(f"{what} must be {count} comma-separated numbers, got {text!r}") from exn
    if len(values) != count or not all(np.isfinite(values)):
        raise CliError(f"{what} must be {count} finite comma-separated numbers, got {text!r}")
    return values


def _read_pose(text: str) -> np.ndarray:
    """A 4x4 pose from 16 comma-separated numbers (row-major) or a JSON file holding a 4x4 list."""
    path = Path(text)
    if path.suffix == ".json" or path.is_file():
        try:
            matrix = np.asarray(json.loads(path.read_text()), dtype=float)
        except FileNotFoundError as exn:
            raise CliError(f"pose file not found: {path}") from exn
        except (OSError, ValueError, TypeError) as exn:
            raise CliError(f"pose file {path} must hold a 4x4 JSON list of numbers: {exn}") from exn
        if matrix.shape != (4, 4):
            raise CliError(f"pose file {path} must hold a 4x4 matrix, got shape {matrix.shape}")
        return matrix
    return np.array(_numbers(text, 16, "--pose")).reshape(4, 4)


def _load_hand(name: str, torque_limit: float | None):
    from .hand import Hand, allegro_right_hand, barrett_hand

    if torque_limit is not None and (not np.isfinite(torque_limit) or torque_limit <= 0):
        raise CliError(f"--torque-limit must be finite and > 0 [N*m], got {torque_limit}")
    if name == "barrett":
        return barrett_hand(torque_limits=torque_limit)
    if name == "allegro":
        return allegro_right_hand(torque_limits=torque_limit)
    if not Path(name).is_file():
        raise CliError(f"--hand must be barrett, allegro or a URDF file, got {name!r}")
    return Hand.from_urdf(name, torque_limit)


def _object_path(name: str) -> Path:
    from .objects import PAPER_OBJECTS, object_path

    if name in PAPER_OBJECTS:
        return object_path(name)
    path = Path(name)
    if not path.is_file():
        raise CliError(f"--object must be one of {', '.join(PAPER_OBJECTS)} or a mesh file, got {name!r}")
    return path


def evaluation_dict(evaluation: GraspQuality, object_path: Path, hand_joints: dict[str, float]) -> dict[str, Any]:
    """The JSON object of ``egws evaluate --json``: the quality, the grasp and its contacts, object frame."""
    out = evaluation.quality.to_dict()
    out["reason"] = evaluation.reason
    out.update(
        object_path=str(object_path),
        joint_positions=hand_joints,
        hand_pose=np.asarray(evaluation.grasp.pose).tolist(),
        contacts=[
            {"link": c.link, "position": c.position.tolist(), "normal": c.normal.tolist(), "max_force": c.max_force}
            for c in evaluation.contacts
        ],
        left_out=list(evaluation.left_out),
        time_s=evaluation.timings["total"] + evaluation.timings.get("closing", 0.0),
        timings=dict(evaluation.timings),
    )
    return out


@dataclass(frozen=True)
class _GraspRun:
    hand: Hand
    analyzer: GraspAnalyzer
    object_path: Path
    evaluation: GraspQuality
    gravity: GravityResult | None


def _run_grasp(args: argparse.Namespace) -> _GraspRun:
    """Close the hand of the command line on its object and evaluate the grasp (and gravity when asked)."""
    import time

    from .analyzer import GraspAnalyzer

    hand = _load_hand(args.hand, args.torque_limit)
    path = _object_path(args.object)
    analyzer = GraspAnalyzer(
        hand,
        path,
        friction=args.friction,
        gws=args.gws,
        cone_edges=args.cone_edges,
        method=args.method,
        force_model=args.force_model,
    )
    if args.pose is not None:
        pose = _read_pose(args.pose)
    else:
        approach = _numbers(args.approach, 3, "--approach")
        pose = np.array(analyzer.scene.approach_pose(args.grasp, approach, np.radians(args.roll)))
    if args.offset is not None:
        pose[:3, 3] += _numbers(args.offset, 3, "--offset")
    start = time.perf_counter()
    grasp = analyzer.close(args.grasp, pose)
    closing = time.perf_counter() - start
    evaluation = analyzer.evaluate(grasp)
    evaluation.timings["closing"] = closing
    gravity = None
    if args.mass is not None or args.gravity is not None:
        direction = None if args.gravity is None else np.array(_numbers(args.gravity, 3, "--gravity"))
        gravity = analyzer.gravity(evaluation, args.mass, direction)
    return _GraspRun(hand, analyzer, path, evaluation, gravity)


def _render(run: _GraspRun, target: str, title: str) -> Path:
    from .plotting import render_grasp

    return render_grasp(
        run.hand, run.analyzer.object, run.evaluation, target, friction=run.analyzer.friction, title=title
    )


def cmd_render(args: argparse.Namespace, out: TextIO) -> int:
    """``egws render``: close a hand on an object and draw the grasp coloured by the facets' forces."""
    run = _run_grasp(args)
    path = _render(run, args.out, f"{run.hand.name} {args.grasp} grasp of {run.object_path.name}")
    out.write(f"wrote {path} (Q = {run.evaluation.q:.4g} N)\n")
    return 0


def cmd_evaluate(args: argparse.Namespace, out: TextIO) -> int:
    """``egws evaluate``: close a hand on an object and print the quality of the grasp."""
    run = _run_grasp(args)
    hand, path, evaluation, gravity = run.hand, run.object_path, run.evaluation, run.gravity
    grasp = evaluation.grasp
    if args.plot is not None:
        picture = _render(run, args.plot, f"{hand.name} {args.grasp} grasp of {path.name}")
        if not args.json:
            out.write(f"wrote {picture}\n")
    if args.json:
        data = evaluation_dict(evaluation, path, dict(grasp.joint_positions))
        if gravity is not None:
            data.update(gravity.to_dict())
        json.dump(data, out)
        out.write("\n")
        return 0
    out.write(format_table(evaluation.quality, f"{hand.name} {args.grasp} grasp of {path}") + "\n")
    if evaluation.reason and not evaluation.force_closure:
        out.write(f"  reason          {evaluation.reason}\n")
    out.write("  contacts        link                      position [m]                 max_force [N]\n")
    for c in evaluation.contacts:
        out.write(f"                  {c.link:24s}  {_vector(c.position)}  {c.max_force:8.3f}\n")
    for note in evaluation.left_out:
        out.write(f"  left out        {note}\n")
    if gravity is not None:
        out.write(format_gravity(gravity) + "\n")
    stages = ", ".join(f"{k} {1e3 * v:.1f}" for k, v in evaluation.timings.items() if k != "total")
    out.write(f"  stages [ms]     {stages}\n")
    return 0


def format_gravity(gravity: GravityResult) -> str:
    """Lines of the table for a gravity check."""
    lines = [f"  gravity         direction {_vector(gravity.gravity_direction, 3)} (object frame)"]
    lines.append(f"  allowable mass  {gravity.allowable_mass:.4g} kg along it")
    if gravity.mass is not None:
        verdict = "holds" if (gravity.safety_factor or 0.0) >= 1.0 else "DROPS IT"
        lines.append(f"  safety factor   {gravity.safety_factor:.4g} for {gravity.mass:g} kg ({verdict})")
    worst = "-" if gravity.worst_gravity_direction is None else _vector(gravity.worst_gravity_direction, 3)
    lines.append(f"  worst case      {gravity.worst_allowable_mass:.4g} kg, gravity along {worst}")
    return "\n".join(lines)


def _progress(enabled: bool, total: int):
    from tqdm import tqdm

    return tqdm(total=total, disable=not enabled, file=sys.stderr, unit="grasp", leave=False)


def reproduce_table(results: Sequence[CaseResult]) -> str:
    """The paper's Tables 1 and 2 with our values (first line of a row) and the paper's (second line)."""
    header = (
        f"{'table':5s} {'object':9s} {'grasp':9s} {'contacts':8s} {'':5s} {'Q [N]':>10s} {'meshes':>6s} "
        f"{'time [s]':>9s}   {'X':>7s} {'Y':>7s} {'Z':>7s} {'Rx':>7s} {'Ry':>7s} {'Rz':>7s}"
    )
    lines = [header, "-" * len(header)]
    for r in results:
        row = r.to_dict()
        direction = row["direction"] or [float("nan")] * 6
        head = f"{row['table']:<5d} {row['object']:9s} {row['grasp']:9s} {row['contacts']:8s}"
        lines.append(
            f"{head} {'ours':5s} {row['q']:10.4g} {row['facet_count']:6d} {row['time_s']:9.4f}   "
            + " ".join(f"{v:7.3f}" for v in direction)
        )
        paper = row["paper"]
        lines.append(
            f"{'':5s} {'':9s} {'':9s} {'':8s} {'paper':5s} {paper['q']:10.4g} {paper['facet_count']:6d} "
            f"{paper['time_s']:9.4f}   " + " ".join(f"{v:7.3f}" for v in paper["direction"])
        )
    return "\n".join(lines)


def cmd_reproduce(args: argparse.Namespace, out: TextIO) -> int:
    """``egws reproduce``: the paper's Tables 1 and 2 on our Barrett hand and objects."""
    from .reproduce import CASES, run_cases

    interactive = sys.stderr.isatty() and not args.json
    results = []
    with _progress(interactive, len(CASES)) as bar:
        for result in run_cases(progress=lambda case: bar.set_description(case.label)):
            results.append(result)
            bar.update()
    if args.out is not None:
        write_pictures(results, Path(args.out), out if not args.json else None)
    if args.json:
        json.dump({"rows": [r.to_dict() for r in results]}, out)
        out.write("\n")
        return 0
    out.write("Barrett BH8, +-1 N*m on every joint, friction 0.5; Q by ray shooting (hull, l1, 8 cone edges)\n")
    out.write(reproduce_table(results) + "\n")
    return 0


def write_pictures(results: Sequence[CaseResult], directory: Path, log: TextIO | None) -> list[Path]:
    """One picture per reproduced case (the paper's Figures 5 and 6) and a bar chart of Q, ours vs the paper's."""
    from .hand import barrett_hand
    from .objects import object_path
    from .plotting import plot_q_comparison, render_grasp
    from .reproduce import FRICTION, TORQUE_LIMIT

    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exn:
        raise CliError(f"cannot create the output directory {directory}: {exn}") from exn
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    written = []
    for r in results:
        c = r.case
        name = f"table{c.table}_{c.object}_{c.grasp}_{c.contacts}.png"
        written.append(
            render_grasp(hand, object_path(c.object), r.evaluation, directory / name, friction=FRICTION, title=c.label)
        )
    rows = [{"label": r.case.label, "q": r.evaluation.q, "paper_q": r.case.paper.q} for r in results]
    written.append(plot_q_comparison(rows, directory / "q_ours_vs_paper.png"))
    if log is not None:
        for path in written:
            log.write(f"wrote {path}\n")
    return written


def _add_grasp_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", required=True, help="box, cylinder, cup, arbitrary or a mesh file [m]")
    parser.add_argument("--grasp", required=True, help="preshape: pinch, spherical, cylindrical or flexion")
    parser.add_argument("--hand", default="barrett", help="barrett (default), allegro or a URDF file")
    parser.add_argument(
        "--approach",
        default="0,0,-1",
        metavar="X,Y,Z",
        help="approach direction of the palm in the object frame (default 0,0,-1: from above)",
    )
    parser.add_argument("--roll", type=float, default=0.0, metavar="DEG", help="roll about the approach [deg]")
    parser.add_argument("--offset", default=None, metavar="X,Y,Z", help="shift of the palm from the pose [m]")
    parser.add_argument(
        "--pose",
        default=None,
        metavar="POSE",
        help="palm pose in the object frame: 16 comma-separated numbers (row-major 4x4) or a JSON file",
    )
    parser.add_argument(
        "--torque-limit",
        type=float,
        default=1.0,
        metavar="TAU",
        help="torque limit of every joint [N*m] (default 1.0, the paper's)",
    )
    parser.add_argument("--friction", type=float, default=0.5, help="friction coefficient (default 0.5)")
    parser.add_argument(
        "--force-model",
        choices=("paper", "coupled"),
        default="paper",
        help="per-contact bounds (paper) or shared finger torques (coupled, needs --method conic)",
    )
    parser.add_argument("--gws", choices=AGGREGATIONS, default="l1", help="aggregation (default l1)")
    parser.add_argument("--cone-edges", type=int, default=8, metavar="M", help="pyramid edges (default 8)")
    parser.add_argument("--method", choices=METHODS, default="hull", help="backend (default hull)")
    parser.add_argument("--mass", type=float, default=None, metavar="KG", help="object mass [kg]: gravity check")
    parser.add_argument(
        "--gravity",
        default=None,
        metavar="X,Y,Z",
        help="gravity direction in the object frame (default 0,0,-1: the objects stand upright)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``egws`` command."""
    parser = _Parser(
        prog="egws",
        description="Grasp quality from the extended grasp wrench space (Q = the largest push on the weakest facet).",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    quality = commands.add_parser("quality", help="evaluate a grasp given as a mesh and a contacts file")
    quality.add_argument("--mesh", required=True, help="object mesh (any format trimesh reads), metres")
    quality.add_argument(
        "--contacts",
        required=True,
        help='JSON {"contacts": [{"position", "normal" (inward), "friction", "max_force" [N]}, ...]}',
    )
    _add_quality_options(quality)
    quality.set_defaults(handler=cmd_quality)
    demo = commands.add_parser("demo", help="evaluate a shipped example: a three-finger pinch on a box")
    _add_quality_options(demo)
    demo.set_defaults(handler=cmd_demo)

    evaluate = commands.add_parser("evaluate", help="close a hand on an object and evaluate the grasp")
    _add_grasp_options(evaluate)
    evaluate.add_argument("--plot", default=None, metavar="PNG", help="also draw the grasp into this PNG file")
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")
    evaluate.set_defaults(handler=cmd_evaluate)

    render = commands.add_parser("render", help="close a hand on an object and draw the grasp (PNG)")
    _add_grasp_options(render)
    render.add_argument("--out", required=True, metavar="PNG", help="the picture to write")
    render.set_defaults(handler=cmd_render)

    reproduce = commands.add_parser("reproduce", help="the paper's Tables 1 and 2 with our values beside")
    reproduce.add_argument("--json", action="store_true", help='print {"rows": [...]}')
    reproduce.add_argument("--out", default=None, metavar="DIR", help="write a picture per case and a bar chart")
    reproduce.set_defaults(handler=cmd_reproduce)
    return parser


def _show_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
    sys.stderr.write(f"egws: warning: {message}\n")


def main(argv: Sequence[str] | None = None, out: TextIO | None = None) -> int:
    """Entry point of the ``egws`` command; returns the exit status (0 success, 2 bad input, 1 failure)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    handler: Callable[[argparse.Namespace, TextIO], int] = args.handler
    previous = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return handler(args, out or sys.stdout)
    except (CliError, EgwsError) as exn:
        sys.stderr.write(f"egws: error: {exn}\n")
        return 2 if isinstance(exn, CliError | InvalidInput) else 1
    except BrokenPipeError:  # the reader went away (egws ... | head): not an error of ours
        sys.stderr.close()
        return 0
    finally:
        warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
