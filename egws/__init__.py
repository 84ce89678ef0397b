"""egws: grasp quality from the extended grasp wrench space of a torque-limited robot hand.

Pipeline: object mesh -> contacts (with force bounds) -> grasp wrench space -> task wrench space -> ray shooting
-> Q [N], the weakest facet and the direction of the weakest push.
"""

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
from .gws import GraspWrenchSpace
from .mesh import ObjectModel, load_object
from .polytope import DegenerateHull
from .quality import QualityResult, grasp_quality
from .tws import TaskWrenchSpace, task_wrench_space

__version__ = "0.1.0"

__all__ = [
    "Contact",
    "DegenerateHull",
    "EgwsError",
    "EgwsWarning",
    "GraspWrenchSpace",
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
    "grasp_quality",
    "load_object",
    "task_wrench_space",
]
