"""Pieces every ``egws`` command shares: the command protocol, option groups, vector and pose parsing, errors.

A command is a module (or a :class:`Command` object in one) with ``HELP: str``, ``add_arguments(parser)`` and
``run(args, out) -> int``. Options whose value is a list of numbers (``--approach -1,0,0``) are declared with
:func:`add_vector_option`; :func:`join_negative_values` lets their value start with a minus sign as typed.
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TextIO

import numpy as np

from ..exceptions import InvalidInput

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..hand import Hand
    from ..settings import Settings


class CliError(InvalidInput):
    """A problem with the command line's input, printed as one line (exit status 2)."""


@dataclass(frozen=True)
class Command:
    """One ``egws`` command: its one-line help, how it declares its options, and what it runs.

    Attributes
    ----------
    help
        One line for ``egws --help``.
    add_arguments
        Adds the command's options to its sub-parser.
    run
        Runs the command on the parsed arguments, writing to ``out``; returns the exit status.
    """

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, TextIO], int]


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line that points to ``egws --help``.

    ``help_sections`` holds functions that return text for the end of ``--help``; they run only when the help is
    shown (listing the hands' preshapes loads the hands, which parsing a command line does not need).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self.help_sections: list[Callable[[], str]] = []

    def format_help(self) -> str:
        """The help, with the text of :attr:`help_sections` as its epilog."""
        if self.help_sections:
            self.epilog = "\n\n".join(section() for section in self.help_sections)
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        """Exit with status 2 and one line on stderr."""
        self.exit(2, f"egws: error: {message} (see 'egws --help')\n")


# --- numbers typed on the command line ------------------------------------------------------------------------

#: A value that starts like a negative number (``-1,0,0``, ``-.5``, ``-1e-3``) or is a negative axis (``-z``,
#: ``--palm-axis``), which argparse would take for an option.
_NEGATIVE = re.compile(r"^-(\.?\d|[xyz]$)")


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The long options of a parser (and of its sub-parsers) that take one value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= value_options(sub)
        elif action.option_strings and action.nargs is None:
            found.update(s for s in action.option_strings if s.startswith("--"))
    return found


def join_negative_values(argv: Sequence[str], options: set[str]) -> list[str]:
    """Write ``--option -1,0,0`` as ``--option=-1,0,0`` so that argparse reads the value as typed.

    Parameters
    ----------
    argv
        The command line, without the program name.
    options
        The options that take one value (:func:`value_options`).
    """
    out: list[str] = []
    k = 0
    while k < len(argv):
        token = argv[k]
        if token == "--":
            return out + list(argv[k:])
        if token in options and k + 1 < len(argv) and _NEGATIVE.match(argv[k + 1]):
            out.append(f"{token}={argv[k + 1]}")
            k += 2
            continue
        out.append(token)
        k += 1
    return out


def numbers(text: str, count: int, what: str) -> list[float]:
    """``count`` finite numbers from a comma-separated string such as ``"-1,0,0"``.

    Raises
    ------
    CliError
        The text is not ``count`` finite comma-separated numbers; the message names the option ``what``.
    """
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError as exn:
        raise CliError(f"{what} must be {count} comma-separated numbers, got {text!r}") from exn
    if len(values) != count or not all(np.isfinite(values)):
        raise CliError(f"{what} must be {count} finite comma-separated numbers, got {text!r}")
    return values


def add_vector_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, flag: str, help: str, default: str | None = None
) -> None:
    """An option holding three comma-separated numbers (``X,Y,Z``); parse its value with :func:`numbers`."""
    parser.add_argument(flag, default=default, metavar="X,Y,Z", help=help)


def read_pose(text: str) -> np.ndarray:
    """A (4, 4) pose from 16 comma-separated numbers (row-major) or a JSON file holding a 4x4 list.

    Text with a comma and no ``.json`` suffix is read as numbers (a pose printed in full runs to about 300
    characters, past what a file name may hold); other text must name a file.
    """
    path = Path(text)
    if path.suffix.lower() != ".json" and ("," in text or not _is_file(path)):
        if "," not in text:
            raise CliError(f"--pose must be 16 comma-separated numbers (row-major 4x4) or a JSON file, got {text!r}")
        return np.array(numbers(text, 16, "--pose")).reshape(4, 4)
    try:
        matrix = np.asarray(json.loads(path.read_text()), dtype=float)
    except FileNotFoundError as exn:
        raise CliError(f"pose file not found: {path}") from exn
    except (OSError, ValueError, TypeError) as exn:
        raise CliError(f"pose file {path} must hold a 4x4 JSON list of numbers: {exn}") from exn
    if matrix.shape != (4, 4):
        raise CliError(f"pose file {path} must hold a 4x4 matrix, got shape {matrix.shape}")
    return matrix


def _is_file(path: Path) -> bool:
    """Whether ``path`` names an existing file; False for a name the system refuses (too long, bad bytes)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def palm_placement(args: argparse.Namespace) -> dict[str, Any]:
    """Where the palm starts, from ``--pose`` or ``--approach``/``--roll``, and ``--offset``.

    Returns
    -------
    dict
        The keyword arguments of :meth:`egws.analyzer.GraspAnalyzer.grasp` after the preshape: ``pose`` (4, 4),
        or ``approach`` (3,) and ``roll`` [rad]; and ``offset`` (3,) [m] or None.
    """
    offset = None if args.offset is None else np.array(numbers(args.offset, 3, "--offset"))
    if args.pose is not None:
        if args.roll != 0.0:
            raise CliError("--roll turns the palm about --approach; it does not apply to --pose")
        return {"pose": read_pose(args.pose), "offset": offset}
    approach = np.array(numbers(args.approach, 3, "--approach"))
    return {"approach": approach, "roll": float(np.radians(args.roll)), "offset": offset}


# --- option groups --------------------------------------------------------------------------------------------


def add_wrench_options(parser: argparse.ArgumentParser, method: str | None = "hull") -> None:
    """``--gws``, ``--cone-edges`` and ``--method``: how Q is computed.

    Parameters
    ----------
    parser
        The command's parser.
    method
        Default of ``--method``; None leaves the choice to the analyzer's force model (``hull`` for ``paper``,
        ``conic`` for ``coupled``).
    """
    from ..backends import METHODS
    from ..gws import AGGREGATIONS

    group = parser.add_argument_group("quality options")
    group.add_argument(
        "--gws",
        choices=AGGREGATIONS,
        default="l1",
        help="aggregation of the contacts' force bounds in the pyramid set: Q of --force-model paper, and epsilon and "
        "volume; the coupled model's Q comes from the joint torque limits and does not change (default l1)",
    )
    group.add_argument("--cone-edges", type=int, default=8, metavar="M", help="friction pyramid edges (default 8)")
    default = f"default {method}" if method else "default: hull for --force-model paper, conic for coupled"
    group.add_argument("--method", choices=METHODS, default=method, help=f"ray-shooting backend ({default})")


def add_output_options(parser: argparse.ArgumentParser, plot: bool = True) -> None:
    """``--json`` (one JSON object on stdout) and, with ``plot``, ``--plot PNG``."""
    group = parser.add_argument_group("output options")
    if plot:
        group.add_argument("--plot", default=None, metavar="PNG", help="also draw the picture into this file")
    group.add_argument("--json", action="store_true", help="print one JSON object")


def add_object_options(parser: argparse.ArgumentParser, positional: bool = False) -> None:
    """``--object`` and its ``--units``, ``--scale`` and ``--raw-mesh``.

    The object is a paper object name, a mesh or a URDF/SDF/MJCF file; ``positional`` leaves ``--object`` out
    (``egws dataset`` takes its objects as arguments).
    """
    from ..objects import PAPER_OBJECTS

    group = parser.add_argument_group("object options")
    if not positional:
        group.add_argument(
            "--object",
            required=True,
            help=f"{', '.join(PAPER_OBJECTS)}, a mesh file (any format trimesh reads) or a URDF, SDF or MJCF file",
        )
    group.add_argument(
        "--units", default=None, choices=("m", "cm", "mm"), help="unit of the object file's lengths (default m)"
    )
    group.add_argument(
        "--scale", default=None, type=scale_value, metavar="S|X,Y,Z", help="scale after the units (default 1)"
    )
    group.add_argument(
        "--raw-mesh",
        dest="union",
        action="store_const",
        const=False,
        default=None,
        help="keep a multi-body mesh as it is (default: its bodies are united, internal facets dropped)",
    )


def scale_value(text: str) -> float | tuple[float, ...]:
    """``--scale``: one number or three comma-separated ones (argparse's type function)."""
    try:
        values = tuple(float(v) for v in text.replace(" ", "").split(","))
    except ValueError as exn:
        raise argparse.ArgumentTypeError(f"must be a number or X,Y,Z, got {text!r}") from exn
    if len(values) not in (1, 3):
        raise argparse.ArgumentTypeError(f"must be a number or X,Y,Z, got {text!r}")
    return values[0] if len(values) == 1 else values


def object_path(name: str) -> Path:
    """The mesh file of ``--object``: a shipped paper object or an existing file."""
    from ..objects import PAPER_OBJECTS
    from ..objects import object_path as shipped

    if name in PAPER_OBJECTS:
        return shipped(name)
    path = Path(name)
    if not path.is_file():
        raise CliError(f"--object must be one of {', '.join(PAPER_OBJECTS)} or an object file, got {name!r}")
    return path


def add_hand_options(parser: argparse.ArgumentParser) -> None:
    """``--hand``, its torque limit, frames, package folders, root link and palm axis; ``--help`` lists preshapes."""
    from ..hand.registry import HANDS
    from ..settings import PALM_AXIS_NAMES

    group = parser.add_argument_group("hand options")
    group.add_argument(
        "--hand", default="barrett", help=f"{', '.join(HANDS)} or a URDF or MJCF (.xml) file (default barrett)"
    )
    group.add_argument(
        "--torque-limit",
        default=None,
        metavar="urdf|TAU",
        help="torque limit of every joint [N*m], or 'urdf' for the URDF's own limits "
        "(default: the hand's: 1 N*m for the Barrett, as in the paper; the URDF's for the others)",
    )
    group.add_argument(
        "--palm-frame",
        default=None,
        metavar="FRAME",
        help="frame the fingers start from (default: the hand's; for a URDF file 'palm', else its root link)",
    )
    group.add_argument(
        "--tip-frames",
        default=None,
        metavar="F1,F2,...",
        help="fingertip frames (default: the hand's; for a URDF file the frames whose names end in _tip)",
    )
    group.add_argument(
        "--package-dir",
        dest="package_dirs",
        action="append",
        default=None,
        metavar="DIR",
        help="folder of a hand file's package:// meshes (repeatable; then the file's folder and its parents)",
    )
    group.add_argument(
        "--hand-root",
        default=None,
        metavar="LINK",
        help="the link (URDF) or body (MJCF) a hand file's hand hangs from: an arm or body above it is dropped",
    )
    group.add_argument(
        "--palm-axis",
        default=None,
        choices=PALM_AXIS_NAMES,
        help="direction out of the palm in the palm frame (default: the hand's; for a file inferred from the fingers)",
    )
    if isinstance(parser, Parser):
        parser.help_sections.append(hands_help)


def hands_help() -> str:
    """The hands ``--hand`` knows, with each one's preshapes (``--grasp``)."""
    from ..hand.registry import HANDS

    lines = ["hands (--hand) and their preshapes (--grasp):"]
    for name, spec in HANDS.items():  # the preshape names without loading the hands (URDF parsing)
        lines.append(f"  {name:12s} {spec.description}")
        lines.append(f"  {'':12s} preshapes: {', '.join(spec.preshape_names)}")
    lines.append(f"  {'URDF or MJCF file':12s} preshapes: flexion, close")
    return "\n".join(lines)


#: The options whose destination is a field of :class:`~egws.settings.Settings` of the same name.
SETTINGS_OPTIONS: tuple[str, ...] = (
    "hand",
    "torque_limit",
    "palm_frame",
    "tip_frames",
    "package_dirs",
    "hand_root",
    "palm_axis",
    "units",
    "scale",
    "union",
    "friction",
    "force_model",
    "torque_model",
    "bounds",
    "patches",
    "palm_max_force",
    "crease_radius",
    "engagement_band",
    "method",
    "gws",
    "cone_edges",
)


def settings_from_args(args: argparse.Namespace, **changes: Any) -> Settings:
    """The :class:`~egws.settings.Settings` of the command's options: every option named like a field of it.

    The hand, contact and quality options (:func:`add_hand_options`, :func:`add_contact_model_options`,
    :func:`add_wrench_options`) store their values under the field names, so that a command declares an option
    once and it reaches the analyzer, the planner's workers and the dataset's metadata the same way. ``changes``
    replace fields (``gravity=False``).

    Raises
    ------
    CliError
        A setting the analyzer does not accept, named by its option (``--torque-limit must be ...``).
    """
    from ..settings import Settings

    given = vars(args)
    values = {name: given[name] for name in SETTINGS_OPTIONS if given.get(name) is not None}
    try:
        return Settings(**{**values, **changes})
    except InvalidInput as exn:
        raise CliError(_option_words(str(exn))) from exn


def _option_words(message: str) -> str:
    """A settings message with its leading field name written as the option (``torque_limit`` -> ``--torque-limit``)."""
    head, _, rest = message.partition(" ")
    name = head.rstrip(":")
    if rest and name in SETTINGS_OPTIONS:
        return f"{option_of(name)}{head[len(name) :]} {rest}"
    return message


def option_of(field: str) -> str:
    """The command-line option of a :class:`~egws.settings.Settings` field (``package_dirs`` -> ``--package-dir``)."""
    return {"package_dirs": "--package-dir", "union": "--raw-mesh"}.get(field, f"--{field.replace('_', '-')}")


def load_hand(args: argparse.Namespace) -> Hand:
    """The hand of the command's hand options (:meth:`egws.settings.Settings.load_hand`).

    Raises
    ------
    CliError
        ``--hand`` names no shipped hand and no existing file, or a bad ``--torque-limit``.
    """
    settings = settings_from_args(args)
    try:
        return settings.load_hand()
    except CliError:
        raise
    except InvalidInput as exn:
        raise CliError(_option_words(str(exn))) from exn


def name_list(text: str | None) -> tuple[str, ...] | None:
    """The names of a comma-separated option (``--grasp a, b``), blanks dropped; None for None."""
    return None if text is None else tuple(name.strip() for name in text.split(",") if name.strip())


def build_analyzer(args: argparse.Namespace, hand: Hand | None = None) -> GraspAnalyzer:
    """The analyzer of the command's hand, object, contact and quality options (``egws evaluate``, ``refine``...).

    ``hand`` is the hand already loaded from the options, if any (:func:`load_hand`).
    """
    return settings_from_args(args).analyzer(object_path(args.object), load_hand(args) if hand is None else hand)


def add_grasp_options(parser: argparse.ArgumentParser) -> None:
    """The preshape and where the palm starts: ``--grasp``, ``--approach``, ``--roll``, ``--offset``, ``--pose``."""
    group = parser.add_argument_group("grasp options")
    group.add_argument("--grasp", required=True, help="preshape of the hand (the list at the end of --help)")
    add_vector_option(
        group,
        "--approach",
        "approach direction of the palm in the object frame (default 0,0,-1: from above)",
        default="0,0,-1",
    )
    group.add_argument("--roll", type=float, default=0.0, metavar="DEG", help="roll about the approach [deg]")
    add_vector_option(group, "--offset", "shift of the palm from the pose [m], e.g. -0.01,0,0")
    group.add_argument(
        "--pose",
        default=None,
        metavar="POSE",
        help="palm pose in the object frame: 16 comma-separated numbers (row-major 4x4) or a JSON file",
    )


def on_off(text: str) -> bool:
    """An ``on|off`` option's value as a bool (argparse's type function: a bad word is a usage error)."""
    word = text.strip().lower()
    if word not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"must be on or off, got {text!r}")
    return word == "on"


def add_contact_model_options(parser: argparse.ArgumentParser) -> None:
    """``--friction``, ``--force-model`` and ``--torque-model``: the contacts a closed hand makes.

    The choices are the keys of :data:`egws.force_models.FORCE_MODELS` and
    :data:`~egws.force_models.TORQUE_MODEL_NAMES` (the registry imports no robot library).
    """
    from ..force_models import FORCE_MODELS, TORQUE_MODEL_NAMES

    group = parser.add_argument_group("contact options")
    group.add_argument("--friction", type=float, default=0.5, help="friction coefficient (default 0.5)")
    group.add_argument(
        "--force-model",
        choices=tuple(FORCE_MODELS),
        default="coupled",
        help="coupled (default: the contacts of a finger share its joint torques, exact cones; the force a real "
        "hand resists) or paper (the paper's per-contact bounds of eq. (4), l1 hull)",
    )
    group.add_argument(
        "--torque-model",
        choices=TORQUE_MODEL_NAMES,
        default="joints",
        help="where the coupled model's torque limits sit: joints (default, each joint its own) or motors (the "
        "hand's motors through its transmission: the BH8's four)",
    )
    group.add_argument(
        "--bounds",
        choices=("closed_form", "lp"),
        default=None,
        help="how the paper model's bounds of eq. (4) are solved: closed_form (default) or lp (the cvxpy reference)",
    )
    group.add_argument(
        "--patches",
        default=None,
        type=on_off,
        metavar="on|off",
        help="evaluate each touching link's patch contacts (default: on for coupled, off for paper)",
    )
    group.add_argument(
        "--palm-max-force",
        type=float,
        default=None,
        metavar="N",
        help="structural normal-force bound of palm contacts [N] (default 10)",
    )
    group.add_argument(
        "--crease-radius",
        type=float,
        default=None,
        metavar="M",
        help="coupled model: contacts within M [m] of a sharp edge take the worst case over normals up to 5 deg "
        "away (narrower friction; default 0.002, 0 turns it off)",
    )
    group.add_argument(
        "--engagement-band",
        type=float,
        default=None,
        metavar="M",
        help="links within M [m] of the object are contacts weighted by their gap, each finger stopping at an exact "
        "gap, so that Q is continuous in the pose (default: off, contacts within 0.1 mm only)",
    )


def add_gravity_options(parser: argparse.ArgumentParser) -> None:
    """``--mass`` and ``--gravity``: the gravity check."""
    group = parser.add_argument_group("gravity options")
    group.add_argument(
        "--mass",
        type=float,
        default=None,
        metavar="KG",
        help="object mass [kg] (default: the object file's): gravity check",
    )
    add_vector_option(
        group, "--gravity", "gravity direction in the object frame (default 0,0,-1: the objects stand upright)"
    )
