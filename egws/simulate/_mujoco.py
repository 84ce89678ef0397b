"""The optional MuJoCo dependency of :mod:`egws.simulate`, imported only when a simulation runs."""

from __future__ import annotations

from types import ModuleType
from typing import Any, TypeAlias

from ..exceptions import EgwsError

#: MuJoCo's types as egws's code names them: ``mujoco`` ships no type information, so each is ``Any`` to mypy.
MjModel: TypeAlias = Any
MjData: TypeAlias = Any
MjSpec: TypeAlias = Any
MjsGeom: TypeAlias = Any

#: The one-line message shown when the optional extra is missing.
MISSING_EXTRA = "egws simulate needs the optional extra: pip install 'egws[sim]'"


class SimulationError(EgwsError):
    """The physics check cannot run as asked (missing extra, a grasp it cannot hold, a model MuJoCo rejects)."""


def require_mujoco() -> ModuleType:
    """Import and return the ``mujoco`` package.

    Raises
    ------
    SimulationError
        ``mujoco`` is not installed (:data:`MISSING_EXTRA`).
    """
    try:
        import mujoco
    except ImportError as exn:
        raise SimulationError(MISSING_EXTRA) from exn
    module: ModuleType = mujoco  # mujoco ships no type information
    return module
