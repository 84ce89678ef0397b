"""Small array helpers shared by every module: read-only copies, cross-product matrices, single-threaded BLAS.

The vector checks live in :mod:`egws.validation`; ``as_vector`` and ``unit_vector`` are re-exported here.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .validation import FloatArray, as_vector, unit_vector

__all__ = [
    "SIGNED_AXES",
    "FloatArray",
    "as_vector",
    "finite_or_none",
    "frozen",
    "single_threaded_blas",
    "skew",
    "unit_vector",
]

#: The signed coordinate axes by name (``"+x"`` ... ``"-z"``), as unit vectors: the palm axes a hand may name and
#: the axis pushes of the physics check.
SIGNED_AXES: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def finite_or_none(value: float | None) -> float | None:
    """``value`` as a float, or ``None`` when it is missing, infinite or NaN (JSON has no inf)."""
    return None if value is None or not np.isfinite(value) else float(value)


def frozen(arr: ArrayLike, dtype: type = float) -> np.ndarray:
    """Read-only copy of ``arr`` with the given dtype (for arrays stored in frozen dataclasses)."""
    out: np.ndarray = np.array(arr, dtype=dtype)
    out.setflags(write=False)
    return out


def skew(v: FloatArray) -> FloatArray:
    r"""Cross-product matrix :math:`[v]_\times` with :math:`[v]_\times u = v \times u`, shape (3, 3)."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@cache
def _controller() -> Any:
    from threadpoolctl import ThreadpoolController  # imported on first use: it inspects every loaded library

    return ThreadpoolController()


def single_threaded_blas() -> AbstractContextManager[object]:
    """Context in which BLAS runs on one thread.

    The products of egws are small ((1200, 6) by (6, 500)); waking BLAS worker threads for them costs several
    times the product itself, so the ray-shooting pipeline runs them on the calling thread.
    """
    return _controller().limit(limits=1, user_api="blas")
