r"""The hold test: squeeze, then push the object with :math:`M a` along each axis in turn; it holds or it does not.

The test of DexGraspBench (BODex's MuJoCo benchmark, docs/physics.md): the hand squeezes, then an external force
of magnitude :math:`F = M a` [N] (object mass :math:`M` [kg] times :math:`a` [m/s^2]) acts on the object along
:math:`-x, +x, -y, +y, -z, +z` of the object frame in turn; a direction passes when the object moves less than
the translation threshold and turns less than the angle threshold.

egws predicts the outcome itself. A force :math:`F d` at the centre of mass is held when the grasp wrench space
contains :math:`-F [d; 0]`, so the capacity along :math:`d` is the ray

.. math::

    s(d) = \max\{s \ge 0 : -s\, [d; 0] \in \mathrm{GWS}\} \quad [\text{N}],

the allowable weight :math:`g\, m_{\max}(d)` of :mod:`egws.gravity` (the same model as Q: the analyzer's backend
and force limits, the coupled joint torques by default), and the direction is predicted to pass when
:math:`s(d) \ge M a`. The simulated outcome uses the physics check's model (:mod:`~egws.simulate.model`, probe
contacts, balancing squeeze, servos clamped at the torque limits): the load is ramped in over ``load_ramp`` and
held for ``hold_time`` of :class:`~egws.simulate.settings.SimSettings`, from the settled grasp.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..arrays import FloatArray
from ..backends import BACKENDS
from ..closure import holds_nothing_along
from ..exceptions import InvalidInput
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits
from ..validation import check_choice, positive_scalar

__all__ = [
    "HOLD_DIRECTIONS",
    "HOLD_PRESETS",
    "HoldDirection",
    "HoldReport",
    "HoldSettings",
    "axis_capacities",
    "direction_capacities",
    "hold_capacities",
    "hold_test",
]

#: The six push directions of the test, in DexGraspBench's order: name -> unit force direction (object frame).
HOLD_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "-x": (-1.0, 0.0, 0.0),
    "+x": (1.0, 0.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-z": (0.0, 0.0, -1.0),
    "+z": (0.0, 0.0, 1.0),
}


@dataclass(frozen=True)
class HoldSettings:
    r"""The hold test's load and its pass criterion.

    Attributes
    ----------
    mass
        Object mass :math:`M` [kg].
    accel
        Acceleration :math:`a` [m/s^2] of the external force :math:`M a` [N].
    translation
        A direction passes when the object's centre of mass moves less than this [m].
    angle
        ... and the object turns less than this [rad].
    """

    mass: float = 0.1
    accel: float = 10.0
    translation: float = 0.02
    angle: float = math.radians(15.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", positive_scalar(self.mass, "mass", unit="kg"))
        object.__setattr__(self, "accel", positive_scalar(self.accel, "accel", unit="m/s^2"))
        object.__setattr__(self, "translation", positive_scalar(self.translation, "translation", unit="m"))
        object.__setattr__(self, "angle", positive_scalar(self.angle, "angle", unit="rad"))

    @property
    def force(self) -> float:
        """The external force :math:`M a` [N]."""
        return self.mass * self.accel

    def to_dict(self) -> dict[str, float]:
        """JSON-ready values (angle in radians)."""
        return {"mass": self.mass, "accel": self.accel, "translation": self.translation, "angle": self.angle}


#: Named settings. ``"egws"``: the defaults (0.1 kg, 10 m/s^2, 2 cm, 15 degrees). ``"dexgraspbench"``: the
#: benchmark's main branch (0.1 kg, its README; 10 m/s^2 times the mass along the six axes, its
#: ``src/task/eval_func/fc_mocap.py``) with the thresholds of its ``config/task/eval.yaml`` (``trans_thre: 0.10``
#: [m], ``angle_thre: 180`` [deg], i.e. no angle criterion in effect).
HOLD_PRESETS: dict[str, HoldSettings] = {
    "egws": HoldSettings(),
    "dexgraspbench": HoldSettings(mass=0.1, accel=10.0, translation=0.10, angle=math.pi),
}


@dataclass(frozen=True)
class HoldDirection:
    """One push of the hold test.

    Attributes
    ----------
    direction
        ``"-x"``, ``"+x"``, ... (:data:`HOLD_DIRECTIONS`).
    capacity
        The largest force the grasp holds along it, :math:`s(d)` [N] (``inf`` unbounded, 0 none).
    predicted
        ``capacity >= M a``.
    simulated
        Whether MuJoCo's object stayed within the thresholds, or ``None`` when not simulated.
    """

    direction: str
    capacity: float
    predicted: bool
    simulated: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``"pass"``/``"fail"`` (``None`` not simulated), capacity [N] (``None`` for ``inf``)."""
        word = {True: "pass", False: "fail", None: None}
        return {
            "direction": self.direction,
            "predicted": word[self.predicted],
            "simulated": word[self.simulated],
            "capacity": self.capacity if math.isfinite(self.capacity) else None,
        }


@dataclass(frozen=True)
class HoldReport:
    """The outcome of :func:`hold_test`: the settings and one :class:`HoldDirection` per push."""

    settings: HoldSettings
    directions: tuple[HoldDirection, ...]

    @property
    def predicted(self) -> bool:
        """Every direction predicted to pass."""
        return all(d.predicted for d in self.directions)

    @property
    def simulated(self) -> bool | None:
        """Every direction held in MuJoCo (``None`` when not simulated)."""
        if any(d.simulated is None for d in self.directions):
            return None
        return all(bool(d.simulated) for d in self.directions)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the settings, the force [N], the overall outcomes and the ``hold`` list of six entries."""
        word = {True: "pass", False: "fail", None: None}
        return {
            "settings": self.settings.to_dict(),
            "force": self.settings.force,
            "predicted": word[self.predicted],
            "simulated": word[self.simulated],
            "hold": [d.to_dict() for d in self.directions],
        }

    def table(self) -> str:
        """A text table: direction, capacity [N], predicted and simulated outcome."""
        s = self.settings
        lines = [
            f"hold test: {s.mass:g} kg x {s.accel:g} m/s^2 = {s.force:.4g} N along each axis; pass when the object "
            f"moves < {s.translation * 1e3:g} mm and turns < {math.degrees(s.angle):g} deg",
            f"{'push':>5}  {'capacity [N]':>12}  {'predicted':>9}  {'simulated':>9}",
        ]
        for d in self.directions:
            row = d.to_dict()
            capacity = "inf" if row["capacity"] is None else f"{d.capacity:.4g}"
            lines.append(f"{d.direction:>5}  {capacity:>12}  {row['predicted']:>9}  {row['simulated'] or '-':>9}")
        lines.append(f"overall: predicted {word(self.predicted)}, simulated {word(self.simulated) or '-'}")
        return "\n".join(lines)


def word(outcome: bool | None) -> str | None:
    """``"pass"``, ``"fail"`` or ``None``."""
    return None if outcome is None else ("pass" if outcome else "fail")


def direction_capacities(
    space: GraspWrenchSpace, method: str = "hull", limits: ForceLimits | None = None
) -> FloatArray:
    r"""The capacity :math:`s(d)` [N] of a grasp wrench space along each of :data:`HOLD_DIRECTIONS`, shape (6,).

    One batch of rays :math:`-[d; 0]` (torque-scaled as the GWS) on the backend ``method`` with ``limits``
    (:func:`egws.gravity.gravity_load` shoots the same ray for one direction); a direction that a separating axis
    proves unholdable is 0 without a solve.
    """
    backend = BACKENDS[check_choice(method, "method", BACKENDS)]
    backend.check_limits(limits)
    pushes = np.array([np.r_[d, 0.0, 0.0, 0.0] for d in HOLD_DIRECTIONS.values()])
    W = space.scale(pushes)  # the wrench the grasp must hold is the push itself; the ray is -[d; 0] inside
    out = np.asarray(backend.scales(space, W, limits), dtype=float).copy()
    for k, w in enumerate(W):
        if holds_nothing_along(space, -w):
            out[k] = 0.0
    return out


def axis_capacities(axis_scales: FloatArray) -> FloatArray:
    r"""The capacities [N] along :data:`HOLD_DIRECTIONS` (6,) from the unit axis scales (12,) of the grasp's set.

    The push :math:`d = \pm e_j` is held up to the scale of the ray :math:`-[d; 0] = \mp e_j` (the force part is
    not torque-scaled): ``axis_scales[6 + j]`` for :math:`+e_j`, ``axis_scales[j]`` for :math:`-e_j`.
    """
    scales = np.asarray(axis_scales, dtype=float)
    out = np.empty(len(HOLD_DIRECTIONS))
    for k, d in enumerate(HOLD_DIRECTIONS.values()):
        j = int(np.flatnonzero(d)[0])
        out[k] = scales[6 + j] if d[j] > 0.0 else scales[j]
    return out


def hold_capacities(analyzer: Any, evaluation: Any) -> FloatArray:
    """:func:`direction_capacities` of an evaluated grasp (its GWS, the analyzer's backend, its force limits) [N].

    A grasp without contacts that can push holds nothing: zeros. When Q's own solve found the unit axis rays
    (:attr:`~egws.result.QualityResult.axis_scales`: the exact cones of a force-closure grasp, the same set and
    force limits), the six pushes are read from them (:func:`axis_capacities`) instead of solved again.
    """
    from ..analyzer import grasp_wrench_space

    if not evaluation.contacts:
        return np.zeros(len(HOLD_DIRECTIONS))
    quality = evaluation.quality
    if quality.axis_scales is not None and quality.method == analyzer.method:
        return axis_capacities(quality.axis_scales)
    space = grasp_wrench_space(analyzer, evaluation)
    return direction_capacities(space, analyzer.method, evaluation.limits)


def predict_hold(capacities: FloatArray, settings: HoldSettings) -> tuple[HoldDirection, ...]:
    """One :class:`HoldDirection` per capacity (shape (6,), [N]) with its predicted outcome, not simulated."""
    return tuple(
        HoldDirection(name, float(c), bool(c >= settings.force))
        for name, c in zip(HOLD_DIRECTIONS, np.asarray(capacities, dtype=float), strict=True)
    )


def hold_test(
    analyzer: Any,
    grasp: Any,
    settings: HoldSettings | None = None,
    *,
    simulate: bool = True,
    sim_settings: Any = None,
) -> HoldReport:
    r"""Predict (and, with ``simulate``, run in MuJoCo) the hold test of a closed grasp (see the module docstring).

    Parameters
    ----------
    analyzer
        The :class:`egws.GraspAnalyzer` of the hand and object (its force model gives the capacities).
    grasp
        The closed :class:`egws.Grasp`.
    settings
        Mass, acceleration and thresholds (default :class:`HoldSettings`, or a :data:`HOLD_PRESETS` value).
    simulate
        Also run the six pushes in MuJoCo (needs the ``sim`` extra; about a second per grasp).
    sim_settings
        The physics check's :class:`~egws.simulate.settings.SimSettings`; its mass and break thresholds are
        replaced by those of ``settings``.

    Raises
    ------
    SimulationError
        ``simulate`` without ``mujoco``, or a grasp with no contact or no balancing squeeze.
    """
    settings = HoldSettings() if settings is None else settings
    if not isinstance(settings, HoldSettings):
        raise InvalidInput(f"settings must be a HoldSettings, got {type(settings).__name__}")
    evaluation = analyzer.evaluate(grasp, metrics=False)
    directions = predict_hold(hold_capacities(analyzer, evaluation), settings)
    if simulate:
        outcomes = simulate_hold(analyzer, grasp, evaluation, settings, sim_settings)
        directions = tuple(replace(d, simulated=ok) for d, ok in zip(directions, outcomes, strict=True))
    return HoldReport(settings, directions)


def simulate_hold(
    analyzer: Any, grasp: Any, evaluation: Any, settings: HoldSettings, sim_settings: Any = None
) -> tuple[bool, ...]:
    """MuJoCo's outcome of each push of :data:`HOLD_DIRECTIONS` (True: held within the thresholds).

    The grasp settles once under its balancing squeeze; every push restarts from that state.
    """
    from ..contacts import fully_engaged
    from ._mujoco import SimulationError, require_mujoco
    from .model import build_model
    from .servo import Simulator
    from .settings import SimSettings
    from .squeezing import balancing_squeeze
    from .statics import grasp_statics

    require_mujoco()
    if not evaluation.contacts:
        raise SimulationError(f"the grasp has no contact that can push ({grasp.reason or 'no contact'})")
    base = SimSettings() if sim_settings is None else sim_settings
    sim = replace(base, object_mass=settings.mass, break_distance=settings.translation, break_angle=settings.angle)
    obj, friction, palm = analyzer.object, float(analyzer.friction), float(analyzer.palm_max_force)
    # a probe presses its contact whatever the contact's engagement weight: the squeeze is solved as it touches
    touching = fully_engaged(evaluation.contacts)
    statics = grasp_statics(analyzer.hand, grasp, touching, friction, obj.center_of_mass, palm)
    squeeze = balancing_squeeze(statics, sim.squeeze_cone_fraction, sim.squeeze_torque_fraction)
    model = build_model(analyzer.hand, grasp, obj, evaluation.contacts, friction, sim)
    simulator = Simulator(model, squeeze.torques, sim)
    centre = np.asarray(obj.center_of_mass, dtype=float)
    return tuple(simulator.holds(centre, np.asarray(d), settings.force) for d in HOLD_DIRECTIONS.values())


def hold_settings(preset: str = "egws", **overrides: float | None) -> HoldSettings:
    """The settings of a :data:`HOLD_PRESETS` name with the given fields replaced (``None`` keeps the preset's)."""
    base = HOLD_PRESETS[check_choice(preset, "preset", HOLD_PRESETS)]
    chosen: Mapping[str, float] = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **chosen)
