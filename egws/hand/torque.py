r"""Joint torque limits: the URDF effort, overridden by a scalar, a per-joint dict or an array, checked per joint."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..arrays import frozen
from ..exceptions import InvalidHand, LinkNotFound
from ..validation import positive_scalar

__all__ = ["TorqueLimits", "resolve_torque_limits"]

#: Torque limits [N*m] (N for prismatic joints) as a caller may give them: None (each joint's URDF effort
#: :math:`e` as :math:`[-e, e]`), a scalar ``x > 0`` (every joint in :math:`[-x, x]`), a dict ``{joint: x}`` or
#: ``{joint: (tau_min, tau_max)}`` (those joints overridden), or an array (nv,) in joint order; see
#: :func:`resolve_torque_limits`.
TorqueLimits = float | Mapping[str, float | tuple[float, float]] | Sequence[float] | np.ndarray | None


def _positive(value: object, what: str) -> float:
    """A scalar torque limit: a finite number > 0 [N*m]; InvalidHand otherwise."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exn:
        raise InvalidHand(f"{what} must be a number, got {value!r}") from exn
    return positive_scalar(x, what, InvalidHand)


def _interval(value: float | tuple[float, float], what: str) -> tuple[float, float]:
    """Read a torque override as (tau_min, tau_max) [N*m]; a scalar x > 0 means (-x, x)."""
    if np.ndim(value) == 0:
        x = _positive(value, what)
        return -x, x
    pair = np.asarray(value, dtype=float)
    if pair.shape != (2,):
        raise InvalidHand(f"{what} must be a scalar or (tau_min, tau_max), got shape {pair.shape}")
    return float(pair[0]), float(pair[1])


def resolve_torque_limits(
    model: pin.Model, joint_ids: Sequence[int], joint_index: Mapping[str, int], torque_limits: TorqueLimits
) -> tuple[np.ndarray, np.ndarray]:
    r"""Build the torque intervals :math:`[\tau_{\min,j}, \tau_{\max,j}]` [N*m] of every actuated joint.

    Parameters
    ----------
    model
        The kinematic model; its ``effortLimit`` :math:`e_j` gives the default :math:`[-e_j, e_j]`.
    joint_ids
        The actuated joints (model joint indices).
    joint_index
        ``{joint_name: model joint index}`` of the actuated joints, for a dict override.
    torque_limits
        ``None`` (URDF effort), a scalar ``x > 0`` (every joint in :math:`[-x, x]`), a dict
        ``{joint: x}`` or ``{joint: (tau_min, tau_max)}`` (those joints overridden) or an array (nv,).

    Returns
    -------
    tuple of numpy.ndarray
        ``(tau_min, tau_max)``, each shape (nv,), read-only.

    Raises
    ------
    InvalidHand
        A final interval that is not finite with :math:`\tau_{\min} \le 0 \le \tau_{\max}`,
        :math:`\tau_{\min} < \tau_{\max}`; an array of the wrong shape.
    LinkNotFound
        A dict names a joint that is not actuated (``kind="joint"``).
    """
    nv = int(model.nv)
    effort = np.asarray(model.effortLimit, dtype=float).reshape(-1)
    lo, hi = -effort.copy(), effort.copy()
    source = ["URDF effort"] * nv
    if torque_limits is None:
        pass
    elif isinstance(torque_limits, Mapping):
        for joint, value in torque_limits.items():
            if joint not in joint_index:
                raise LinkNotFound(joint, joint_index, kind="joint")
            k = int(model.idx_vs[joint_index[joint]])
            lo[k], hi[k] = _interval(value, f"torque limit of joint {joint!r}")
            source[k] = "torque_limits"
    elif np.ndim(torque_limits) == 0:
        x = _positive(torque_limits, "scalar torque limit")
        lo[:], hi[:] = -x, x
        source = ["torque_limits"] * nv
    else:
        arr = np.asarray(torque_limits, dtype=float)
        if arr.shape != (nv,):
            raise InvalidHand(f"torque_limits array must have shape ({nv},), got {arr.shape}")
        lo, hi = -arr, arr.copy()
        source = ["torque_limits"] * nv
    for j in joint_ids:
        k = int(model.idx_vs[j])
        if not (np.isfinite(lo[k]) and np.isfinite(hi[k]) and lo[k] <= 0.0 <= hi[k] and lo[k] < hi[k]):
            hint = "; pass torque_limits to override it (--torque-limit TAU)" if source[k] == "URDF effort" else ""
            raise InvalidHand(
                f"joint {model.names[j]!r}: {source[k]} gives torque interval [{lo[k]}, {hi[k]}]; "
                f"it must be finite with tau_min <= 0 <= tau_max and tau_min < tau_max "
                f"(an effort limit must be finite and > 0){hint}"
            )
    return frozen(lo), frozen(hi)
