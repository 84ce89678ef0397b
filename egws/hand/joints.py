"""The actuated joints of a hand: names, position limits and configurations (neutral, from and to joint values)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..arrays import frozen
from ..exceptions import InvalidHand, InvalidInput, LinkNotFound
from ..validation import as_vector, finite_scalar

__all__ = ["JointSpace"]


class JointSpace:
    """The actuated joints of a model (every joint with one degree of freedom) and their configurations.

    Parameters
    ----------
    model
        The kinematic model; every joint with velocity coordinates must have exactly one (revolute,
        continuous or prismatic).

    Raises
    ------
    InvalidHand
        A joint with several degrees of freedom, or a lower position limit above the upper one.
    """

    def __init__(self, model: pin.Model) -> None:
        joint_ids = [j for j in range(1, model.njoints) if model.nvs[j] > 0]
        for j in joint_ids:
            if model.nvs[j] != 1:
                raise InvalidHand(
                    f"joint {model.names[j]!r} has {model.nvs[j]} degrees of freedom; "
                    "hand joints must have exactly one (revolute, continuous or prismatic)"
                )
        for j in joint_ids:
            lower, upper = model.lowerPositionLimit[model.idx_qs[j]], model.upperPositionLimit[model.idx_qs[j]]
            if not lower <= upper:  # NaN too
                raise InvalidHand(
                    f"joint {model.names[j]!r} has its lower position limit {lower} above its upper {upper}"
                )
        joint_ids.sort(key=lambda j: model.idx_qs[j])
        self._model = model
        self.ids: tuple[int, ...] = tuple(joint_ids)
        self.names: tuple[str, ...] = tuple(model.names[j] for j in joint_ids)
        self.index: dict[str, int] = dict(zip(self.names, self.ids, strict=True))
        self.q_lower = frozen(model.lowerPositionLimit)
        self.q_upper = frozen(model.upperPositionLimit)

    @property
    def nq(self) -> int:
        """Size of the configuration vector ``q``."""
        return int(self._model.nq)

    def joint_id(self, joint: str) -> int:
        """Return the model index of an actuated joint; LinkNotFound(kind="joint") listing the joints if absent."""
        if joint not in self.index:
            raise LinkNotFound(joint, self.names, kind="joint")
        return self.index[joint]

    def check_q(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Validate a configuration: a finite float array of shape (nq,); InvalidInput otherwise."""
        return as_vector(q, "q", self.nq, error=InvalidInput)

    def neutral(self) -> np.ndarray:
        """Return the configuration with every joint at zero, clipped into its position limits, shape (nq,)."""
        model = self._model
        q = np.array(pin.neutral(model), dtype=float)
        for j in self.ids:
            if model.nqs[j] == 1:
                i = model.idx_qs[j]
                q[i] = min(max(q[i], self.q_lower[i]), self.q_upper[i])
        return q

    def q_from_dict(self, values: Mapping[str, float]) -> np.ndarray:
        """Build a configuration (nq,) from ``{joint: value}`` [rad] or [m]; others stay at :meth:`neutral`.

        Raises
        ------
        LinkNotFound
            A name is not an actuated joint (``kind="joint"``).
        InvalidInput
            A value is not a finite number.
        """
        model = self._model
        q = self.neutral()
        for joint, value in values.items():
            j = self.joint_id(joint)
            x = finite_scalar(value, f"value of joint {joint!r}")
            i = model.idx_qs[j]
            if model.nqs[j] == 1:
                q[i] = x
            else:  # unbounded revolute joint stored as (cos, sin)
                q[i : i + 2] = (math.cos(x), math.sin(x))
        return q

    def q_to_dict(self, q: np.ndarray | Sequence[float]) -> dict[str, float]:
        """Return ``{joint: value}`` [rad] (or [m]) of a configuration (nq,), in joint order."""
        model = self._model
        q = self.check_q(q)
        out: dict[str, float] = {}
        for j, joint in zip(self.ids, self.names, strict=True):
            i = model.idx_qs[j]
            out[joint] = float(q[i]) if model.nqs[j] == 1 else math.atan2(q[i + 1], q[i])
        return out

    def outside_limits(self, q: np.ndarray | Sequence[float], tol: float = 1e-12) -> tuple[str, ...]:
        """Return the joints whose value in ``q`` lies more than ``tol`` [rad] (or [m]) outside their limits."""
        model = self._model
        q = self.check_q(q)
        outside = []
        for j, joint in zip(self.ids, self.names, strict=True):
            i = model.idx_qs[j]
            if model.nqs[j] == 1 and not (self.q_lower[i] - tol <= q[i] <= self.q_upper[i] + tol):
                outside.append(joint)
        return tuple(outside)
