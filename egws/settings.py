r"""The analyzer's settings as one frozen value, validated once: the hand, the contact model and how Q is solved.

Every entry point takes a :class:`Settings`: :class:`~egws.analyzer.GraspAnalyzer`, the planner's worker recipe
(:class:`~egws.planning.AnalyzerSpec`), every ``egws`` command (:func:`egws.cli.options.settings_from_args`), the
Parquet dataset's metadata and its resume check, ``egws simulate`` and :mod:`egws.explain`. A setting is checked
here and nowhere else; a value that is not given is resolved here too (the force model's backend and whether it
reads patch contacts), so two settings that mean the same are equal, hash alike and pickle in a few hundred bytes.

Importing this module imports no robot library; checking a hand name loads the hand registry (Pinocchio).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from .arrays import SIGNED_AXES
from .bounds import PALM_MAX_FORCE
from .creases import CREASE_RADIUS
from .exceptions import InvalidInput
from .force_models import DEFAULT_FORCE_MODEL, FORCE_MODELS, ForceModel, check_force_model
from .validation import check_choice, check_cone_edges, is_number, positive_scalar

if TYPE_CHECKING:
    from .analyzer import GraspAnalyzer
    from .hand import Hand
    from .mesh import MeshLike, ObjectModel

__all__ = ["DEFAULT_TORQUE_LIMIT", "URDF_TORQUE_LIMIT", "Settings"]

S = TypeVar("S", bound="Settings")

#: ``torque_limit`` of a hand loaded by name: the hand's own default (1 N*m per Barrett joint, as in the paper).
DEFAULT_TORQUE_LIMIT = "default"

#: ``torque_limit`` that keeps the hand file's own effort limits.
URDF_TORQUE_LIMIT = "urdf"

#: The palm axes (:data:`egws.hand.axis.PALM_AXES`).
PALM_AXIS_NAMES: tuple[str, ...] = tuple(SIGNED_AXES)

#: How eq. (4) is solved: the keys of :data:`egws.evaluation.FORCE_BOUNDS` (a test keeps them equal).
BOUND_NAMES: tuple[str, ...] = ("closed_form", "lp")


@dataclass(frozen=True)
class Settings:
    r"""Everything a grasp's Q depends on besides the hand's pose and the object: one validated value.

    The hand fields say how :meth:`load_hand` loads the hand by name; an analyzer given a
    :class:`~egws.hand.Hand` takes that hand as it is, with a numeric ``torque_limit`` applied to every joint.

    Attributes
    ----------
    hand
        A hand name of :data:`egws.hand.registry.HANDS` (``"barrett"``, ``"allegro"``, ``"panda"``) or a hand
        file (URDF).
    torque_limit
        Every joint's torque limit [N*m] (joints in :math:`[-x, x]`), ``"default"`` (the hand's own: 1 N*m on
        every Barrett joint, as in the paper) or ``"urdf"`` (the hand file's effort limits).
    palm_frame, tip_frames
        Frames of a hand file (``None``: the hand's own); see :func:`egws.hand.registry.load_hand`.
    package_dirs
        Folders where a hand file's ``package://NAME/...`` meshes are looked up first (absolute paths).
    hand_root
        The link (URDF) or body (MJCF) a hand file's hand hangs from: only its subtree is loaded.
    palm_axis
        The direction out of the palm in the palm frame, ``"+x"`` ... ``"-z"``; ``None``: the shipped hand's own
        (``"+z"``), for a file inferred from the fingers.
    units
        Unit of an object file's lengths: ``"m"`` (default), ``"cm"`` or ``"mm"``.
    scale
        Per-axis scale applied after the units, shape (3,) (a single number scales every axis).
    union
        Replace a multi-body object mesh by its union's outer surface (default); False keeps the raw mesh.
    friction
        Coulomb coefficient :math:`\mu` of every contact.
    force_model
        A key of :data:`egws.force_models.FORCE_MODELS`: ``"coupled"`` (default; the contacts of a finger share
        its joint torques, exact cones) or ``"paper"`` (the paper's per-contact bounds of eq. (4)).
    torque_model
        Where the coupled model's torque limits sit: ``"joints"`` (default) or ``"motors"`` (the hand's
        transmission, docs/motors.md); the paper's model takes ``"joints"`` only.
    method
        The ray-shooting backend (:data:`egws.backends.BACKENDS`); ``None`` resolves to the force model's
        default (``conic`` for coupled, ``hull`` for paper).
    gws
        Aggregation of the linearised friction pyramids, ``"l1"`` or ``"linf"``: the paper's model's GWS, and
        the set Ferrari-Canny epsilon and the GWS volume describe in both models (the coupled Q does not read it).
    cone_edges
        Edges M of the linearised friction pyramid (the paper's model, epsilon and volume).
    bounds
        How eq. (4) is solved: ``"closed_form"`` (default) or ``"lp"`` (the cvxpy reference).
    patches
        Evaluate each touching link's patch contacts (corners or ends of its touching region) instead of one
        closest point; ``None`` resolves to the force model's default (coupled: yes, paper: no).
    palm_max_force
        Structural normal-force bound of palm contacts [N].
    crease_radius
        The coupled model's crease margin :math:`\rho` [m] (:mod:`egws.creases`): a contact within it of a crease
        of the mesh (a box edge, a rim) takes the worst case over the normals it may have there, a friction
        :math:`\tan \max(\arctan \mu - \beta, 0)`; default :data:`~egws.creases.CREASE_RADIUS` (2 mm), 0 turns
        it off. The paper's model ignores it.
    engagement_band
        The closing's engagement band [m] (docs/closing.md): every link closer than it to the object is a
        contact whose capacity is weighted by a smooth function of its gap (1 within the 0.1 mm tolerance, 0 at
        the band), each finger stops at an exact gap, so that Q is continuous in the pose. ``None`` resolves to
        the force model's default (:attr:`~egws.force_models.ForceModel.engagement_band`: coupled 0.5 mm, paper
        0); 0 turns it off (the hard rule: the links within the tolerance, of weight 1). With the exponential
        law, ``None`` resolves to that law's band (2 mm) where the force model engages.
    engagement_law
        The weight law of the band (:data:`~egws.closing.engagement.ENGAGEMENT_LAWS`): ``"smoothstep"`` (the
        default) or ``"exponential"``, whose logarithmic slope is bounded (a Q hanging on a fading link moves by at
        most :math:`|\Delta d| / \lambda` relative; docs/closing.md says what it costs).
    gravity
        Whether a planner row also computes the allowable mass against gravity along -z [kg].
    """

    hand: str = "barrett"
    torque_limit: float | str = DEFAULT_TORQUE_LIMIT
    palm_frame: str | None = None
    tip_frames: tuple[str, ...] | None = None
    package_dirs: tuple[str, ...] = ()
    hand_root: str | None = None
    palm_axis: str | None = None
    units: str = "m"
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    union: bool = True
    friction: float = 0.5
    force_model: str = DEFAULT_FORCE_MODEL
    torque_model: str = "joints"
    method: str | None = None
    gws: str = "l1"
    cone_edges: int = 8
    bounds: str = "closed_form"
    patches: bool | None = None
    palm_max_force: float = PALM_MAX_FORCE
    crease_radius: float = CREASE_RADIUS
    engagement_band: float | None = None
    engagement_law: str = "smoothstep"
    gravity: bool = True

    def __post_init__(self) -> None:
        model = check_force_model(self.force_model)
        self._set("hand", _hand_name(self.hand))
        self._set("torque_limit", _torque_limit(self.torque_limit))
        self._set("palm_frame", _optional_name(self.palm_frame, "palm_frame"))
        self._set("tip_frames", _names(self.tip_frames))
        self._set("package_dirs", _folders(self.package_dirs))
        self._set("hand_root", _optional_name(self.hand_root, "hand_root"))
        if self.palm_axis is not None:
            check_choice(self.palm_axis, "palm_axis", PALM_AXIS_NAMES)
        self._set("scale", _scale(self.units, self.scale))
        self._set("union", _flag(self.union, "union"))
        self._set("friction", _friction(self.friction))
        self._set("torque_model", model.check_torque_model(self.torque_model))
        self._set("method", model.check_method(_method(model.default_method if self.method is None else self.method)))
        self._set("gws", _aggregation(self.gws))
        self._set("cone_edges", check_cone_edges(self.cone_edges))
        self._set("bounds", check_choice(self.bounds, "bounds", BOUND_NAMES))
        self._set("patches", model.patches if self.patches is None else _flag(self.patches, "patches"))
        self._set("palm_max_force", positive_scalar(self.palm_max_force, "palm_max_force", unit="N"))
        self._set("engagement_law", _law(self.engagement_law))
        band = model.engagement_band if self.engagement_band is None else self.engagement_band
        if self.engagement_band is None and band and self.engagement_law != "smoothstep":
            band = _law_band(self.engagement_law)  # the force model's band is the smoothstep's (a test says so)
        self._set("engagement_band", _band(band))
        self._set("crease_radius", positive_scalar(self.crease_radius, "crease_radius", unit="m", allow_zero=True))
        self._set("gravity", _flag(self.gravity, "gravity"))

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    @property
    def model(self) -> ForceModel:
        """The force model's registry entry (:data:`egws.force_models.FORCE_MODELS`)."""
        return FORCE_MODELS[self.force_model]

    def replace(self, **changes: Any) -> Settings:
        """These settings with ``changes`` (checked again; ``method=None`` resolves to the force model's)."""
        if "force_model" in changes:  # a new force model brings its own defaults unless they are given
            changes.setdefault("method", None)
            changes.setdefault("patches", None)
            changes.setdefault("engagement_band", None)
        if "engagement_law" in changes:  # a law brings its own band unless one is given
            changes.setdefault("engagement_band", None)
        return replace(self, **changes)

    @classmethod
    def from_settings(cls: type[S], settings: Settings, **more: Any) -> S:
        """A value of this class (a planner spec, dataset settings) with the fields of ``settings`` and ``more``."""
        base = settings.base()
        return cls(**{f.name: getattr(base, f.name) for f in fields(Settings)}, **more)

    def base(self) -> Settings:
        """The :class:`Settings` fields of this value alone (a planner spec or dataset settings without their own)."""
        if type(self) is Settings:
            return self
        return Settings(**{f.name: getattr(self, f.name) for f in fields(Settings)})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings (lists for tuples), the form of a dataset's metadata."""
        data: dict[str, Any] = json.loads(json.dumps(asdict(self)))
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Settings:
        """Settings from :meth:`to_dict`'s form; unknown keys are an error that names them."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InvalidInput(f"unknown settings {', '.join(unknown)}; known: {', '.join(sorted(names))}")
        return cls(**data)

    def load_hand(self) -> Hand:
        """The hand of :attr:`hand` with :attr:`torque_limit` and the frames (:func:`egws.hand.registry.load_hand`).

        Raises
        ------
        InvalidInput
            :attr:`hand` is neither a registered name nor an existing file, or the hand file is bad.
        """
        from .hand.registry import load_hand

        _check_hand(self.hand)
        return load_hand(
            self.hand,
            torque_limits=self.torque_limit,
            palm_frame=self.palm_frame,
            tip_frames=self.tip_frames,
            package_dirs=self.package_dirs,
            hand_root=self.hand_root,
            palm_axis=self.palm_axis,
        )

    def analyzer(self, mesh: MeshLike, hand: Hand | None = None) -> GraspAnalyzer:
        """A :class:`~egws.analyzer.GraspAnalyzer` of these settings on ``mesh`` (the hand loaded unless given)."""
        from .analyzer import GraspAnalyzer

        return GraspAnalyzer(self.load_hand() if hand is None else hand, mesh, settings=self.base())

    def load_object(self, mesh: MeshLike) -> ObjectModel:
        """The object in these settings' units and scale (:func:`egws.mesh.load_object`).

        An :class:`~egws.mesh.ObjectModel` already loaded is taken as it is when it was loaded in the same units
        and scale.

        Raises
        ------
        InvalidInput
            A bad object file, or an object loaded in other units or at another scale.
        """
        from .mesh import ObjectModel, load_object

        if not isinstance(mesh, ObjectModel):
            options = {"units": self.units, "scale": self.scale, "package_dirs": self.package_dirs}
            return load_object(mesh, union=self.union, **options)
        report = mesh.report
        units, scale = ("m", (1.0, 1.0, 1.0)) if report is None else (report.units, tuple(map(float, report.scale)))
        if (units, scale) != (self.units, self.scale):
            raise InvalidInput(
                f"the object was loaded in {units} at scale {scale}, the settings say {self.units} at {self.scale}; "
                "load it with these settings (Settings.load_object) or pass its file"
            )
        return mesh

    def summary(self) -> str:
        """One line naming what Q is computed with (the settings that change it), for a report's header."""
        limits = "joint torques" if self.torque_model == "joints" else "motor torques"
        if self.force_model == "coupled":
            model = f"coupled model ({limits}, exact cones, {self.method})"
        else:
            model = f"paper model ({self.gws} pyramids of {self.cone_edges} edges, {self.method})"
        return f"{model}, friction {self.friction:g}"


def _hand_name(value: Any) -> str:
    """A hand name or hand file path, as a non-empty string (:meth:`Settings.load_hand` checks it exists)."""
    if isinstance(value, Path):
        value = str(value)
    if not isinstance(value, str) or not value.strip():
        raise InvalidInput(f"hand must be a hand name or a hand file path, got {value!r}")
    return value.strip()


def _check_hand(value: str) -> None:
    """Raise :class:`InvalidInput` unless ``value`` is a registered hand name or an existing file."""
    from .hand.registry import HANDS

    if value in HANDS or Path(value).is_file():
        return
    known = f"a hand name ({', '.join(HANDS)}) or a URDF or MJCF file"
    path = Path(value)
    if path.suffix or len(path.parts) > 1:
        raise InvalidInput(f"hand: file not found: {value} (give {known})")
    raise InvalidInput(f"hand: unknown hand {value!r} (give {known})")


def _torque_limit(value: Any) -> float | str:
    """``"default"``, ``"urdf"`` or a finite torque > 0 [N*m]."""
    if isinstance(value, str):
        word = value.strip().lower()
        if word in (DEFAULT_TORQUE_LIMIT, URDF_TORQUE_LIMIT):
            return word
        try:
            value = float(word)
        except ValueError as exn:
            raise InvalidInput(f"torque_limit must be 'default', 'urdf' or a torque [N*m], got {value!r}") from exn
    if not is_number(value) or not math.isfinite(float(value)) or float(value) <= 0:
        raise InvalidInput(f"torque_limit must be finite and > 0 [N*m] (or 'default', 'urdf'), got {value!r}")
    return float(value)


def _optional_name(value: Any, name: str) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        raise InvalidInput(f"{name} must be a frame name, got {value!r}")
    return value.strip()


def _names(value: Any) -> tuple[str, ...] | None:
    """A tuple of frame names (a comma-separated string is split), or None."""
    if value is None:
        return None
    items = value.split(",") if isinstance(value, str) else list(value)
    names = tuple(str(item).strip() for item in items if str(item).strip())
    if not names:
        raise InvalidInput(f"tip_frames must name at least one frame, got {value!r}")
    return names


def _folders(value: Any) -> tuple[str, ...]:
    """Existing folders as absolute paths (a single path is one folder)."""
    items = [value] if isinstance(value, str | Path) else list(value)
    folders = []
    for item in items:
        path = Path(item).expanduser()
        if not path.is_dir():
            raise InvalidInput(f"package_dirs: not a folder: {item}")
        folders.append(str(path.resolve()))
    return tuple(folders)


def _scale(units: Any, value: Any) -> tuple[float, float, float]:
    """The per-axis scale as three positive floats (after checking ``units`` and ``value`` together)."""
    from .object_report import scale_vector

    factor = scale_vector(units, value)  # checks both; the units' length is applied at loading
    x, y, z = (float(v) for v in factor / scale_vector(units, None))
    return (x, y, z)


def _band(value: Any) -> float:
    """The engagement band [m], beyond the contact tolerance, or 0 (no engagement)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value == 0:
        return 0.0
    from .closing.engagement import check_band
    from .closing.scene import DEFAULT_TOLERANCE

    band = check_band(value, DEFAULT_TOLERANCE)
    return 0.0 if band is None else band


def _law(value: Any) -> str:
    """The engagement law's name, one of :data:`~egws.closing.engagement.ENGAGEMENT_LAWS`."""
    if value == "smoothstep":  # the default: no closing import to check it
        return "smoothstep"
    from .closing.engagement import ENGAGEMENT_LAWS

    return check_choice(value, "engagement_law", ENGAGEMENT_LAWS)


def _law_band(law: str) -> float:
    """The default band [m] of the engagement law ``law``."""
    from .closing.engagement import ENGAGEMENT_LAWS

    return ENGAGEMENT_LAWS[law].default_band


def _friction(value: Any) -> float:
    from .contacts import check_friction

    return check_friction(value)


def _method(value: Any) -> str:
    from .quality import check_method

    return check_method(value)


def _aggregation(value: Any) -> str:
    from .gws import check_aggregation

    return check_aggregation(value)


def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise InvalidInput(f"{name} must be True or False, got {value!r}")
    return value
