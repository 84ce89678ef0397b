"""Figures without pyplot or a display (each with its own Agg canvas), output checks and saving."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..exceptions import InvalidInput
from .style import LOG_SPAN


def figure(size: tuple[float, float]) -> Figure:
    """A figure of ``size`` [in] with its own Agg canvas: no pyplot, no display, nothing shared between calls."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def check_output(path: str | Path, dpi: int) -> Path:
    """``path`` as a Path with a picture suffix matplotlib writes, after checking ``dpi`` > 0.

    Raises
    ------
    InvalidInput
        ``dpi`` is not a positive integer, or the suffix names no picture format.
    """
    if isinstance(dpi, bool) or not isinstance(dpi, int | np.integer) or dpi <= 0:
        raise InvalidInput(f"dpi must be a positive integer, got {dpi!r}")
    out = Path(path)
    kinds = FigureCanvasAgg.get_supported_filetypes()
    if out.suffix.lstrip(".").lower() not in kinds:
        raise InvalidInput(
            f"{out}: the suffix must name a picture format ({', '.join(sorted(kinds))}), got {out.suffix!r}"
        )
    return out


def save(fig: Figure, path: Path, dpi: int) -> Path:
    """Write the figure; an unwritable path is an :class:`~egws.exceptions.InvalidInput`, not an OSError."""
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as exn:
        raise InvalidInput(f"cannot write the picture to {path}: {exn.strerror or exn}") from exn
    return path


def needs_log_scale(values: Iterable[float | None]) -> bool:
    r"""Whether positive values span more than :data:`~egws.plotting.style.LOG_SPAN` (two decades).

    That is :math:`\max v / \min v > 100`; ``None``, zero, negative and non-finite values are ignored.
    """
    positive = [float(v) for v in values if v is not None and math.isfinite(v) and v > 0.0]
    return bool(positive) and max(positive) / min(positive) > LOG_SPAN
