r"""The physics check of one closed grasp: egws's predictions for each load against MuJoCo's breaking force.

Steps: evaluate the grasp under every force model of :data:`~egws.simulate.loads.FORCE_MODELS` -> choose the loads
-> build the MuJoCo model (:func:`~egws.simulate.model.build_model`) -> settle under the balancing squeeze
(:func:`~egws.simulate.squeezing.balancing_squeeze`) -> for each load bisect the force at which the object moves
``break_distance`` or turns ``break_angle`` (and, with ``feed_forward``, again with the coupled joint torques
:math:`\tau(s)` of :func:`~egws.simulate.statics.coupled_hold` fed forward, under the feed-forward break criterion).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray, frozen
from ..contacts import fully_engaged
from ..exceptions import InvalidInput, SolverFailed
from ._mujoco import SimulationError, require_mujoco
from .loads import PRIMARY, Load, check_selection, facet_load, gravity_load, select_facets
from .model import build_model
from .observed import ContactState, Rebuild, observed_limit, observed_statics
from .predictions import Predictions
from .report import LoadResult, SimulationReport
from .schedule import schedule_limit
from .servo import Bisection, Settled, Simulator, bisect
from .settings import SimSettings
from .squeezing import Squeeze, best_squeeze
from .statics import GraspStatics, Hold, coupled_hold, grasp_statics

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..closing import Grasp
    from ..contacts import Contact

Progress = Callable[[int, int, str], None]


def squeeze(analyzer: GraspAnalyzer, grasp: Grasp, cone_fraction: float = 0.7, torque_fraction: float = 1.0) -> Squeeze:
    r"""The squeeze of a closed grasp: joint torques [N*m] that hold it when nothing pushes.

    Needs no physics engine: :func:`~egws.simulate.squeezing.best_squeeze` on the analyzer's contacts of ``grasp``
    (its friction and palm bound; every contact fully engaged, as a pressed link touches), within
    ``cone_fraction`` of the friction cones and ``torque_fraction`` of the torque limits: the balancing SOCP, or
    the least-violation squeeze when no internal force presses every contact (``Squeeze.kind`` says which).
    ``squeeze(...).joint_torques`` is a command for the hand.

    Raises
    ------
    SimulationError
        The grasp has no contact that can push, or no force presses every contact.
    """
    evaluation = analyzer.evaluate(grasp)
    if not evaluation.contacts:
        raise SimulationError(f"the grasp has no contact that can push ({grasp.reason or 'no contact'})")
    statics = grasp_statics(
        analyzer.hand,
        grasp,
        fully_engaged(evaluation.contacts),
        float(analyzer.friction),
        analyzer.object.center_of_mass,
        float(analyzer.palm_max_force),
    )
    return best_squeeze(statics, cone_fraction, torque_fraction)


def _loads(predictions: Predictions, loads: str | int, gravity: FloatArray | None) -> list[Load]:
    """The chosen facet pushes, then gravity along ``gravity`` (unit, object frame) when given."""
    forces = predictions.selection_forces(loads)
    chosen = [
        facet_load(predictions.object, f, why, forces) for f, why in select_facets(predictions.object, forces, loads)
    ]
    if gravity is not None:
        g = np.asarray(gravity, dtype=float)
        label = "gravity " + ",".join(f"{x:g}" for x in g)
        chosen.append(gravity_load(predictions.object, g, predictions.gravity(g), label))
    return chosen


def _unexpected(
    simulator: Simulator, contacts: tuple[Contact, ...], settings: SimSettings
) -> tuple[tuple[str, float], ...]:
    """Links touching the object at rest (MuJoCo's contacts) or within ``break_distance`` of it, not egws's."""
    known = {c.link for c in contacts}
    best: dict[str, float] = {}
    for link, distance in [*simulator.contacts(), *simulator.near_links(settings.break_distance)]:
        if link not in known:
            best[link] = min(distance, best.get(link, np.inf))
    return tuple(sorted(best.items()))


def _direction(gravity: FloatArray | None) -> FloatArray | None:
    """The unit gravity direction, shape (3,), or None."""
    if gravity is None:
        return None
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) == 0.0:
        raise InvalidInput(f"gravity must be a finite nonzero direction of shape (3,), got {gravity!r}")
    return np.asarray(g / np.linalg.norm(g), dtype=float)


def settling_status(rest: Settled, settings: SimSettings) -> tuple[str, str]:
    """``("settled", "")``, or ``("did not settle", why)`` when settling moved the object past the break criterion."""
    if rest.drift <= settings.break_distance and rest.turn <= settings.break_angle:
        return "settled", ""
    return "did not settle", (
        f"the object drifted {1e3 * rest.drift:.3g} mm and turned {np.degrees(rest.turn):.3g} deg while settling "
        f"(break at {1e3 * settings.break_distance:.3g} mm or {np.degrees(settings.break_angle):.3g} deg)"
    )


def simulate(
    analyzer: GraspAnalyzer,
    grasp: Grasp,
    *,
    loads: str | int = "weakest",
    gravity: FloatArray | None = None,
    feed_forward: bool = False,
    settings: SimSettings | None = None,
    label: str | None = None,
    progress: Progress | None = None,
) -> SimulationReport:
    """Check egws's predictions for a closed grasp against MuJoCo (see the module docstring).

    The report's ``status`` (:data:`~egws.simulate.report.STATUSES`) says what happened: ``"settled"`` (every load
    bisected), ``"did not settle"`` (the object moved past the break criterion under the squeeze: no load is
    simulated) or ``"no squeeze"`` (no force presses every contact: nothing is simulated). A grasp without a
    balancing squeeze is simulated with the least-violation squeeze (``report.squeeze.kind``).

    Parameters
    ----------
    analyzer
        A :class:`egws.GraspAnalyzer` of the hand and object (its friction and palm bound are used).
    grasp
        The closed grasp (``analyzer.close(...)``).
    loads
        ``"weakest"``, ``"faces"``, ``"none"`` or a count K (:func:`~egws.simulate.loads.select_facets`).
    gravity
        A gravity direction (unit, object frame) to ramp as a load too, or ``None``.
    feed_forward
        Also bisect each load with the coupled joint torques fed forward.
    settings
        Simulation settings (default :class:`~egws.simulate.settings.SimSettings`).
    label
        Name of the grasp in the report.
    progress
        Called as ``progress(done, total, label)`` once the grasp has settled (``done = 0``) and after each load.

    Raises
    ------
    SimulationError
        ``mujoco`` is missing, the grasp has no contact, or the model does not compile.
    InvalidInput
        A bad ``loads`` or ``gravity``.
    """
    require_mujoco()
    settings = SimSettings() if settings is None else settings
    check_selection(loads)
    direction = _direction(gravity)
    clock = [time.perf_counter()]
    predictions = Predictions(analyzer, grasp)
    if not predictions.contacts:
        raise SimulationError(f"the grasp has no contact that can push ({grasp.reason or 'no contact'})")
    chosen = _loads(predictions, loads, direction)
    statics = grasp_statics(
        predictions.hand,
        grasp,
        predictions.contacts,
        predictions.friction,
        predictions.object.center_of_mass,
        predictions.palm_max_force,
    )
    source = predictions.object.source
    name = label or f"{source.stem if source is not None else 'object'} {grasp.preshape}"
    contacts = tuple((str(c.link), _triple(c.position)) for c in predictions.contacts)
    touching = _touching_statics(predictions, grasp, statics)
    every = (statics, touching, _simulated_statics(predictions, grasp, statics))
    try:
        squeeze = best_squeeze(touching, settings.squeeze_cone_fraction, settings.squeeze_torque_fraction)
    except SimulationError as exn:
        rows = tuple(LoadResult(load, None, None, *_scales(every, load)) for load in chosen)
        return SimulationReport.unmeasured(name, settings, contacts, rows, str(exn))
    clock.append(time.perf_counter())
    sim = build_model(predictions.hand, grasp, predictions.object, predictions.contacts, predictions.friction, settings)
    simulator = Simulator(sim, squeeze.torques, settings)
    clock.append(time.perf_counter())
    rest = simulator.settled
    clock.append(time.perf_counter())
    status, reason = settling_status(rest, settings)
    results = []
    if progress is not None:
        progress(0, len(chosen), "settled" if status == "settled" else status)

    def rebuild(state: ContactState) -> GraspStatics:
        return observed_statics(predictions.hand, grasp, touching, state, predictions.palm_max_force)

    for k, load in enumerate(chosen):
        results.append(_run_load(simulator, every, squeeze, load, feed_forward, settings, rebuild))
        if progress is not None:
            progress(k + 1, len(chosen), load.label)
    clock.append(time.perf_counter())
    return SimulationReport(
        label=name,
        settings=settings,
        squeeze=squeeze,
        drift=rest.drift,
        turn=rest.turn,
        servo_torques=frozen(rest.torques),
        contacts=contacts,
        unexpected=_unexpected(simulator, predictions.contacts, settings),
        loads=tuple(results),
        timings=dict(zip(("predict", "model", "settle", "loads"), np.diff(clock).tolist(), strict=True))
        | {"total": clock[-1] - clock[0]},
        status=status,
        reason=reason,
    )


def _triple(point: FloatArray) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in point)
    return x, y, z


def _restated(predictions: Predictions, grasp: Grasp, contacts: list[Contact]) -> GraspStatics:
    """:func:`~egws.simulate.statics.grasp_statics` of ``contacts`` with the predictions' hand, object and palm."""
    return grasp_statics(
        predictions.hand,
        grasp,
        contacts,
        predictions.friction,
        predictions.object.center_of_mass,
        predictions.palm_max_force,
    )


def _touching_statics(predictions: Predictions, grasp: Grasp, statics: GraspStatics) -> GraspStatics:
    r"""The statics of egws's contacts, every one fully engaged: the squeeze's and the feed-forward's.

    A probe touches the object at its contact whatever the contact's engagement :math:`w_i`
    (:mod:`egws.closing.engagement`), so torques solved with egws's cost :math:`f_i / w_i` of a fading contact
    would press it :math:`1 / w_i` times harder in MuJoCo than solved for: the squeeze would not balance, and the
    fed torques would not make the forces whose :math:`s^\star` they are compared with. Everything else is egws's
    (the crease margin's narrower friction included): the feed-forward check tests egws's statics on the contacts
    as they touch (``LoadResult.fed_statics``; ``statics`` itself when no contact fades).
    """
    if all(c.engagement == 1.0 for c in predictions.contacts):
        return statics
    return _restated(predictions, grasp, fully_engaged(predictions.contacts))


def _simulated_statics(predictions: Predictions, grasp: Grasp, statics: GraspStatics) -> GraspStatics:
    r"""The statics of egws's contacts as MuJoCo simulates them: full friction and full engagement on every one.

    The coupled model narrows the friction of a contact near a crease (:mod:`egws.creases`), a margin for the
    normals the contact may have there; MuJoCo's probes have the full friction :math:`\mu` and touch. The report
    gives these statics' :math:`s^\star` (``LoadResult.simulated_statics``) beside egws's, to tell the loads the
    margin binds (``statics`` itself is returned when no contact is narrowed or fading).
    """
    if all(c.friction >= predictions.friction and c.engagement == 1.0 for c in predictions.contacts):
        return statics
    return _restated(predictions, grasp, fully_engaged(predictions.contacts, predictions.friction))


def _holds(every: tuple[GraspStatics, GraspStatics, GraspStatics], load: Load) -> tuple[Hold, Hold, Hold]:
    """The :class:`Hold` of ``load`` under egws's, the fed and the simulated statics (one solve per distinct one)."""
    solved: dict[int, Hold] = {}
    for statics in every:
        if id(statics) not in solved:
            solved[id(statics)] = coupled_hold(statics, load.wrench)
    model, fed, simulated = (solved[id(statics)] for statics in every)
    return model, fed, simulated


def _scales(every: tuple[GraspStatics, GraspStatics, GraspStatics], load: Load) -> tuple[float, float, float]:
    """``(statics, simulated_statics, fed_statics)`` [N] of :class:`LoadResult`: the scales of :func:`_holds`."""
    model, fed, simulated = _holds(every, load)
    return model.scale, simulated.scale, fed.scale


def _run_load(
    simulator: Simulator,
    statics: tuple[GraspStatics, GraspStatics, GraspStatics],
    squeeze: Squeeze,
    load: Load,
    feed_forward: bool,
    settings: SimSettings,
    rebuild: Rebuild | None = None,
) -> LoadResult:
    r"""One load: its coupled statics, and (once the grasp has settled) its breaking force, bisected.

    ``statics`` are egws's (the prediction's), those of its contacts fully engaged (:func:`_touching_statics`,
    whose torques the feed-forward check feeds) and those with the full friction too (:func:`_simulated_statics`,
    whose :math:`s^\star` is only reported). With ``rebuild`` (the statics of MuJoCo's contacts,
    :func:`~egws.simulate.observed.observed_statics`) the feed-forward's largest held load is run once more and
    its contacts read (:func:`_observed`).
    """
    model, fed, simulated = _holds(statics, load)
    scales = (model.scale, simulated.scale, fed.scale)
    if settling_status(simulator.settled, settings)[0] != "settled":
        return LoadResult(load, None, None, *scales)
    guess = load.predicted.get(PRIMARY, float("nan"))
    if not (np.isfinite(guess) and guess > 0.0):
        guess = model.scale if np.isfinite(model.scale) and model.scale > 0.0 else 1.0

    def plain(force: float) -> bool:
        return simulator.holds(load.point, load.direction, force)

    measured = bisect(plain, guess, settings.bisection_tolerance, settings.max_bracket_steps, settings.bracket_factor)
    if not feed_forward:
        return LoadResult(load, measured, None, *scales)
    _, engaged, full_friction = statics
    forward, state = _feed_forward(simulator, fed, squeeze, load, settings, engaged)
    trial = engaged if settings.feed_forward_friction == "model" and simulator.sim.probes else full_friction
    limit, turn, lost = _observed(state, engaged, rebuild, squeeze, fed, load, forward)
    schedule = fed_schedule(trial, fed, squeeze, load, settings)
    return LoadResult(
        load, measured, forward, *scales, *schedule, observed_limit=limit, observed_turn=turn, observed_lost=lost
    )


def _observed(
    state: ContactState | None,
    engaged: GraspStatics,
    rebuild: Rebuild | None,
    squeeze: Squeeze,
    hold: Hold,
    load: Load,
    forward: Bisection | None,
) -> tuple[float, float, tuple[int, ...]]:
    r"""``(observed_limit, observed_turn, observed_lost)`` of :class:`LoadResult` from MuJoCo's contacts ``state``.

    At the feed-forward's largest held load: the largest load rigid statics on those contacts balances along the
    fed schedule (:func:`~egws.simulate.observed.observed_limit`) [N], the largest turn of a contact's normal
    from egws's [rad], and the egws contacts none of whose probe's rows touch. ``(nan, nan, ())`` without them.
    """
    if state is None or rebuild is None or forward is None or not len(state.probes):
        return float("nan"), float("nan"), ()
    limit = observed_limit(rebuild(state), state, squeeze, hold, forward.low, load.wrench)
    lost = tuple(sorted(set(range(len(engaged.contacts))) - {int(i) for i in state.probes}))
    return limit, float(np.max(state.turns(engaged))), lost


def fed_schedule(
    simulated: GraspStatics, hold: Hold, squeeze: Squeeze, load: Load, settings: SimSettings
) -> tuple[float, float]:
    r"""What rigid statics says the contacts as simulated hold under the fed torques (:mod:`~egws.simulate.schedule`).

    :func:`~egws.simulate.schedule.schedule_limit` of the schedule from the squeeze to ``hold``'s torques on the
    ``simulated`` statics (the contacts of the feed-forward trials, every one engaged: the fed statics' friction
    with ``feed_forward_friction="model"``, the full friction with ``"full"``): exactly, and with the slack
    :math:`\varepsilon = K \theta_b` [N*m] the check's impedance adds at a joint deflected by the feed-forward break
    angle (:math:`K` = ``feed_forward_stiffness``, :math:`\theta_b` = ``feed_forward_break_angle``; the joints
    move about as much as the object turns before the break, 1 to 8 mrad on the planner's grasps). Without the
    palm's structural cap: the simulated palm is welded to the world and takes any force. ``nan`` when
    ``hold`` has no positive finite scale or the solver fails.
    """
    if not (np.isfinite(hold.scale) and hold.scale > 0.0):
        return float("nan"), float("nan")
    slack = settings.feed_forward_stiffness * settings.feed_forward_break_angle
    try:
        exact = schedule_limit(simulated, squeeze.torques, hold.torques, hold.scale, load.wrench, caps=False)
        loose = schedule_limit(
            simulated, squeeze.torques, hold.torques, hold.scale, load.wrench, slack=slack, caps=False
        )
    except SolverFailed:
        return float("nan"), float("nan")
    return exact, loose


def _feed_forward(
    simulator: Simulator, hold: Hold, squeeze: Squeeze, load: Load, settings: SimSettings, fed: GraspStatics
) -> tuple[Bisection | None, ContactState | None]:
    r"""The breaking force with the coupled torques :math:`\tau(s)` fed forward, bracketed from :math:`s^\star`.

    ``hold`` is the statics ``fed``'s; with ``settings.feed_forward_friction == "model"`` each probe has its
    contact's friction in ``fed`` during these trials (:meth:`~egws.simulate.servo.Simulator.set_probe_friction`).
    Also MuJoCo's contacts at the end of the largest load that held (one more trial; probe mode), or ``None``.
    ``(None, None)`` when :math:`s^\star` is not a positive finite force.
    """
    if not (np.isfinite(hold.scale) and hold.scale > 0.0):
        return None, None

    def forward(force: float, observe: bool = False) -> bool:
        return simulator.holds(load.point, load.direction, force, hold.feed_forward(squeeze, force), observe)

    if settings.feed_forward_friction == "model":
        simulator.set_probe_friction(fed.friction)
    try:
        found = bisect(
            forward, hold.scale, settings.bisection_tolerance, settings.max_bracket_steps, settings.bracket_factor
        )
        held = found.low > 0.0 and np.isfinite(found.high) and bool(simulator.sim.probes)
        state = simulator.observed if held and forward(found.low, observe=True) else None
        return found, state
    finally:
        simulator.set_probe_friction(None)
