"""Small array helpers shared by every module: validated vectors, read-only copies, cross-product matrices."""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import ThreadpoolController

from .exceptions import InvalidContact

FloatArray = NDArray[np.float64]


def as_vector(value: ArrayLike, name: str, size: int = 3, error: type[Exception] = InvalidContact) -> FloatArray:
    """Return ``value`` as a finite float vector of shape ``(size,)``, or raise ``error`` saying what came.

    Parameters
    ----------
    value
        Anything numpy can read as an array.
    name
        The name used in the message (``"position"``...).
    size
        Expected length.
    error
        Exception class raised on a bad value (a subclass of :class:`~egws.exceptions.InvalidInput`).
    """
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":  # strings, booleans and objects are not coordinates
            raise TypeError(raw.dtype)
        arr = raw.astype(float)
    except (TypeError, ValueError) as exn:
        raise error(f"{name} must be {size} numbers, got {value!r}") from exn
    if arr.shape != (size,):
        raise error(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {arr.tolist()}")
    return arr


def unit_vector(value: ArrayLike, name: str, error: type[Exception] = InvalidContact) -> FloatArray:
    """Return ``value`` normalised, after checking it is a finite non-zero vector of shape (3,)."""
    vector = as_vector(value, name, error=error)
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise error(f"{name} must be a non-zero vector, got {vector.tolist()}")
    return vector / norm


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
def _controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded_blas() -> AbstractContextManager[object]:
    """Context in which BLAS runs on one thread.

    The products of egws are small ((1200, 6) by (6, 500)); waking BLAS worker threads for them costs several
    times the product itself, so the ray-shooting pipeline runs them on the calling thread.
    """
    return _controller().limit(limits=1, user_api="blas")
