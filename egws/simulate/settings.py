r"""Every number of the physics check, in one frozen dataclass, each with why it has its value.

The defaults are the settings under which MuJoCo's answer stopped depending on them (timestep, contact softness,
servo gain, armature, object mass and hold time each change the breaking force by about 1 %). Five choices change
the answer by factors and are fixed on purpose:

- **no-slip iterations** (``noslip_iterations = 20``): without them MuJoCo's soft contacts let a held object creep
  under a constant tangential load, and the breaking force falls to a few per cent of the prediction.
- **elliptic cones** (``cone = "elliptic"``): the pyramidal approximation holds 0.19 to 0.97 of the elliptic force,
  depending on how the load lines up with the pyramid's edges; egws's exact (conic) models are Coulomb cones.
- **position servos clamped at the torque limits** (not torque actuators): a constant torque that saturates never
  settles, and constant balanced torques break at 0.21 to 0.93 of the coupled prediction because they cannot
  redistribute; a stiff servo finds the torques the load needs, up to :math:`|\tau_j| \le \tau_{\max,j}`.
- **a slow ramp and a hold** (``load_ramp``, ``hold_time``): a load applied in a few milliseconds overshoots by
  16 to 37 %; the ramp of 0.05 s and the hold of 0.4 s make the check quasi-static.
- **a balancing squeeze**: egws's closed grasp is not in equilibrium under equal joint torques; the servo targets
  hold the preload of :func:`~egws.simulate.squeezing.balancing_squeeze`, whose contact forces sum to zero.

The feed-forward check (the coupled statics' joint torques fed to the hand) has its own controller and break
criterion, because it tests the statics *at the grasp's configuration*:

- **an impedance, not the stiff servo** (``feed_forward_stiffness``): the servo's 300 N*m/rad turns a joint motion
  of 1 mrad into 0.3 N*m, so the fed torques are not the torques exerted once the object moves a fraction of a
  millimetre (the box pinch's push up: the thumb's joints exert half of theirs and the push breaks at 0.88 of
  :math:`s_f`); the hand exerts :math:`\tau(s) + K (q_{rest} - q)` with a weak :math:`K` instead. :math:`K = 0`
  (pure torques) lets the grasp creep, because its sticking contacts leave it a (near-)mechanism.
- **a tighter break** (``feed_forward_break_distance``, ``feed_forward_break_angle``): within 2 mm and 2 degrees the
  object turns into a configuration whose coupled statics are up to 11 % stronger (the cup's rim pushes hold 1.06
  of :math:`s_f`); within 0.5 mm and 0.5 degrees it stays near 3 % (1.03 after a turn of 0.42 degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal

from ..exceptions import InvalidInput

ContactMode = Literal["probe", "geometry"]
CONTACT_MODES: tuple[str, ...] = ("probe", "geometry")

#: What friction the probes have during the feed-forward check: name -> what it is (``feed_forward_friction``).
FEED_FORWARD_FRICTIONS: dict[str, str] = {
    "model": "each probe has its contact's friction in the statics whose torques are fed (the crease margin's "
    "narrower cone near a crease), so that the check tests that statics and nothing else",
    "full": "every probe keeps the analyzer's friction, as in the squeeze runs",
}


#: Settings that take one of a few values: name -> (the values, how the error names them).
_CHOICES: dict[str, tuple[tuple[Any, ...], str]] = {
    "contacts": (CONTACT_MODES, "one of " + ", ".join(CONTACT_MODES)),
    "cone": (("elliptic", "pyramidal"), "'elliptic' or 'pyramidal'"),
    "condim": ((1, 3, 4, 6), "1, 3, 4 or 6"),
    "feed_forward_friction": (tuple(FEED_FORWARD_FRICTIONS), "one of " + ", ".join(FEED_FORWARD_FRICTIONS)),
}

#: Integer settings that may be 0.
_COUNTS = ("noslip_iterations", "max_bracket_steps")

#: Settings not checked as finite positive numbers (checked above, or by their own rule).
_NOT_POSITIVE = (*_CHOICES, *_COUNTS, "feed_forward_stiffness")

#: Settings that are fractions in (0, 1].
_FRACTIONS = ("squeeze_cone_fraction", "squeeze_torque_fraction", "bisection_tolerance")


def _is_number(value: object) -> bool:
    """Whether ``value`` is a finite int or float."""
    return isinstance(value, int | float) and math.isfinite(value)


@dataclass(frozen=True)
class SimSettings:
    r"""Settings of the MuJoCo physics check.

    Attributes
    ----------
    contacts
        ``"probe"``: a sphere of ``probe_radius`` on each egws contact's link, its surface at the contact point,
        and no other hand geometry collides (the model egws evaluates); ``"geometry"``: the URDF's own collision
        geometry (what the real hand would touch).
    probe_radius
        Radius of the probe spheres [m].
    timestep
        Integration step [s] (implicit-fast integrator).
    noslip_iterations
        MuJoCo's no-slip solver iterations (see the module docstring).
    cone
        ``"elliptic"`` (Coulomb cones, as egws's conic models) or ``"pyramidal"`` (for comparison only).
    solver_tolerance
        Constraint solver tolerance.
    solref, solimp
        Contact softness: time constant [s] and damping ratio; impedance (d0, d_width, width [m]).
    condim
        3: point contacts with Coulomb friction and no torsional friction, as in egws.
    kp, kv
        Position-servo stiffness [N*m/rad] and damping [N*m*s/rad]; the force is clamped at the hand's torque limits.
    armature
        Rotor inertia added to every hand joint [kg*m^2].
    object_mass
        Mass of the object [kg] (inertia from the mesh at uniform density). Gravity is off in the model; a gravity
        load is the force :math:`m g` applied like a push.
    squeeze_cone_fraction
        The squeeze keeps every tangential force within this fraction of the friction cone.
    squeeze_torque_fraction
        The squeeze uses at most this fraction of each joint's torque range.
    squeeze_ramp, settle_time
        The squeeze is ramped in over ``squeeze_ramp`` [s], then the grasp settles for ``settle_time`` [s].
    load_ramp, hold_time
        A load is ramped in over ``load_ramp`` [s] and held for ``hold_time`` [s].
    break_distance, break_angle
        The grasp breaks when the object moves ``break_distance`` [m] or turns ``break_angle`` [rad] from where it
        settled.
    feed_forward_stiffness
        Stiffness :math:`K` [N*m/rad] of the feed-forward controller :math:`\tau(s) + K (q_{rest} - q) - k_v \dot q`
        about the settled joints (``>= 0``; 0 is a pure torque source). A joint that moves 5 mrad (0.25 mm at 5 cm)
        changes its torque by 0.05 N*m, against 1.5 N*m under the 300 N*m/rad servo. Measured on the validation
        loads: 5 to 20 hold every load within 5 % of :math:`s_f`; 0 and 2 creep (down to 0.79 and 0.91), 30 and
        more bias the torques (down to 0.93, and 0.88 at the servo's 300); 10 is the middle of that range.
    feed_forward_break_distance, feed_forward_break_angle
        The break criterion of the feed-forward check [m], [rad] (see the module docstring).
    feed_forward_friction
        A key of :data:`FEED_FORWARD_FRICTIONS`: ``"model"`` (default) gives each probe, during the feed-forward
        trials only, the friction its contact has in the statics fed (probe mode; the squeeze runs keep the
        analyzer's friction everywhere). The torques fed are a solution of that statics: probes with more friction
        than it (near a crease, where egws narrows the cone) hold the extrapolated torques past its
        :math:`s^\star`, which tests the margin, not the statics (docs/physics.md). ``"full"`` keeps the
        analyzer's friction.
    bisection_tolerance
        Bisection stops when the bracket of the breaking force is within this fraction of its upper end.
    bracket_factor, max_bracket_steps
        The first guess (the coupled prediction) is multiplied or divided by ``bracket_factor`` at most
        ``max_bracket_steps`` times to bracket the breaking force (1.25 and 16: from 1/35 to 35 times the guess).
    shell_thickness
        Inward thickness [m] of the convex pieces of a non-convex mesh (capped at 0.45 of the local wall thickness).
    piece_radius
        In probe mode only the pieces within this distance [m] of a probe are built (nothing else can touch).
    """

    contacts: ContactMode = "probe"
    probe_radius: float = 0.005
    timestep: float = 2e-4
    noslip_iterations: int = 20
    cone: Literal["elliptic", "pyramidal"] = "elliptic"
    solver_tolerance: float = 1e-10
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    condim: int = 3
    kp: float = 300.0
    kv: float = 1.0
    armature: float = 2e-3
    object_mass: float = 0.1
    squeeze_cone_fraction: float = 0.7
    squeeze_torque_fraction: float = 1.0
    squeeze_ramp: float = 0.05
    settle_time: float = 0.2
    load_ramp: float = 0.05
    hold_time: float = 0.4
    break_distance: float = 2e-3
    break_angle: float = math.radians(2.0)
    feed_forward_stiffness: float = 10.0
    feed_forward_break_distance: float = 5e-4
    feed_forward_break_angle: float = math.radians(0.5)
    feed_forward_friction: str = "model"
    bisection_tolerance: float = 0.01
    bracket_factor: float = 1.25
    max_bracket_steps: int = 16
    shell_thickness: float = 2e-3
    piece_radius: float = 0.03

    def __post_init__(self) -> None:
        for name, (choices, allowed) in _CHOICES.items():
            if getattr(self, name) not in choices:
                raise InvalidInput(f"{name} must be {allowed}, got {getattr(self, name)!r}")
        for name in _COUNTS:
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise InvalidInput(f"{name} must be an integer >= 0, got {value!r}")
        stiffness = self.feed_forward_stiffness
        if not (_is_number(stiffness) and stiffness >= 0):
            raise InvalidInput(f"feed_forward_stiffness must be finite and >= 0, got {stiffness!r}")
        self._check_positive()
        if self.bracket_factor <= 1.0:
            raise InvalidInput(f"bracket_factor must be > 1, got {self.bracket_factor!r}")
        for name in _FRACTIONS:
            if getattr(self, name) > 1.0:
                raise InvalidInput(f"{name} must lie in (0, 1], got {getattr(self, name)!r}")

    def _check_positive(self) -> None:
        """Every other setting (each entry of a tuple) is a finite number > 0."""
        for item in fields(self):
            value = getattr(self, item.name)
            values = value if isinstance(value, tuple) else (value,)
            if item.name not in _NOT_POSITIVE and not all(_is_number(v) and v > 0 for v in values):
                raise InvalidInput(f"{item.name} must be finite and > 0, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {item.name: getattr(self, item.name) for item in fields(self)}
