"""Hand-built grasp statics for tests: contacts each on a joint of its own, with a known lever."""

from __future__ import annotations

import numpy as np

from egws.arrays import frozen
from egws.contacts import Contact, contact_wrench_maps
from egws.simulate.statics import GraspStatics


def one_joint_per_contact(contacts: tuple[Contact, ...], lever: float, tau_min: float, tau_max: float) -> GraspStatics:
    r"""Statics of ``contacts`` about the origin, contact :math:`j` on joint :math:`j` with torque
    :math:`\tau_j = \text{lever}\, f_{n,j}` [N*m] and limits :math:`[\tau_{\min}, \tau_{\max}]`, no palm contact."""
    count = len(contacts)
    frames = np.stack([np.column_stack([c.normal, *c.frame()]) for c in contacts])
    maps = np.einsum("kwx,kxc->kwc", contact_wrench_maps(contacts, np.zeros(3)), frames)
    torque_maps = np.zeros((count, 3, count))
    for j in range(count):
        torque_maps[j, 0, j] = lever
    return GraspStatics(
        contacts=contacts,
        maps=frozen(maps),
        torque_maps=frozen(torque_maps),
        tau_min=frozen(np.full(count, tau_min)),
        tau_max=frozen(np.full(count, tau_max)),
        palm=(),
        palm_max_force=10.0,
        joint_names=tuple(f"j{j}" for j in range(count)),
        reference=frozen(np.zeros(3)),
    )
