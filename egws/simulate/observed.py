r"""MuJoCo's contacts at one instant of a trial, and what rigid statics says those contacts hold.

The feed-forward check (:mod:`egws.simulate.check`) feeds the torques of egws's statics and bisects the load at
which the object moves. When it breaks below the statics' :math:`s^\star` there are two physical reasons, and
this module tells them apart on the contacts as MuJoCo has them at the largest load that held:

- **the contacts moved**: a probe on an edge rolls (its normal turns by about :math:`\delta / r` as the object
  moves by :math:`\delta`), a contact slides or lifts off, and the contacts' own statics holds less than
  :math:`s^\star`;
- **another force distribution**: a grasp with more contact force components than equations (net wrench and
  joint torques) is statically indeterminate; rigid statics says which forces the torques *allow*, the contacts'
  compliance and history decide which *happen*, and MuJoCo's may slide at a cone's edge well before
  :math:`s^\star` although the same contacts with the same torques could hold it.

:func:`observed_limit` is the largest load :math:`s` [N] that rigid statics on the observed contacts (their
positions, inward normals, the friction of their egws contact, the hand's Jacobians at the observed joints)
balances with the torques the servos exerted at that instant, :math:`\tau_{obs}`, extended along the fed
schedule's slope:

.. math::

    \tau(s) = \tau_{obs} + \frac{s - s_{obs}}{s^\star}\,(\tau^\star - \tau_0),

solved by :func:`~egws.simulate.schedule.schedule_limit` with a slack of :data:`TORQUE_SLACK` plus what MuJoCo's
own forces miss the servos' torques by (:func:`torque_residual`: a joint at its limit, the soft contacts),
so that MuJoCo's forces are a solution at the load they held. Near the
feed-forward's own breaking force it is the contacts that moved; near :math:`s^\star` (or above) it is the
distribution.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput, SolverFailed
from .schedule import schedule_limit
from .statics import GraspStatics, grasp_statics, used_joints

if TYPE_CHECKING:
    from ..closing import Grasp
    from ..hand import Hand
    from .squeezing import Squeeze
    from .statics import Hold

#: Slack [N*m] of each joint torque against the observed torques: MuJoCo's soft contacts put its contact points
#: up to a tenth of a millimetre inside the object, a few mN*m of torque at the hand's levers.
TORQUE_SLACK = 5e-3


@dataclass(frozen=True)
class ContactState:
    r"""The probes' contacts with the object at one instant of a MuJoCo trial, in the object's own frame.

    A probe on an edge of the object's tessellation touches both facets: it has two rows (or more).

    Attributes
    ----------
    probes
        The egws contact whose probe each MuJoCo contact belongs to, shape (m,).
    positions
        Contact points [m], shape (m, 3).
    normals
        Inward unit normals (into the object), shape (m, 3).
    forces
        Force of each contact on the object [N], shape (m, 3).
    joints
        Joint positions [rad], in the hand's joint order, shape (nv,).
    torques
        The servos' torques [N*m], in the hand's joint order, shape (nv,).
    """

    probes: np.ndarray
    positions: FloatArray
    normals: FloatArray
    forces: FloatArray
    joints: FloatArray
    torques: FloatArray

    def __post_init__(self) -> None:
        m = len(self.probes)
        shapes = (np.shape(self.positions), np.shape(self.normals), np.shape(self.forces))
        if any(shape != (m, 3) for shape in shapes) or np.shape(self.joints) != np.shape(self.torques):
            raise InvalidInput(f"a contact state needs (m, 3) points, normals and forces for m = {m}, got {shapes}")

    def turns(self, statics: GraspStatics) -> FloatArray:
        """Angle [rad] between each MuJoCo contact's normal and its egws contact's, shape (m,)."""
        egws = np.array([statics.contacts[int(i)].normal for i in self.probes]).reshape(-1, 3)
        cosine = np.einsum("mx,mx->m", egws, np.asarray(self.normals))
        return np.asarray(np.arccos(np.clip(cosine, -1.0, 1.0)), dtype=float)

    def probe_forces(self, count: int) -> FloatArray:
        """The total force of each of ``count`` probes on the object [N], shape (count, 3)."""
        total = np.zeros((count, 3))
        np.add.at(total, np.asarray(self.probes, dtype=int), np.asarray(self.forces).reshape(-1, 3))
        return total


def observed_statics(
    hand: Hand, grasp: Grasp, statics: GraspStatics, state: ContactState, palm_max_force: float
) -> GraspStatics:
    """:func:`~egws.simulate.statics.grasp_statics` of MuJoCo's contacts in ``state``, at its joints.

    Each MuJoCo contact is a point contact of its probe's egws contact in ``statics`` (link, finger, friction),
    fully engaged, at MuJoCo's point and normal; the Jacobians are the hand's at ``state.joints``.

    Raises
    ------
    SimulationError
        ``state`` has no contact.
    """
    contacts = [
        replace(
            statics.contacts[int(i)],
            position=np.asarray(p, dtype=float),
            normal=np.asarray(n, dtype=float),
            tangent=None,
            engagement=1.0,
        )
        for i, p, n in zip(state.probes, state.positions, state.normals, strict=True)
    ]
    moved = replace(grasp, q=np.asarray(state.joints, dtype=float))
    return grasp_statics(hand, moved, contacts, np.inf, statics.reference, palm_max_force)


def torque_residual(observed: GraspStatics, state: ContactState) -> float:
    r"""The largest :math:`|J^T f_{MuJoCo} - \tau_{obs}|_j` [N*m] over the joints the contacts load.

    ``observed`` is :func:`observed_statics` of ``state`` (one contact per row of ``state``).
    """
    frames = np.stack([np.column_stack([c.normal, *c.frame()]) for c in observed.contacts])
    local = np.einsum("kxc,kx->kc", frames, np.asarray(state.forces))
    used = used_joints(observed)
    if not used.size:
        return 0.0
    return float(np.max(np.abs(observed.torques(local) - np.asarray(state.torques))[used]))


def observed_limit(
    observed: GraspStatics, state: ContactState, squeeze: Squeeze, hold: Hold, load_force: float, wrench: FloatArray
) -> float:
    r"""The largest load [N] ``observed`` balances along the fed schedule through the observed torques.

    The schedule of the module docstring: :math:`\tau_{obs}` = ``state.torques`` at the load ``load_force`` [N]
    (:math:`s_{obs}`), the slope of ``hold`` (:math:`s^\star`, :math:`\tau^\star`) from ``squeeze``
    (:math:`\tau_0`); ``wrench`` is the unit load about the centre of mass. ``nan`` when ``hold`` has no positive
    finite scale or the solver fails.
    """
    if not (np.isfinite(hold.scale) and hold.scale > 0.0):
        return float("nan")
    slope = np.asarray(hold.torques) - np.asarray(squeeze.torques)
    start = np.asarray(state.torques, dtype=float) - (load_force / hold.scale) * slope
    slack = TORQUE_SLACK + torque_residual(observed, state)
    try:
        return schedule_limit(observed, start, start + slope, hold.scale, wrench, slack=slack, caps=False)
    except SolverFailed:
        return float("nan")


Rebuild = Callable[[ContactState], GraspStatics]
