"""Grasp statics for tests: hand-built ones (contacts each on a joint of its own, with a known lever) and the
reproduce box pinch's."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

import egws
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


def reproduce_pinch() -> tuple[Any, Any, Any, GraspStatics]:
    """The reproduce box pinch (Barrett, +-1 N*m, friction 0.5): analyzer, grasp, egws's predictions, statics."""
    from egws.objects import object_path
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose
    from egws.simulate.check import Predictions
    from egws.simulate.statics import grasp_statics

    case = CASES[0]
    hand = egws.barrett_hand(torque_limits=TORQUE_LIMIT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", egws.EgwsWarning)
        analyzer = egws.GraspAnalyzer(hand, object_path(case.object), friction=FRICTION)
    grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
    predictions = Predictions(analyzer, grasp)
    statics = grasp_statics(hand, grasp, predictions.contacts, FRICTION, analyzer.object.center_of_mass)
    return analyzer, grasp, predictions, statics
