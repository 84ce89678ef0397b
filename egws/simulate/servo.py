r"""Running the grasp in MuJoCo: settle under the squeeze, then hold a ramped load and watch the object.

The servo of joint :math:`j` commands :math:`\tau_j = \mathrm{clamp}(k_p (u_j - q_j) - k_v \dot q_j,\
\tau_{\min,j}, \tau_{\max,j})`. Its target starts at :math:`u = q + \tau_0 / k_p` (the grasp configuration plus the
squeeze :math:`\tau_0`), ramped in; while the grasp settles the targets are corrected so that the servos exert
:math:`\tau_0` where the hand comes to rest. A load of magnitude :math:`s` [N] is the force :math:`s\, d` at a point
of the object (a facet's centroid moving with the object, or the centre of mass) ramped over ``load_ramp`` and held
for ``hold_time``. The grasp breaks when the object's centre of mass moves ``break_distance`` or the object turns
``break_angle`` from where it settled.

With a feed-forward the hand is an impedance about the settled joints :math:`q_{rest}` instead: every step the
target is set to :math:`u = q + (\tau(t) + K (q_{rest} - q)) / k_p`, so that the servo exerts
:math:`\tau(t) + K (q_{rest} - q) - k_v \dot q` (clamped at the limits), with
:math:`\tau(t) = \tau_0 + r(t)\,(\tau(s) - \tau_0)` as the load ramps (:math:`0 \le r \le 1`) and the weak
:math:`K` = ``feed_forward_stiffness``; it breaks at ``feed_forward_break_distance`` or ``feed_forward_break_angle``
(see :mod:`~egws.simulate.settings` for why both differ from the servo's).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput
from ._mujoco import require_mujoco
from .model import SimModel
from .observed import ContactState
from .settings import SimSettings

#: Corrections of the servo targets while the grasp settles, spread over the second half of ``settle_time``.
SETTLE_CORRECTIONS = 4

#: The break criterion is checked every this many steps (1 ms at the default step; the object moves smoothly).
BREAK_CHECK = 5


@dataclass(frozen=True)
class Settled:
    """The grasp at rest under the squeeze.

    Attributes
    ----------
    state
        MuJoCo's full physics state, to restart every load from.
    ctrl
        Servo targets [rad], shape (nu,).
    position
        Centre of mass of the object [m], shape (3,).
    quaternion
        Orientation of the object (w, x, y, z).
    joints
        Joint positions at rest [rad], in the hand's joint order, shape (nv,).
    drift
        How far the centre of mass moved while settling [m].
    turn
        How far the object turned while settling [rad].
    torques
        Servo torques at rest [N*m], in the hand's joint order.
    """

    state: FloatArray
    ctrl: FloatArray
    position: FloatArray
    quaternion: FloatArray
    joints: FloatArray
    drift: float
    turn: float
    torques: FloatArray


def rotation_angle(q1: FloatArray, q2: FloatArray) -> float:
    r"""Angle [rad] between two orientations, :math:`2 \arccos |\langle q_1, q_2 \rangle|`."""
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(q1, q2))))))


class Simulator:
    r"""One grasp model with its data, settled once and restarted for every trial load.

    Parameters
    ----------
    sim
        The compiled model.
    squeeze_torques
        The squeeze :math:`\tau_0` [N*m], in the hand's joint order.
    settings
        The simulation settings.
    """

    def __init__(self, sim: SimModel, squeeze_torques: FloatArray, settings: SimSettings) -> None:
        self._mj = require_mujoco()
        self.sim = sim
        self.settings = settings
        self.squeeze = np.asarray(squeeze_torques, dtype=float)
        self.data = self._mj.MjData(sim.model)
        self._spec = self._mj.mjtState.mjSTATE_INTEGRATION
        self._settled: Settled | None = None
        self._probe_friction: FloatArray | None = None
        #: The probes' contacts at the last unbroken check of the last trial run with ``observe=True``.
        self.observed: ContactState | None = None

    @property
    def settled(self) -> Settled:
        """The grasp at rest (settled on first use)."""
        if self._settled is None:
            self._settled = self._settle()
        return self._settled

    def set_probe_friction(self, friction: FloatArray | None) -> None:
        """Give each probe the friction coefficient ``friction[i]`` for the trials from now on.

        ``friction`` has the contacts' order, shape (k,); ``None`` restores the analyzer's. Probe mode only (a no-op
        without probes; the probes take priority over the object, :data:`~egws.simulate.model.PROBE_PRIORITY`).
        The grasp settles under the analyzer's friction first; a probe's friction acts in the trials only.

        Raises
        ------
        InvalidInput
            ``friction`` is not one coefficient per probe.
        """
        probes = np.asarray(self.sim.probes, dtype=int)
        if not probes.size:
            return
        if self._probe_friction is None:
            self._probe_friction = np.asarray(self.sim.model.geom_friction[probes, 0], dtype=float).copy()
        self.settled  # noqa: B018 (settle under the analyzer's friction first)
        values = self._probe_friction if friction is None else np.asarray(friction, dtype=float)
        if values.shape != probes.shape:
            raise InvalidInput(f"friction must have shape {probes.shape}, got {values.shape}")
        self.sim.model.geom_friction[probes, 0] = values

    def _servo_torques(self) -> FloatArray:
        return np.asarray(self.data.actuator_force[self.sim.actuators], dtype=float).copy()

    def _settle(self) -> Settled:
        mj, m, d, s = self._mj, self.sim.model, self.data, self.settings
        mj.mj_resetData(m, d)
        d.qpos[self.sim.qpos] = self.sim.q
        mj.mj_forward(m, d)
        start = d.xipos[self.sim.object_body].copy()
        start_quat = d.xquat[self.sim.object_body].copy()
        target = self.sim.q + self.squeeze / s.kp
        ramp_steps = max(1, round(s.squeeze_ramp / s.timestep))
        for k in range(ramp_steps):
            d.ctrl[self.sim.actuators] = self.sim.q + (k + 1) / ramp_steps * (target - self.sim.q)
            mj.mj_step(m, d)
        settle_steps = max(1, round(s.settle_time / s.timestep))
        corrections = set(np.linspace(settle_steps // 2, settle_steps - 1, SETTLE_CORRECTIONS, dtype=int).tolist())
        for k in range(settle_steps):
            mj.mj_step(m, d)
            if k in corrections:  # make the servos exert the squeeze where the hand rests
                d.ctrl[self.sim.actuators] += (self.squeeze - self._servo_torques()) / s.kp
        state = np.zeros(mj.mj_stateSize(m, self._spec))
        mj.mj_getState(m, d, state, self._spec)
        position = d.xipos[self.sim.object_body].copy()
        quaternion = d.xquat[self.sim.object_body].copy()
        return Settled(
            state=state,
            ctrl=d.ctrl.copy(),
            position=position,
            quaternion=quaternion,
            joints=d.qpos[self.sim.qpos].copy(),
            drift=float(np.linalg.norm(position - start)),
            turn=rotation_angle(quaternion, start_quat),
            torques=self._servo_torques(),
        )

    def holds(
        self,
        point: FloatArray,
        direction: FloatArray,
        magnitude: float,
        feed_forward: FloatArray | None = None,
        observe: bool = False,
    ) -> bool:
        r"""Whether the grasp holds the force ``magnitude * direction`` [N] at ``point`` (object frame) [m].

        Parameters
        ----------
        point
            Where the force acts, in the object's own frame [m], shape (3,).
        direction
            Unit direction of the force in the world, shape (3,).
        magnitude
            Force [N].
        feed_forward
            Joint torques :math:`\tau(s)` [N*m] the hand exerts once the load has ramped in (the impedance of the
            module docstring, with the feed-forward break criterion), or ``None`` (the servos hold their targets).
        observe
            Keep the probes' contacts at the trial's last check that had not broken (within 1 ms of the end of the
            hold when it holds) in :attr:`observed` (:meth:`contact_state`).
        """
        mj, m, d, s = self._mj, self.sim.model, self.data, self.settings
        rest = self._restart()
        body, actuators, qpos = self.sim.object_body, self.sim.actuators, self.sim.qpos
        force = magnitude * np.asarray(direction, dtype=float)
        fed = feed_forward is not None
        change = np.asarray(feed_forward, dtype=float) - self.squeeze if fed else None
        limit = (
            (s.feed_forward_break_distance, s.feed_forward_break_angle) if fed else (s.break_distance, s.break_angle)
        )
        ramp_steps = max(1, round(s.load_ramp / s.timestep))
        total = ramp_steps + max(1, round(s.hold_time / s.timestep))
        point = np.asarray(point, dtype=float)
        xfrc, xpos, xmat, xipos = d.xfrc_applied[body], d.xpos[body], d.xmat[body], d.xipos[body]
        last = np.zeros(mj.mj_stateSize(m, self._spec)) if observe else None  # the last unbroken check's state
        kept = False  # whether ``last`` holds a state of this trial
        for k in range(total):
            r = min(1.0, (k + 1) / ramp_steps)
            fx, fy, fz = r * force
            R = xmat.reshape(3, 3)
            ax, ay, az = xpos + R @ point - xipos  # lever arm from the centre of mass
            xfrc[:] = (fx, fy, fz, ay * fz - az * fy, az * fx - ax * fz, ax * fy - ay * fx)
            if change is not None:  # the impedance: tau(t) + K (q_rest - q), whatever the joints do
                q = d.qpos[qpos]
                torque = self.squeeze + r * change + s.feed_forward_stiffness * (rest.joints - q)
                d.ctrl[actuators] = q + torque / s.kp
            mj.mj_step(m, d)
            if k % BREAK_CHECK == 0:
                if self._broken(rest, *limit):
                    return self._observed(False, last if kept else None, observe)
                if last is not None:
                    mj.mj_getState(m, d, last, self._spec)
                    kept = True
        return self._observed(not self._broken(rest, *limit), last if kept else None, observe)

    def _restart(self) -> Settled:
        """Put the data back at the settled state (and its servo targets); the settled grasp."""
        rest = self.settled
        self._mj.mj_setState(self.sim.model, self.data, rest.state, self._spec)
        self.data.ctrl[:] = rest.ctrl
        self._mj.mj_forward(self.sim.model, self.data)
        return rest

    def _observed(self, held: bool, state: FloatArray | None, observe: bool) -> bool:
        """``held``; with ``observe``, :meth:`contact_state` of ``state`` kept in :attr:`observed` first."""
        if observe:
            self.observed = None if state is None else self.contact_state(state)
        return held

    def contact_state(self, state: FloatArray | None = None) -> ContactState:
        r"""The probes' contacts with the object (``mj_contactForce``) at ``state`` (default: the data's now).

        Points, inward normals and the forces on the object are in the object's own frame:
        :math:`R^T (x - x_O)` and :math:`R^T v` with the object body's pose :math:`(x_O, R)`. Probe mode (no rows
        without probes).
        """
        mj, m, d = self._mj, self.sim.model, self.data
        if state is not None:
            mj.mj_setState(m, d, state, self._spec)
            mj.mj_forward(m, d)
        body = self.sim.object_body
        R, origin = d.xmat[body].reshape(3, 3).copy(), d.xpos[body].copy()
        probe_of = {g: i for i, g in enumerate(self.sim.probes)}
        rows: list[tuple[int, FloatArray, FloatArray, FloatArray]] = []
        wrench = np.zeros(6)
        for j in range(d.ncon):
            contact = d.contact[j]
            # MuJoCo's frame normal points from geom1 to geom2, and its force acts on geom2 along the frame
            sign = 1.0 if contact.geom1 in probe_of else -1.0
            probe = probe_of.get(contact.geom1 if sign > 0 else contact.geom2)
            if probe is None:
                continue
            mj.mj_contactForce(m, d, j, wrench)
            frame = contact.frame.reshape(3, 3)
            rows.append(
                (probe, R.T @ (contact.pos - origin), sign * (R.T @ frame[0]), sign * (R.T @ (frame.T @ wrench[:3])))
            )
        probes, points, normals, forces = zip(*rows, strict=True) if rows else ((), (), (), ())
        return ContactState(
            probes=np.array(probes, dtype=int),
            positions=np.array(points, dtype=float).reshape(-1, 3),
            normals=np.array(normals, dtype=float).reshape(-1, 3),
            forces=np.array(forces, dtype=float).reshape(-1, 3),
            joints=d.qpos[self.sim.qpos].copy(),
            torques=self._servo_torques(),
        )

    def _broken(self, rest: Settled, distance: float, angle: float) -> bool:
        d, body = self.data, self.sim.object_body
        moved = float(np.linalg.norm(d.xipos[body] - rest.position))
        return moved > distance or rotation_angle(d.xquat[body], rest.quaternion) > angle

    def contacts(self) -> list[tuple[str, float]]:
        """Hand links touching the object at rest: (link, distance [m]) from MuJoCo's contact list."""
        d, m = self.data, self.sim.model
        self._mj.mj_setState(m, d, self.settled.state, self._spec)
        self._mj.mj_forward(m, d)
        found = []
        for c in d.contact[: d.ncon]:
            for geom, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if geom in self.sim.link_geoms and other in self.sim.object_geoms:
                    found.append((self.sim.link_geoms[geom], float(c.dist)))
        return found

    def near_links(self, within: float) -> list[tuple[str, float]]:
        """Hand links whose collision geometry comes within ``within`` [m] of the object at rest."""
        mj, d, m = self._mj, self.data, self.sim.model
        mj.mj_setState(m, d, self.settled.state, self._spec)
        mj.mj_forward(m, d)
        found: dict[str, float] = {}
        probes = set(self.sim.probes)
        for geom, link in self.sim.link_geoms.items():
            if geom in probes:
                continue
            for piece in self.sim.object_geoms:
                distance = float(mj.mj_geomDistance(m, d, geom, piece, within, None))
                if distance < within:
                    found[link] = min(distance, found.get(link, within))
        return sorted(found.items())


Trial = Callable[[float], bool]


@dataclass(frozen=True)
class Bisection:
    """The force at which a load breaks the grasp, bracketed.

    Attributes
    ----------
    force
        Midpoint of the bracket [N]; ``inf`` when the largest force tried still held, 0 when the smallest broke.
    low, high
        The largest force that held and the smallest that broke [N].
    trials
        Simulated trials.
    """

    force: float
    low: float
    high: float
    trials: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (``inf`` as ``None``)."""
        return {"force": _finite(self.force), "low": self.low, "high": _finite(self.high), "trials": self.trials}


def _finite(value: float) -> float | None:
    """The value, or None when it is infinite."""
    return value if np.isfinite(value) else None


def bisect(trial: Trial, guess: float, tolerance: float, max_steps: int, factor: float = 1.25) -> Bisection:
    r"""Bracket the breaking force from ``guess`` [N] by steps of ``factor`` up or down, then bisect to ``tolerance``.

    Stops when :math:`(s_{hi} - s_{lo}) \le` ``tolerance`` :math:`s_{hi}`.
    """
    count = 0

    def run(force: float) -> bool:
        nonlocal count
        count += 1
        return trial(force)

    low, high = 0.0, np.inf
    force = guess
    for _ in range(max_steps + 1):
        if run(force):
            low = force
            if np.isfinite(high):
                break
            force *= factor
        else:
            high = force
            if low > 0.0:
                break
            force /= factor
    if not np.isfinite(high):
        return Bisection(np.inf, low, high, count)
    if low == 0.0:
        return Bisection(0.0, 0.0, high, count)
    while high - low > tolerance * high:
        middle = 0.5 * (low + high)
        if run(middle):
            low = middle
        else:
            high = middle
    return Bisection(0.5 * (low + high), low, high, count)
