r"""Checks of user input at the boundary: finite vectors, unit vectors, finite and positive scalars, lengths, counts.

Every check returns the validated value (a float, an int or a float array) or raises an
:class:`~egws.exceptions.InvalidInput` subclass whose message says what was expected and what came, for example
``"position must have shape (3,), got (2,)"``. The exception class is a parameter so that each stage raises its own
(:class:`~egws.exceptions.InvalidContact` for contacts, :class:`~egws.exceptions.InvalidHand` for hands...).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidContact, InvalidInput
from .tolerances import TOL

FloatArray = NDArray[np.float64]

#: Largest number of edges of a linearised friction cone: beyond it the pyramid is no closer to the cone than the
#: exact conic backend, and the hulls grow without bound (200 edges ran out of memory).
MAX_CONE_EDGES = 64


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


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
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        if math.isfinite(float(value @ value)):  # finite entries (the slow path below tells an overflow apart)
            return value.copy()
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
    r"""Return ``value`` normalised, :math:`v / \|v\|`, after checking it is a finite non-zero vector of shape (3,)."""
    vector = as_vector(value, name, error=error)
    norm = math.sqrt(float(vector @ vector))  # what np.linalg.norm computes for a vector, without its dispatch
    if norm < TOL.zero_norm:
        raise error(f"{name} must be a non-zero vector, got {vector.tolist()}")
    return vector / norm


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number (a Python or numpy int or float; booleans are not numbers here)."""
    return not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)


def finite_scalar(value: Any, name: str, error: type[Exception] = InvalidInput, unit: str = "") -> float:
    """Return ``value`` as a finite float, or raise ``error`` (``"roll must be finite [rad], got nan"``).

    Parameters
    ----------
    value
        The value to check.
    name
        The name used in the message.
    error
        Exception class raised on a bad value.
    unit
        Unit shown in the message (``"m"``, ``"N"``...), or ``""``.
    """
    if not is_number(value):
        raise error(f"{name} must be a number{_unit(unit)}, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise error(f"{name} must be finite{_unit(unit)}, got {number!r}")
    return number


def positive_scalar(
    value: Any,
    name: str,
    error: type[Exception] = InvalidInput,
    *,
    allow_zero: bool = False,
    largest: float = math.inf,
    unit: str = "",
) -> float:
    """Return ``value`` as a finite float ``> 0`` (or ``>= 0`` with ``allow_zero``) and ``<= largest``.

    Parameters
    ----------
    value
        The value to check.
    name
        The name used in the message.
    error
        Exception class raised on a bad value.
    allow_zero
        Accept 0.
    largest
        Largest accepted value (same unit as ``value``).
    unit
        Unit shown in the message (``"kg"``...), or ``""``.

    Raises
    ------
    InvalidInput
        (or ``error``) ``"mass must be finite and > 0 [kg], got -1.0"``, ``"friction must be at most 1000, got ..."``.
    """
    if not is_number(value):
        raise error(f"{name} must be a number{_unit(unit)}, got {value!r}")
    number = float(value)
    bound_ok = number >= 0.0 if allow_zero else number > 0.0
    if not math.isfinite(number) or not bound_ok:
        expected = ">= 0" if allow_zero else "> 0"
        raise error(f"{name} must be finite and {expected}{_unit(unit)}, got {number!r}")
    if number > largest:
        raise error(f"{name} must be at most {largest:g}{_unit(unit)}, got {number!r}")
    return number


def check_length(value: Any, name: str = "torque_length", error: type[Exception] = InvalidInput) -> float:
    """Return ``value`` as a finite length ``> 0`` [m], else raise ``error``."""
    if not is_number(value):
        raise error(f"{name} must be a number [m], got {value!r}")
    if not math.isfinite(float(value)) or value <= 0:
        raise error(f"{name} must be a finite length > 0 [m], got {value!r}")
    return float(value)


def check_count(
    value: Any, name: str, *, smallest: int = 1, largest: int | None = None, error: type[Exception] = InvalidInput
) -> int:
    """Return ``value`` as an int in ``[smallest, largest]``, else raise ``error``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < smallest:
        raise error(f"{name} must be an integer >= {smallest}, got {value!r}")
    if largest is not None and value > largest:
        raise error(f"{name} must be at most {largest}, got {value!r}")
    return int(value)


def check_cone_edges(cone_edges: Any, error: type[Exception] = InvalidInput) -> int:
    """Return ``cone_edges`` as an int in ``[3, MAX_CONE_EDGES]``, else raise ``error``.

    Above :data:`MAX_CONE_EDGES` the message names the exact cone (``method="conic"``) as the cheaper option.
    """
    edges = check_count(cone_edges, "cone_edges", smallest=3, error=error)
    if edges > MAX_CONE_EDGES:
        raise error(
            f"cone_edges must be at most {MAX_CONE_EDGES}, got {edges}; for a finer cone use method='conic', "
            "which uses the exact friction cone"
        )
    return edges


def check_choice(value: Any, name: str, choices: Any, error: type[Exception] = InvalidInput) -> str:
    """Return ``value`` if it is one of ``choices`` (an iterable of names), else raise ``error`` listing them."""
    names = tuple(choices)
    if not isinstance(value, str) or value not in names:
        raise error(f"{name} must be one of {', '.join(names)}, got {value!r}")
    return value
