"""Bar chart of Q [N] per case, egws against the paper (``egws reproduce --out``)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidInput
from .canvas import check_output, figure, needs_log_scale, save
from .style import DEFAULT_DPI


def plot_q_comparison(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    title: str = "Q: egws vs the paper",
    dpi: int = DEFAULT_DPI,
) -> Path:
    """Grouped bar chart of Q [N] per case, egws against the paper.

    The y axis is logarithmic when the positive values span more than
    :data:`~egws.plotting.style.LOG_SPAN` (two decades); every bar carries its value, and a case without a paper
    value shows "n/a".

    Parameters
    ----------
    rows
        One mapping per case with keys ``"label"`` (str), ``"q"`` (ours [N]) and ``"paper_q"`` ([N] or None).
    path
        Output file; the format follows the suffix (``.png``, ``.svg``, ``.pdf``...).
    title
        Chart title.
    dpi
        Resolution [dots per inch].

    Returns
    -------
    Path
        ``path``, written.

    Raises
    ------
    InvalidInput
        No rows, a row without a label or with a Q that is not a finite number >= 0, or ``path`` cannot be
        written.
    """
    out = check_output(path, dpi)
    labels, ours, paper = _comparison_rows(rows)
    values = [v for v in (*ours, *paper) if v is not None and v > 0.0]
    log = needs_log_scale(values)
    fig = figure((max(6.0, 1.3 * len(labels) + 2.0), 4.5))
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.38
    floor = min(values) / 3.0 if log else 0.0
    for offset, series, label, color in ((-0.5, ours, "egws", "tab:blue"), (0.5, paper, "paper", "tab:orange")):
        for xk, value in zip(x + offset * width, series, strict=True):
            if value is None:
                ax.text(xk, floor, "n/a", ha="center", va="bottom", color="0.4", fontsize=9)
                continue
            height = value if not log or value > 0.0 else floor
            ax.bar(xk, height - floor, width, bottom=floor, color=color, label=label)
            ax.text(xk, height, f"{value:.3g}", ha="center", va="bottom", fontsize=9)
            label = "_nolegend_"
    if log:
        ax.set_yscale("log")
        ax.set_ylim(floor, max(values) * 3.0)
    else:
        ax.set_ylim(0.0, 1.15 * max(values, default=1.0))
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_xticks(x, labels, rotation=20 if len(labels) > 4 else 0, ha="right" if len(labels) > 4 else "center")
    ax.set_ylabel("Q [N]" + (" (log scale)" if log else ""))
    ax.set_title(title)
    ax.legend(loc="upper left", frameon=False)
    ax.spines[["top", "right"]].set_visible(False)
    fig.tight_layout()
    return save(fig, out, dpi)


def _comparison_rows(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[float], list[float | None]]:
    items = list(rows)
    if not items:
        raise InvalidInput("rows must hold at least one case, got none")
    labels: list[str] = []
    ours: list[float] = []
    paper: list[float | None] = []
    for k, row in enumerate(items):
        if not isinstance(row, Mapping) or "label" not in row or "q" not in row:
            raise InvalidInput(f"row {k} must be a mapping with keys label, q, paper_q, got {row!r}")
        labels.append(str(row["label"]))
        ours.append(_q_value(row["q"], f"row {k} ({row['label']}): q"))
        value = row.get("paper_q")
        paper.append(None if value is None else _q_value(value, f"row {k} ({row['label']}): paper_q"))
    return labels, ours, paper


def _q_value(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidInput(f"{what} must be a number [N], got {value!r}")
    if not math.isfinite(value) or value < 0.0:
        raise InvalidInput(f"{what} must be finite and >= 0 [N], got {value!r}")
    return float(value)
