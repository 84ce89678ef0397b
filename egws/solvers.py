"""The one adapter between egws and its optimiser: cvxpy problems or standard-form cone programs, by Clarabel."""

from __future__ import annotations

import functools
from collections.abc import Callable, Collection, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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
    import cvxpy as cp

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


@functools.lru_cache(maxsize=64)
def _zero_objective(n: int) -> Any:
    """The empty (n, n) quadratic term of a linear objective, built once per size (Clarabel does not modify it)."""
    import scipy.sparse as sp

    return sp.csc_matrix((n, n))


#: Clarabel cone constructors by the names :func:`solve_standard_form` accepts.
CONES: dict[str, str] = {"zero": "ZeroConeT", "nonneg": "NonnegativeConeT", "soc": "SecondOrderConeT"}


def solve_standard_form(
    q: Any,
    A: Any,
    b: Any,
    cones: Sequence[tuple[str, int]],
    *,
    name: str,
    backend: str | None = None,
    certify: Callable[[Any, float], bool] | None = None,
) -> tuple[Any, Any]:
    r"""Solve a conic program in Clarabel's standard form directly (no modelling layer), a linear objective.

    .. math:: \min_x q^T x \quad\text{s.t.}\quad A x + z = b,\quad z \in \mathcal{K}_1 \times \dots \times \mathcal{K}_m

    Parameters
    ----------
    q
        Objective, shape (n,).
    A
        Constraint matrix, shape (m, n), dense or scipy sparse.
    b
        Right-hand side, shape (m,).
    cones
        ``(kind, size)`` pairs in row order, ``kind`` a key of :data:`CONES` (``"zero"``, ``"nonneg"``, ``"soc"``).
    name, backend
        What the problem is and which backend built it, for :class:`~egws.exceptions.SolverFailed`.
    certify
        For a problem whose conditioning keeps Clarabel from its full tolerances: called with the primal solution
        and the absolute duality gap :math:`|p - d|` when Clarabel reports ``AlmostSolved`` (its reduced
        tolerances met); the solution is accepted when it returns True (the caller's accuracy is certified by the
        gap), else SolverFailed. The primal and dual residuals must also be within Clarabel's reduced feasibility
        tolerance.

    Returns
    -------
    x, z
        Primal solution, shape (n,), and the dual of the constraints, shape (m,).

    Raises
    ------
    SolverFailed
        Clarabel raised or did not report ``Solved`` (status, backend and size carried).
    """
    import clarabel
    import numpy as np
    import scipy.sparse as sp

    A_csc = A if sp.issparse(A) and A.format == "csc" else sp.csc_matrix(A)
    m, n = A_csc.shape

    def failed(status: str, detail: str = "") -> SolverFailed:
        return SolverFailed(name, status, detail, backend=backend, variables=int(n), constraints=int(m))

    unknown = sorted({kind for kind, _ in cones} - set(CONES))
    if unknown:
        raise failed("invalid_data", f"unknown cone kinds {unknown}; known: {', '.join(CONES)}")
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, value in CLARABEL_SETTINGS.items():
        setattr(settings, key, value)
    clarabel_cones = [getattr(clarabel, CONES[kind])(int(dim)) for kind, dim in cones]
    try:
        solver = clarabel.DefaultSolver(
            _zero_objective(n),
            np.asarray(q, dtype=float),
            A_csc,
            np.asarray(b, dtype=float),
            clarabel_cones,
            settings,
        )
        solution = solver.solve()
    except Exception as exn:  # Clarabel raises plain exceptions (PanicException, ValueError) on bad data
        raise failed("solver_error", str(exn)) from exn
    status = str(solution.status)
    if status == "AlmostSolved" and certify is not None:
        gap = abs(float(solution.obj_val) - float(solution.obj_val_dual))
        feasible = max(float(solution.r_prim), float(solution.r_dual)) <= settings.reduced_tol_feas
        if feasible and certify(np.asarray(solution.x, dtype=float), gap):
            status = "Solved"
        else:
            raise failed(status, f"duality gap {gap:.3g} too large for the accuracy asked")
    if status != "Solved":
        raise failed(status)
    return np.asarray(solution.x, dtype=float), np.asarray(solution.z, dtype=float)
