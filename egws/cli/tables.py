"""Text tables of the ``egws`` commands: a quality result, a gravity check."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..gravity import GravityResult
    from ..quality import QualityResult


def vector(values: Any, digits: int = 4) -> str:
    """``(x, y, z)`` with ``digits`` decimals, or ``-`` for None."""
    if values is None:
        return "-"
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def format_table(result: QualityResult, title: str = "", coupled: bool = False) -> str:
    """A short human-readable summary of a quality result (``coupled``: Q came from shared torque limits)."""
    lines = [title] if title else []
    status = "force closure" if result.force_closure else f"Q = 0: {result.reason}"
    lines.append(f"  Q               {result.q:.6g} N   ({status})")
    evaluated = int(np.count_nonzero(~np.isnan(result.facet_forces)))
    if result.q == 0.0:
        lines.append("  weakest facet   none: Q = 0, the grasp is not force closure")
    elif result.weakest_facet is not None and len(result.weakest_facets) == evaluated > 1:
        lines.append(
            f"  weakest facet   none: all {evaluated} facets tie at {result.facet_forces[result.weakest_facet]:.4g} N"
        )
    elif result.weakest_facet is not None:
        ties = len(result.weakest_facets)
        tied = f" (tied with {ties - 1} more)" if ties > 1 else ""
        lines.append(f"  weakest facet   {result.weakest_facet}{tied} at {vector(result.weakest_point)} m")
        direction = result.direction if result.direction is not None else np.zeros(6)
        names = ("X", "Y", "Z", "Rx", "Ry", "Rz")
        lines.append("  direction       " + "  ".join(f"{n} {v:+.4f}" for n, v in zip(names, direction, strict=True)))
    lines.append(
        f"  epsilon         {result.epsilon:.6g} N   volume {result.volume:.6g}   "
        f"torque length {result.torque_length:.4g} m"
    )
    skipped = f", {len(result.skipped_facets)} zero-area skipped" if result.skipped_facets else ""
    lines.append(
        f"  {result.facet_count} facets{skipped}; method {result.method}, gws {result.gws}"
        f"{' (epsilon and volume; Q from the torque limits)' if coupled else ''}, "
        f"{result.cone_edges} cone edges; {1e3 * result.timings.get('total', float('nan')):.2f} ms"
    )
    return "\n".join(lines)


def format_gravity(gravity: GravityResult) -> str:
    """Lines of the table for a gravity check."""
    lines = [f"  gravity         direction {vector(gravity.gravity_direction, 3)} (object frame)"]
    lines.append(f"  allowable mass  {gravity.allowable_mass:.4g} kg along it")
    if gravity.mass is not None:
        verdict = "holds" if (gravity.safety_factor or 0.0) >= 1.0 else "DROPS IT"
        lines.append(f"  safety factor   {gravity.safety_factor:.4g} for {gravity.mass:g} kg ({verdict})")
    worst = "-" if gravity.worst_gravity_direction is None else vector(gravity.worst_gravity_direction, 3)
    lines.append(f"  worst case      {gravity.worst_allowable_mass:.4g} kg, gravity along {worst}")
    return "\n".join(lines)
