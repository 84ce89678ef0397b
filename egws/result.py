r"""The outcome of a grasp's quality: Q [N], the weakest facet, every facet's force and the classic metrics."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .arrays import FloatArray, finite_or_none
from .gws import GraspWrenchSpace

__all__ = ["QualityResult"]


@dataclass(frozen=True)
class QualityResult:
    r"""Outcome of :func:`grasp_quality`.

    Attributes
    ----------
    q
        The quality :math:`Q = \min_f s_f` [N]; 0 when the grasp is not force closure.
    force_closure
        Whether the origin is an interior point of the grasp wrench space.
    reason
        Why Q is zero (``None`` when the grasp is force closure).
    weakest_facet
        Index (in the input mesh) of the facet with the smallest scale; ``None`` when the grasp is not force
        closure or no facet was evaluated.
    weakest_facets
        Every facet tied with the weakest one (relative tolerance :data:`TIE_TOLERANCE`); empty when
        ``weakest_facet`` is ``None``.
    weakest_point
        Centroid of the weakest facet [m], shape (3,), or ``None`` (as ``weakest_facet``).
    direction
        Unit task wrench of the weakest facet, :math:`w_{f^\star} / \|w_{f^\star}\|` (X Y Z Rx Ry Rz, forces and
        torques in N and N*m before normalising), shape (6,), or ``None`` (as ``weakest_facet``).
    facet_forces
        :math:`s_f` [N] for every facet, shape (F,): ``inf`` where unbounded, ``nan`` for facets not evaluated
        (zero area, or pruned away with ``prune=True``).
    method, gws, cone_edges
        The backend, aggregation and pyramid size used.
    epsilon
        Ferrari-Canny epsilon of the linearised GWS [N]: radius of the largest origin-centred ball inside it, in
        the coordinates :math:`(f, \tau / L)`; 0 if not force closure.
    volume
        Volume of the linearised GWS in the same coordinates [N^6].
    torque_length
        The torque-scaling length L [m].
    reference
        Reference point of all torques [m], shape (3,).
    skipped_facets
        Zero-area facets, which carry no task wrench.
    timings
        Seconds spent per stage: ``tws``, ``gws`` (GWS and its hull), ``rays``, ``total``.
    notes
        What could not be computed beside Q (for example epsilon when the hull of the metrics failed), pruning
        that was skipped, and contacts that were corrected.
    space
        The linearised grasp wrench space the result was computed on (its hull cached), for follow-up queries
        such as the gravity load.
    axis_scales
        Scales [N] of the twelve unit rays :math:`+e_1 \dots +e_6, -e_1 \dots -e_6` of the torque-scaled wrench
        coordinates (``inf`` at the cap), shape (12,), when the backend solved them on the way (the exact cones
        of a force-closure grasp); else ``None``. The hold test reads its six pushes from them.
    """

    q: float
    force_closure: bool
    reason: str | None
    weakest_facet: int | None
    weakest_facets: tuple[int, ...]
    weakest_point: FloatArray | None
    direction: FloatArray | None
    facet_forces: FloatArray
    method: str
    gws: str
    cone_edges: int
    epsilon: float
    volume: float
    torque_length: float
    reference: FloatArray
    skipped_facets: tuple[int, ...] = ()
    timings: Mapping[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    space: GraspWrenchSpace | None = field(default=None, repr=False)
    axis_scales: FloatArray | None = field(default=None, repr=False)

    @property
    def facet_count(self) -> int:
        """Number of facets of the mesh."""
        return int(self.facet_forces.shape[0])

    def to_dict(self, facets: bool = False) -> dict[str, Any]:
        """JSON-ready dictionary; infinite and NaN values become ``None`` (JSON null)."""
        out: dict[str, Any] = {
            "q": self.q,
            "force_closure": self.force_closure,
            "reason": self.reason,
            "weakest_facet": self.weakest_facet,
            "weakest_facets": list(self.weakest_facets),
            "weakest_point": None if self.weakest_point is None else self.weakest_point.tolist(),
            "direction": None if self.direction is None else self.direction.tolist(),
            "facet_count": self.facet_count,
            "method": self.method,
            "gws": self.gws,
            "cone_edges": self.cone_edges,
            "epsilon": self.epsilon,
            "volume": self.volume,
            "torque_length": self.torque_length,
            "skipped_facets": list(self.skipped_facets),
            "notes": list(self.notes),
            "time_s": self.timings.get("total", float("nan")),
        }
        if facets:
            out["facet_forces"] = [v if math.isfinite(v) else None for v in self.facet_forces.tolist()]
        return {key: _json_number(value) for key, value in out.items()}


def _json_number(value: Any) -> Any:
    return finite_or_none(value) if isinstance(value, float) else value
