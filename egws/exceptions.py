"""Exceptions and warnings of egws: one root, :class:`EgwsError`, and specific subclasses."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class EgwsError(Exception):
    """Root of every error raised by egws on purpose."""


class InvalidInput(EgwsError, ValueError):
    """A value handed to egws has the wrong shape, type or range."""


class InvalidContact(InvalidInput):
    """A contact has a bad position, normal, friction coefficient or force bound."""


class InvalidMesh(InvalidInput):
    """A mesh cannot be read, is empty, holds non-finite vertices, or has no facet of positive area."""


class InvalidHand(InvalidInput):
    """A hand model (URDF, torque limits, finger chains) cannot be used as given."""


class LinkNotFound(InvalidHand, KeyError):
    """A link or frame named by the caller is not in the model.

    Parameters
    ----------
    name
        The name that was asked for.
    available
        The names the model does have.
    """

    def __init__(self, name: str, available: Iterable[str], kind: str = "link") -> None:
        self.name = name
        self.available = sorted(available)
        self.kind = kind
        listed = self.available
        if len(listed) > 40:  # too many to list: the names like the one asked for first
            like = difflib.get_close_matches(name, listed, n=5, cutoff=0.6)
            like += [a for a in listed if name.lower() in a.lower() and a not in like]
            listed = like + [a for a in listed if a not in like][: 40 - len(like)]
        shown = ", ".join(listed) + (" ..." if len(listed) < len(self.available) else "")
        super().__init__(f"{kind} {name!r} is not in the model; available: {shown}")

    def __str__(self) -> str:  # KeyError would otherwise print the repr of the message
        return str(self.args[0])


class SolverFailed(EgwsError):
    """An optimisation problem did not reach a usable solution.

    Parameters
    ----------
    problem
        Which problem failed (for example ``"ray LP"``).
    status
        The status reported by cvxpy / the solver (for example ``"infeasible_inaccurate"``).
    detail
        The solver's own message, if any.
    backend
        The backend that built the problem (``"lp"``, ``"conic"``...), or ``None``.
    variables, constraints
        Size of the problem: scalar variables and scalar constraints, or ``None`` when unknown.
    """

    def __init__(
        self,
        problem: str,
        status: str,
        detail: str = "",
        *,
        backend: str | None = None,
        variables: int | None = None,
        constraints: int | None = None,
    ) -> None:
        self.problem = problem
        self.status = status
        self.detail = detail
        self.backend = backend
        self.variables = variables
        self.constraints = constraints
        msg = f"{problem}: solver returned status {status!r}"
        context = [] if backend is None else [f"backend {backend!r}"]
        if variables is not None and constraints is not None:
            context.append(f"{variables} variables, {constraints} constraints")
        if context:
            msg += f" [{'; '.join(context)}]"
        super().__init__(msg + (f" ({detail})" if detail else ""))


class ProblemTooLarge(InvalidInput):
    """A hull or a conic program would be too large to build; the message names the cheaper option."""


class Interrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (or SIGTERM) after its workers were stopped; the message says what was kept."""


class EgwsWarning(UserWarning):
    """Something was accepted but handled by a documented fallback (for example an open mesh)."""
