r"""Why a grasp is weak and how to make it stronger: binding limits, torques to command, gradients, robust Q.

Modules by topic: :mod:`~egws.explain.rays` (one facet's ray problem re-solved with its multipliers),
:mod:`~egws.explain.binding` (forces, joint torques, binding limits, marginal values), :mod:`~egws.explain.gradients`
(gradients of Q and of a soft-min with respect to contacts and limits), :mod:`~egws.explain.hand_gradients` (with
respect to joint angles and the palm pose), :mod:`~egws.explain.robust` (Q under pose and friction errors) and
:mod:`~egws.explain.refine` (local ascent of Q over the palm pose). Names are imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "FacetSolution": "egws.explain.rays",
    "NoWeakestFacet": "egws.explain.rays",
    "solve_facets": "egws.explain.rays",
    "solve_hull_facet": "egws.explain.rays",
    "Binding": "egws.explain.binding",
    "explain": "egws.explain.binding",
    "hold_torques": "egws.explain.binding",
    "ContactGradient": "egws.explain.gradients",
    "quality_gradient": "egws.explain.gradients",
    "soft_min": "egws.explain.gradients",
    "soft_min_gradient": "egws.explain.gradients",
    "HandGradient": "egws.explain.hand_gradients",
    "hand_gradient": "egws.explain.hand_gradients",
    "moved_grasp": "egws.explain.hand_gradients",
    "RobustQuality": "egws.explain.robust",
    "robust_quality": "egws.explain.robust",
    "Refinement": "egws.explain.refine",
    "refine_pose": "egws.explain.refine",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
