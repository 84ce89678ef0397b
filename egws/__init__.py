"""egws: grasp quality from the extended grasp wrench space of a torque-limited robot hand.

Pipeline: hand URDF + object mesh -> preshape and closing -> contacts -> force bounds from the joint torque limits
-> grasp wrench space -> task wrench space -> ray shooting -> Q [N], the weakest facet and the direction of the
weakest push, and the gravity margin.

The names below are imported on first access (PEP 562), so ``import egws`` and ``import egws.quality`` load neither
Pinocchio, coal nor cvxpy until a hand, the closing simulation or a solver backend is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._version import __version__
from .lazy import lazy_exports

#: Public name -> module that defines it.
_EXPORTS: dict[str, str] = {
    "GraspAnalyzer": "egws.analyzer",
    "GraspQuality": "egws.analyzer",
    "ClosingScene": "egws.closing",
    "Grasp": "egws.closing",
    "close_grasp": "egws.closing",
    "hand_pose": "egws.closing",
    "standoff_pose": "egws.closing",
    "Contact": "egws.contacts",
    "EgwsError": "egws.exceptions",
    "EgwsWarning": "egws.exceptions",
    "InvalidContact": "egws.exceptions",
    "InvalidHand": "egws.exceptions",
    "InvalidInput": "egws.exceptions",
    "InvalidMesh": "egws.exceptions",
    "LinkNotFound": "egws.exceptions",
    "ProblemTooLarge": "egws.exceptions",
    "SolverFailed": "egws.exceptions",
    "GravityResult": "egws.gravity",
    "gravity_load": "egws.gravity",
    "ForceLimits": "egws.limits",
    "GraspWrenchSpace": "egws.gws",
    "Hand": "egws.hand",
    "allegro_right_hand": "egws.hand",
    "barrett_hand": "egws.hand",
    "panda_hand": "egws.hand.panda",
    "ObjectModel": "egws.mesh",
    "load_object": "egws.mesh",
    "DegenerateHull": "egws.polytope",
    "QualityResult": "egws.quality",
    "Settings": "egws.settings",
    "grasp_quality": "egws.quality",
    "TaskWrenchSpace": "egws.tws",
    "task_wrench_space": "egws.tws",
}

__all__ = [
    "ClosingScene",
    "Contact",
    "DegenerateHull",
    "EgwsError",
    "EgwsWarning",
    "ForceLimits",
    "Grasp",
    "GraspAnalyzer",
    "GraspQuality",
    "GraspWrenchSpace",
    "GravityResult",
    "Hand",
    "InvalidContact",
    "InvalidHand",
    "InvalidInput",
    "InvalidMesh",
    "LinkNotFound",
    "ObjectModel",
    "ProblemTooLarge",
    "QualityResult",
    "Settings",
    "SolverFailed",
    "TaskWrenchSpace",
    "__version__",
    "allegro_right_hand",
    "barrett_hand",
    "close_grasp",
    "grasp_quality",
    "gravity_load",
    "hand_pose",
    "load_object",
    "standoff_pose",
    "task_wrench_space",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)  # egws.objects.object_path(...) works after import egws


if TYPE_CHECKING:  # the names as a type checker and an IDE see them
    from .analyzer import GraspAnalyzer, GraspQuality
    from .closing import ClosingScene, Grasp, close_grasp, hand_pose, standoff_pose
    from .contacts import Contact
    from .exceptions import (
        EgwsError,
        EgwsWarning,
        InvalidContact,
        InvalidHand,
        InvalidInput,
        InvalidMesh,
        LinkNotFound,
        ProblemTooLarge,
        SolverFailed,
    )
    from .gravity import GravityResult, gravity_load
    from .gws import GraspWrenchSpace
    from .hand import Hand, allegro_right_hand, barrett_hand
    from .limits import ForceLimits
    from .mesh import ObjectModel, load_object
    from .polytope import DegenerateHull
    from .quality import QualityResult, grasp_quality
    from .settings import Settings
    from .tws import TaskWrenchSpace, task_wrench_space
