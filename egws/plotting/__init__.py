"""Headless pictures (matplotlib Agg): an object heat-mapped by its facet forces with the hand and contacts, Q bars.

``render_grasp`` / ``render_quality`` (:mod:`egws.plotting.grasp`), ``hand_polygons``
(:mod:`egws.plotting.hand`), ``plot_q_comparison`` (:mod:`egws.plotting.comparison`); sizes and colours in
:mod:`egws.plotting.style`. Each name is imported on first use, so the bar chart never loads Pinocchio.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .style import (
    ARROW_LENGTH,
    CMAP,
    CONTACT_COLOR,
    DEFAULT_DPI,
    FIGSIZE,
    HAND_COLOR,
    HAND_MARGIN,
    LOG_SPAN,
    NAN_COLOR,
    OPEN_COLOR,
    SEGMENTS,
    VIEW_OFFSETS,
    WEAK_COLOR,
)

if TYPE_CHECKING:
    from .canvas import needs_log_scale
    from .comparison import plot_q_comparison
    from .grasp import render_grasp, render_quality
    from .hand import hand_polygons

__all__ = [
    "ARROW_LENGTH",
    "CMAP",
    "CONTACT_COLOR",
    "DEFAULT_DPI",
    "FIGSIZE",
    "HAND_COLOR",
    "HAND_MARGIN",
    "LOG_SPAN",
    "NAN_COLOR",
    "OPEN_COLOR",
    "SEGMENTS",
    "VIEW_OFFSETS",
    "WEAK_COLOR",
    "hand_polygons",
    "needs_log_scale",
    "plot_q_comparison",
    "render_grasp",
    "render_quality",
]

_LAZY = {
    "render_grasp": "grasp",
    "render_quality": "grasp",
    "hand_polygons": "hand",
    "plot_q_comparison": "comparison",
    "needs_log_scale": "canvas",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
