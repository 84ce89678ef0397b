r"""Ray-shooting backends, one module each, registered in :data:`BACKENDS`.

Every backend returns, for task wrenches :math:`w_f` (rows of ``W``, torque-scaled like the GWS), the scales

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\},

``inf`` where the ray never leaves the set. ``"hull"`` (:mod:`egws.backends.hull`) and ``"lp"``
(:mod:`egws.backends.lp`) work on the linearised (pyramid) set and agree to solver precision; ``"conic"``
(:mod:`egws.backends.conic`) uses the exact Coulomb cones. The LP and conic modules import cvxpy, so they are loaded
on first use: ``BACKENDS["conic"]``, or one of the old names (``scales_conic``...) read from this package.
"""

from __future__ import annotations

import importlib
from typing import Any

from ..tolerances import TOL
from .base import BACKENDS, Backend, BackendRegistry, RayProblem

#: Names of the registered backends (the ``method`` argument of :func:`egws.quality.grasp_quality`).
METHODS: tuple[str, ...] = tuple(BACKENDS)

#: Below this optimum of the ray LP (z = 1/s) the scale is reported as unbounded.
LP_ZERO = TOL.lp_zero

#: Names this package exported as a module, loaded on first access (cvxpy stays unimported until then).
_LAZY = {
    "scales_hull": "egws.backends.hull",
    "scales_lp": "egws.backends.lp",
    "scales_conic": "egws.backends.conic",
    "conic_force_closure": "egws.closure",
}

__all__ = ["BACKENDS", "LP_ZERO", "METHODS", "Backend", "BackendRegistry", "RayProblem", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
