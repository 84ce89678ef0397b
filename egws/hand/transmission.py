r"""Motors driving several joints: a hand's transmission, and the coupled force model's limits on motor torques.

A transmission :math:`T \in \mathbb{R}^{n_v \times m}` maps motor angles :math:`\theta` to joint angles,
:math:`q = T \theta`; by virtual work the motor torques balancing joint torques :math:`\tau` [N*m] are

.. math:: \mu = T^T \tau, \qquad \tau = \sum_i J_i^T f_i ,

so the motor limits :math:`\mu_{\min} \le \mu \le \mu_{\max}` are linear in the contact forces: with each force in
its contact frame, :math:`f_i = f_{n,i} n_i + f_{1,i} t_{1,i} + f_{2,i} t_{2,i}`, motor :math:`k`'s row is
:math:`\sum_i \bigl((T^T J_i^T n_i)_k f_{n,i} + (T^T J_i^T t_{1,i})_k f_{1,i} + (T^T J_i^T t_{2,i})_k f_{2,i}\bigr)`
(:func:`motor_limits`, a :class:`~egws.limits.ForceLimits` for the exact-cone backends). The joint torques outside
the range of :math:`T` are carried by the drive train (the BH8's worm gears do not back-drive), not by a motor.

The Barrett BH8 (:func:`barrett_transmission`) has four motors for its eight joints: the spread motor turns
``f1_spread`` and ``f2_spread`` together (equal joint values; the URDF's opposite axes make the fingers spread in
opposite senses), and each finger's motor turns its proximal joint and, through the TorqueSwitch, its distal joint
at :data:`~egws.hand.barrett.BARRETT_DISTAL_RATIO` (1/3) of the proximal angle:

.. math::

    \mu_{\mathrm{spread}} = \tau_{f1,\mathrm{spread}} + \tau_{f2,\mathrm{spread}}, \qquad
    \mu_k = \tau_{k,\mathrm{proximal}} + \tfrac13 \tau_{k,\mathrm{distal}} \quad (k = f1, f2, f3).

Motor torques are given at the joints' side of the gears [N*m], like the joint limits.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..arrays import FloatArray, frozen
from ..exceptions import InvalidHand, InvalidInput
from ..limits import PALM_MAX_FORCE, ContactKinematics, ForceLimits, coupled_limits
from .barrett import BARRETT_DISTAL_RATIO, BARRETT_TORQUE_LIMIT
from .model import Hand

__all__ = [
    "TORQUE_MODELS",
    "TRANSMISSIONS",
    "Transmission",
    "barrett_transmission",
    "hand_transmission",
    "identity_transmission",
    "joint_torque_limits",
    "motor_limits",
    "motor_torque_limits",
]


@dataclass(frozen=True)
class Transmission:
    r"""Motors of a hand: :math:`q = T \theta`, motor torques :math:`\mu = T^T \tau` and their limits.

    Attributes
    ----------
    joints
        The hand's joint names, in torque (``v``) order: the rows of ``matrix``.
    motors
        Motor names: the columns.
    matrix
        :math:`T`, shape (n_v, m): joint angle per motor angle [-]; every motor drives at least one joint.
    lower, upper
        Motor torque limits [N*m], shape (m,) each, :math:`\mu_{\min} < 0 < \mu_{\max}`.
    """

    joints: tuple[str, ...]
    motors: tuple[str, ...]
    matrix: FloatArray
    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        T = np.asarray(self.matrix, dtype=float)
        shape = (len(self.joints), len(self.motors))
        if T.shape != shape:
            raise InvalidInput(f"the transmission matrix must have shape {shape} (joints, motors), got {T.shape}")
        if not np.all(np.isfinite(T)):
            raise InvalidInput("the transmission matrix must be finite")
        idle = [m for m, column in zip(self.motors, T.T, strict=True) if not np.any(column)]
        if idle:
            raise InvalidInput(f"motors {', '.join(idle)} drive no joint")
        for name in ("lower", "upper"):
            if np.shape(getattr(self, name)) != (len(self.motors),):
                raise InvalidInput(f"{name} must have one limit per motor, shape ({len(self.motors)},)")
        if not (np.all(np.asarray(self.lower) < 0.0) and np.all(np.asarray(self.upper) > 0.0)):
            raise InvalidInput("motor torque limits must admit zero torque strictly (lower < 0 < upper) [N*m]")
        object.__setattr__(self, "matrix", frozen(T))
        for name in ("lower", "upper"):
            object.__setattr__(self, name, frozen(np.asarray(getattr(self, name), dtype=float)))

    def motor_torques(self, tau: FloatArray | Sequence[float]) -> FloatArray:
        r"""Motor torques :math:`\mu = T^T \tau` [N*m] of joint torques ``tau`` (n_v,) [N*m], shape (m,)."""
        return np.asarray(self.matrix).T @ np.asarray(tau, dtype=float)

    def with_limits(self, limit: float | Sequence[float]) -> Transmission:
        """The same motors with limits :math:`[-x, x]` [N*m] (one value for every motor, or one per motor)."""
        x = np.broadcast_to(np.asarray(limit, dtype=float), (len(self.motors),))
        return Transmission(self.joints, self.motors, self.matrix, -x, x.copy())


def motor_limits(
    kinematics: Sequence[ContactKinematics],
    transmission: Transmission,
    palm_max_force: float = PALM_MAX_FORCE,
) -> ForceLimits:
    r"""The motor torque limits of a transmission as limits on the contact forces (see the module docstring).

    Row :math:`k` is motor :math:`k`'s torque :math:`(T^T \sum_i J_i^T f_i)_k`, between its limits; motors that
    drive none of the contacts' joints are left out. Contacts with no joint (the palm) get the structural row
    :math:`f_{n,i} \le` ``palm_max_force``, as in :func:`~egws.limits.coupled_limits`.

    Parameters
    ----------
    kinematics
        One entry per contact, in the contacts' order (Jacobians for their fingers' joints, contact frames).
    transmission
        The hand's transmission, rows in the hand's torque (``v``) order.
    palm_max_force
        Normal-force bound of palm contacts [N].

    Returns
    -------
    ForceLimits
        Rows: the loaded motors, then one per palm contact.
    """
    T = np.asarray(transmission.matrix)
    k, nv = len(kinematics), T.shape[0]
    per_contact = np.zeros((3, k, nv))  # joint torque per unit f_n, f_1, f_2 of each contact
    for i, kin in enumerate(kinematics):
        cols = list(kin.v_indices)
        if cols and max(cols) >= nv:
            raise InvalidInput(f"contact {i} loads joint {max(cols)}, but the transmission has {nv} joints")
        for axis, direction in enumerate((kin.normal, kin.tangent1, kin.tangent2)):
            per_contact[axis, i, cols] = np.asarray(kin.jacobian).T @ direction
    motors = per_contact @ T  # (3, k, m)
    loaded = np.flatnonzero(np.any(motors != 0.0, axis=(0, 1)))
    palm = [i for i, kin in enumerate(kinematics) if not kin.v_indices]
    structural = np.zeros((k, len(palm)))
    structural[palm, np.arange(len(palm))] = 1.0
    normal = np.hstack([motors[0][:, loaded], structural])
    tangent1, tangent2 = (np.hstack([m[:, loaded], np.zeros((k, len(palm)))]) for m in motors[1:])
    lower = np.concatenate([np.asarray(transmission.lower)[loaded], np.full(len(palm), -np.inf)])
    upper = np.concatenate([np.asarray(transmission.upper)[loaded], np.full(len(palm), float(palm_max_force))])
    return ForceLimits(normal, tangent1, tangent2, lower, upper)


def identity_transmission(hand: Hand) -> Transmission:
    """One motor per joint with the joint's own limits: :func:`motor_limits` is then the joint-torque model."""
    return Transmission(hand.joint_names, hand.joint_names, np.eye(len(hand.joint_names)), hand.tau_min, hand.tau_max)


def barrett_transmission(hand: Hand, motor_limit: float = BARRETT_TORQUE_LIMIT) -> Transmission:
    r"""The BH8's four motors (``spread``, ``f1``, ``f2``, ``f3``) on a hand with the Barrett joint names.

    Parameters
    ----------
    hand
        A hand with joints ``f1_spread``, ``f1_proximal``, ``f1_distal``, ``f2_spread``, ..., ``f3_distal``.
    motor_limit
        Every motor's torque limit [N*m] at the joints' side: default the paper's joint limit, 1 N*m, moved onto
        the motors (Barrett publishes no motor torque).

    Raises
    ------
    InvalidHand
        The hand lacks a Barrett joint.
    """
    names = hand.joint_names
    columns = {
        "spread": {"f1_spread": 1.0, "f2_spread": 1.0},
        **{f"f{k}": {f"f{k}_proximal": 1.0, f"f{k}_distal": BARRETT_DISTAL_RATIO} for k in (1, 2, 3)},
    }
    missing = [j for column in columns.values() for j in column if j not in names]
    if missing:
        raise InvalidHand(f"hand {hand.name!r} is not a Barrett BH8: it lacks the joints {', '.join(missing)}")
    T = np.zeros((len(names), len(columns)))
    for m, column in enumerate(columns.values()):
        for joint, ratio in column.items():
            T[names.index(joint), m] = ratio
    x = np.full(len(columns), float(motor_limit))
    return Transmission(names, tuple(columns), T, -x, x)


#: Transmissions of the hands that have one, by hand name (:attr:`egws.hand.Hand.name`).
TRANSMISSIONS: dict[str, Callable[[Hand], Transmission]] = {"barrett_bh8": barrett_transmission}


def hand_transmission(hand: Hand) -> Transmission:
    """The transmission of a hand named in :data:`TRANSMISSIONS`.

    Raises
    ------
    InvalidInput
        The hand has no known transmission (the message lists the hands that have one).
    """
    make = TRANSMISSIONS.get(hand.name)
    if make is None:
        raise InvalidInput(
            f"hand {hand.name!r} has no motor transmission (torque model 'motors'); hands with one: "
            f"{', '.join(TRANSMISSIONS)}"
        )
    return make(hand)


def joint_torque_limits(
    hand: Hand, kinematics: Sequence[ContactKinematics], palm_max_force: float = PALM_MAX_FORCE
) -> ForceLimits:
    """Torque model ``"joints"``: every joint between its own limits (:func:`~egws.limits.coupled_limits`)."""
    return coupled_limits(kinematics, hand.tau_min, hand.tau_max, palm_max_force)


def motor_torque_limits(
    hand: Hand, kinematics: Sequence[ContactKinematics], palm_max_force: float = PALM_MAX_FORCE
) -> ForceLimits:
    """Torque model ``"motors"``: the motors of the hand's transmission between their limits (:func:`motor_limits`).

    Raises
    ------
    InvalidInput
        The hand has no transmission in :data:`TRANSMISSIONS`.
    """
    return motor_limits(kinematics, hand_transmission(hand), palm_max_force)


#: The coupled force model's torque models: ``name -> limits(hand, kinematics, palm_max_force)``.
TORQUE_MODELS: dict[str, Callable[[Hand, Sequence[ContactKinematics], float], ForceLimits]] = {
    "joints": joint_torque_limits,
    "motors": motor_torque_limits,
}
