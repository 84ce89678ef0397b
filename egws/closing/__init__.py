"""Grasp closing simulation: palm poses, preshapes, fingers closing on an object mesh, and the contacts found.

Modules: :mod:`~egws.closing.poses` (palm poses), :mod:`~egws.closing.preshapes` (preshape names),
:mod:`~egws.closing.collision` (coal BVH and distance queries), :mod:`~egws.closing.plan` (preshapes prepared for
a hand, with the pairs of the hand that may collide), :mod:`~egws.closing.simulation` (the stepping and bisection
of the fingers, swept against the rest of the hand), :mod:`~egws.closing.touch` (the contacts found) and
:mod:`~egws.closing.patches` (the corners of a touching region), :mod:`~egws.closing.grasp` (the results) and
:mod:`~egws.closing.scene` (:class:`ClosingScene`, the facade).
"""

from __future__ import annotations

from .engagement import DEFAULT_ENGAGEMENT_BAND, engagement
from .grasp import Grasp, GraspContact, ObjectKey, object_key
from .poses import DEFAULT_STANDOFF, check_pose, hand_pose, standoff_pose
from .preshapes import (
    BARRETT_GRASP_PRESHAPES,
    FLEXION,
    FingerClosing,
    Preshape,
    barrett_preshape,
    flexion_preshape,
    preshape_names,
    resolve_preshape,
)
from .scene import (
    DEFAULT_CLEARANCE,
    DEFAULT_MAX_STEPS,
    DEFAULT_NEAR,
    DEFAULT_STEP,
    DEFAULT_TOLERANCE,
    ClosingScene,
    close_grasp,
)

__all__ = [
    "DEFAULT_ENGAGEMENT_BAND",
    "engagement",
    "BARRETT_GRASP_PRESHAPES",
    "DEFAULT_CLEARANCE",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_NEAR",
    "DEFAULT_STANDOFF",
    "DEFAULT_STEP",
    "DEFAULT_TOLERANCE",
    "FLEXION",
    "ClosingScene",
    "FingerClosing",
    "Grasp",
    "GraspContact",
    "ObjectKey",
    "Preshape",
    "barrett_preshape",
    "check_pose",
    "close_grasp",
    "flexion_preshape",
    "hand_pose",
    "object_key",
    "preshape_names",
    "resolve_preshape",
    "standoff_pose",
]
