"""The option groups every ``egws`` command shares, and the :class:`~egws.settings.Settings` they make.

A group declares its options once (:func:`add_hand_options`, :func:`add_object_options`,
:func:`add_contact_model_options`, :func:`add_wrench_options`...); an option whose destination is a field of the
settings (:data:`SETTINGS_OPTIONS`) reaches the analyzer, the planner's workers and a dataset's metadata through
:func:`settings_from_args`, and nowhere else.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..exceptions import InvalidInput
from .common import CliError, Parser, add_vector_option

#: The names of :data:`egws.closing.engagement.ENGAGEMENT_LAWS`, written out so that building the parser imports no
#: robot library (a test keeps them equal).
ENGAGEMENT_LAW_NAMES = ("smoothstep", "exponential")

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..hand import Hand
    from ..settings import Settings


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
    "engagement_law",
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
        "gap, so that Q is continuous in the pose (default: 0.0005 for the coupled model, 0 for the paper's; "
        "0: off, contacts within 0.1 mm only, of weight 1)",
    )
    group.add_argument(
        "--engagement-law",
        choices=ENGAGEMENT_LAW_NAMES,
        default="smoothstep",
        help="the band's weight law: smoothstep (default, 0.5 mm band) or exponential (2 mm band; a Q hanging on a "
        "fading link moves by at most its gap's change over 0.133 mm, relative)",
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
