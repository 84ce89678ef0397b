r"""What every ray-shooting backend is: build a problem that can be inspected, then solve it for the scales.

A backend answers, for task wrenches :math:`w_f` (rows of ``W``, torque-scaled like the grasp wrench space),

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\} \quad [\text{N}],

``inf`` where the ray never leaves the set. :meth:`Backend.build` returns a :class:`RayProblem` (the polytope or
the cvxpy program, with its size) and :meth:`Backend.solve` turns it into the scales.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..arrays import FloatArray
from ..closure import ClosureVerdict
from ..exceptions import InvalidInput
from ..gws import GraspWrenchSpace
from ..limits import ForceLimits


@dataclass(frozen=True, eq=False)
class RayProblem:
    """A built ray-shooting problem, kept for inspection (size, data) before and after it is solved.

    Attributes
    ----------
    backend
        Name of the backend that built it.
    space
        The grasp wrench space.
    W
        Torque-scaled task wrenches, shape (F, 6).
    limits
        Linear force limits (exact-cone backend), or ``None``.
    variables, constraints
        Scalar variables and constraints of the program (for the hull: 0 and the number of facets).
    data
        The backend's own object: a :class:`~egws.polytope.Polytope`, or the cvxpy problem and its parameters.
    """

    backend: str
    space: GraspWrenchSpace
    W: FloatArray
    limits: ForceLimits | None
    variables: int
    constraints: int
    data: Any = field(repr=False)


@dataclass(frozen=True, eq=False)
class RayOutcome:
    r"""What shooting the rays of a :class:`RayProblem` found.

    Attributes
    ----------
    scales
        :math:`s_f` [N], shape (F,): ``inf`` where unbounded, ``nan`` for rays the backend proved stronger than the
        weakest one without solving them (screening).
    verdict
        The force-closure verdict when shooting decided it (the exact-cone search certifies closure from its
        axis rays), else ``None`` and the backend's :data:`~egws.closure.CLOSURE_TESTS` entry decides.
    notes
        What the caller should know about how the scales were found.
    axes
        Scales [N] of the twelve unit rays :math:`+e_1 \dots +e_6, -e_1 \dots -e_6` of the torque-scaled wrench
        coordinates when the backend solved them on the way (the exact-cone screening), ``inf`` at the cap, shape
        (12,); else ``None``. The hold test's six pushes are among them (:func:`egws.simulate.hold.hold_capacities`).
    """

    scales: FloatArray
    verdict: ClosureVerdict | None = None
    notes: tuple[str, ...] = ()
    axes: FloatArray | None = None


class Backend(ABC):
    """A ray-shooting backend: :meth:`build` the problem, :meth:`solve` it.

    Class attributes describe what the evaluation needs around it, so that callers never switch on names.
    """

    #: Registry name.
    name: ClassVar[str]
    #: Whether the rays are shot at the Qhull polytope of the space (which must then be built).
    uses_hull: ClassVar[bool] = False
    #: Key of :data:`egws.closure.CLOSURE_TESTS` that decides force closure for this backend's set.
    closure: ClassVar[str] = "pyramid"
    #: Whether :meth:`shoot` decides force closure itself before solving rays (then the caller need not).
    decides_closure: ClassVar[bool] = False
    #: Whether :class:`~egws.limits.ForceLimits` other than the aggregation's can be imposed.
    accepts_limits: ClassVar[bool] = False
    #: One line for documentation and ``--help``.
    summary: ClassVar[str] = ""

    def check_limits(self, limits: ForceLimits | None) -> None:
        """Raise :class:`~egws.exceptions.InvalidInput` when ``limits`` are given to a backend that ignores them."""
        if limits is not None and not self.accepts_limits:
            accepting = ", ".join(repr(n) for n in BACKENDS if BACKENDS[n].accepts_limits)
            raise InvalidInput(f"force limits need method={accepting}, got method={self.name!r}")

    @abstractmethod
    def build(
        self, space: GraspWrenchSpace, W: FloatArray, limits: ForceLimits | None = None, *, all_facets: bool = True
    ) -> RayProblem:
        """Build the problem for the task wrenches ``W`` (F, 6), without solving it.

        ``all_facets=False`` lets a backend that can screen (the exact cones) solve only the rays that can be the
        weakest; the others give every ray's scale whatever it says.
        """

    @abstractmethod
    def solve(self, problem: RayProblem) -> FloatArray:
        """Solve a built problem: the scales :math:`s_f` [N], shape (F,)."""

    def worst_force(
        self, space: GraspWrenchSpace, limits: ForceLimits | None = None
    ) -> tuple[float, FloatArray | None]:
        r"""The smallest pure force [N] the set resists over every direction, and the direction of gravity reaching it.

        :math:`\min_{\hat g} \max\{s : -s [\hat g; 0] \in \mathrm{GWS}\}`: for the linearised set, the inscribed
        radius of its zero-torque slice from the H-representation (:func:`egws.gravity.zero_torque_inscribed_radius`);
        backends with another set override it. ``(0, None)`` when the grasp is not force closure.
        """
        from ..gravity import zero_torque_inscribed_radius

        return zero_torque_inscribed_radius(space)

    def shoot(self, problem: RayProblem) -> RayOutcome:
        """Solve a built problem and say what was found (default: :meth:`solve`, closure left to the caller)."""
        return RayOutcome(self.solve(problem))

    def scales(self, space: GraspWrenchSpace, W: FloatArray, limits: ForceLimits | None = None) -> FloatArray:
        """Build and solve in one call: the scales :math:`s_f` [N] of every ray, shape (F,)."""
        return self.solve(self.build(space, W, limits))


class BackendRegistry(Mapping[str, Backend]):
    """Name -> :class:`Backend`, each loaded on first use from a ``"module:attribute"`` path.

    The lazy load keeps cvxpy out of ``import egws.quality`` until an LP or conic backend is asked for. Add a
    backend with :meth:`register`.
    """

    def __init__(self, paths: Mapping[str, str]) -> None:
        self._paths = dict(paths)
        self._loaded: dict[str, Backend] = {}

    def register(self, name: str, backend: Backend | str) -> None:
        """Register ``backend`` (an instance, or a ``"module:attribute"`` path) under ``name``."""
        self._loaded.pop(name, None)
        if isinstance(backend, str):
            self._paths[name] = backend
        else:
            self._paths[name] = f"{type(backend).__module__}:{type(backend).__name__}"
            self._loaded[name] = backend

    def __getitem__(self, name: str) -> Backend:
        if name not in self._loaded:
            module, attribute = self._paths[name].split(":")
            self._loaded[name] = getattr(importlib.import_module(module), attribute)
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)

    def __contains__(self, name: object) -> bool:
        return name in self._paths


#: Every backend by name; :func:`egws.quality.grasp_quality` and :func:`egws.gravity.gravity_load` look methods up here.
BACKENDS = BackendRegistry(
    {
        "hull": "egws.backends.hull:HULL",
        "lp": "egws.backends.lp:LP",
        "conic": "egws.backends.conic:CONIC",
    }
)
