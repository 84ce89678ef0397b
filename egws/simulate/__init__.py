r"""``egws simulate``: check egws's torque-limited forces against a physics engine (MuJoCo, the optional extra).

Stages, one module each: :mod:`~egws.simulate.statics` (the balancing squeeze and the coupled joint torques of a
load, from egws's own contacts and Jacobians), :mod:`~egws.simulate.shapes` (the object's convex pieces and
inertia), :mod:`~egws.simulate.model` (the MuJoCo model of the grasp), :mod:`~egws.simulate.servo` (settling,
held loads, bisection), :mod:`~egws.simulate.loads` (which loads and each force model's prediction),
:mod:`~egws.simulate.report` (results, table, plot), :mod:`~egws.simulate.check` (:func:`simulate`) and
:mod:`~egws.simulate.hold` (:func:`hold_test`: the six-push hold test, predicted and simulated).
``mujoco`` is imported only when a simulation runs; ``import egws.simulate`` does not import it.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._mujoco import MISSING_EXTRA, SimulationError, require_mujoco
from .settings import CONTACT_MODES, SimSettings

_LAZY = {
    "simulate": "egws.simulate.check",
    "squeeze": "egws.simulate.check",
    "Predictions": "egws.simulate.check",
    "SimulationReport": "egws.simulate.report",
    "LoadResult": "egws.simulate.report",
    "plot_reports": "egws.simulate.report",
    "Squeeze": "egws.simulate.squeezing",
    "Hold": "egws.simulate.statics",
    "GraspStatics": "egws.simulate.statics",
    "grasp_statics": "egws.simulate.statics",
    "balancing_squeeze": "egws.simulate.squeezing",
    "coupled_hold": "egws.simulate.statics",
    "FORCE_MODELS": "egws.simulate.loads",
    "build_model": "egws.simulate.model",
    "hold_test": "egws.simulate.hold",
    "HoldSettings": "egws.simulate.hold",
    "HoldReport": "egws.simulate.hold",
    "HOLD_PRESETS": "egws.simulate.hold",
}

__all__ = ["CONTACT_MODES", "MISSING_EXTRA", "SimSettings", "SimulationError", "require_mujoco", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
