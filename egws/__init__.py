"""egws: grasp quality from the extended grasp wrench space of a torque-limited robot hand.

Pipeline: hand URDF + object mesh -> preshape and closing -> contacts -> force bounds from the joint torque limits
-> grasp wrench space -> task wrench space -> ray shooting -> Q [N], the weakest facet and the direction of the
weakest push, and the gravity margin.
"""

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
    SolverFailed,
)
from .gravity import GravityResult, gravity_load
from .gws import ForceLimits, GraspWrenchSpace
from .hand import Hand, allegro_right_hand, barrett_hand
from .mesh import ObjectModel, load_object
from .polytope import DegenerateHull
from .quality import QualityResult, grasp_quality
from .tws import TaskWrenchSpace, task_wrench_space

__version__ = "0.1.0"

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
    "QualityResult",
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
