"""The one adapter between egws and its optimiser: cvxpy problems solved by Clarabel."""

from __future__ import annotations

from collections.abc import Collection

import cvxpy as cp

from .exceptions import SolverFailed

#: Statuses that carry a usable optimum.
OPTIMAL = ("optimal",)

#: Clarabel settings used for every problem; its defaults (1e-8 gaps) are tight enough for 1e-6 agreement tests.
CLARABEL_SETTINGS: dict[str, float | int] = {}


def problem_size(problem: cp.Problem) -> tuple[int, int]:
    """Scalar variables and scalar constraints (equalities and inequalities, cones counted by size) of ``problem``."""
    metrics = problem.size_metrics
    return int(metrics.num_scalar_variables), int(metrics.num_scalar_eq_constr + metrics.num_scalar_leq_constr)


def solve(problem: cp.Problem, *, name: str, accept: Collection[str] = OPTIMAL, backend: str | None = None) -> str:
    """Solve ``problem`` with Clarabel and return its cvxpy status.

    Parameters
    ----------
    problem
        A cvxpy problem; when it is DPP with Parameters, repeated calls reuse its compiled form.
    name
        What the problem is, for error messages (``"ray LP"``, ``"force bound LP"``...).
    accept
        The statuses the caller knows how to read, for example ``("optimal", "unbounded")`` for a ray LP
        whose unboundedness means a zero scale.
    backend
        The backend that built the problem, carried by :class:`~egws.exceptions.SolverFailed`.

    Returns
    -------
    str
        The cvxpy status, one of ``accept``.

    Raises
    ------
    SolverFailed
        The solver raised, or finished with a status outside ``accept`` (inaccurate, infeasible...). The
        solver's own exception is chained, never leaked.
    """

    def failed(status: str, detail: str = "") -> SolverFailed:
        variables, constraints = problem_size(problem)
        return SolverFailed(name, status, detail, backend=backend, variables=variables, constraints=constraints)

    try:
        problem.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
    except cp.error.SolverError as exn:
        raise failed(problem.status or "solver_error", str(exn)) from exn
    except (ValueError, ArithmeticError) as exn:  # cvxpy raises these on NaN data
        raise failed("invalid_data", str(exn)) from exn
    status = str(problem.status)
    if status not in accept:
        raise failed(status)
    return status
