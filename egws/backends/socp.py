r"""The exact-cone ray problems as Clarabel's standard form, built in blocks from one template and solved in batches.

For each ray direction :math:`d_b` (a row of ``D``; :math:`d = -w_f` for facet :math:`f`), block :math:`b` is

.. math::

    \max\ s_b \quad\text{s.t.}\quad \sum_i G_i f_{b,i} = s_b\, d_b,\quad
    \|(f_{b,i,1}, f_{b,i,2})\| \le \mu_i f_{b,i,n},\quad f_{b,i,n} \ge 0,\quad
    \ell \le L f_b \le u,\quad 0 \le s_b \le \bar s,

with :math:`G_i = [G^n_i\ G^1_i\ G^2_i]` the torque-scaled wrenches of a unit force along contact :math:`i`'s normal
and tangents and :math:`L` the rows of a :class:`~egws.limits.ForceLimits`. The blocks share no variable, so one
program of :math:`B` blocks (objective :math:`\min -\sum_b s_b`) solves :math:`B` rays at once. Clarabel's form is

.. math:: \min q^T x \quad\text{s.t.}\quad A x + z = b,\ z \in \{0\}^{6B} \times \mathbb{R}_+^{mB} \times
    (\mathcal{L}^3)^{kB},

with :math:`x_b = (s_b, f_{b,n}, f_{b,1}, f_{b,2})` of size :math:`1 + 3k`. Building it is a few numpy operations on
the template's nonzeros (no modelling layer), so a batch of 16 rays costs about a millisecond to build and solve.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..arrays import FloatArray
from ..exceptions import SolverFailed
from ..limits import ForceLimits
from ..tolerances import TOL

#: Rays per program when every facet is solved: bounds the memory of one program (about 0.3 MB); 32 to 64 rays
#: solve fastest per ray.
BATCH = 64


@dataclass(frozen=True, eq=False)
class RayTemplate:
    r"""The constraint rows of one block, as nonzeros, and what varies per block (the ray in the equality rows).

    Attributes
    ----------
    rows, cols, vals
        Nonzeros of one block's constraint matrix, row indices local to their section.
    section
        Section (0: equalities, 1: inequalities, 2: second-order cones) of each nonzero.
    sizes
        Rows per block of each section: (6, m, 3k).
    b_ineq
        Right-hand side of the inequality rows, shape (m,).
    contacts
        Number of contacts k; a block has ``1 + 3k`` variables.
    cap
        The cap :math:`\bar s` [N].
    limit_rows
        Index in ``limits`` of each finite limit row, upper bounds first then lower bounds (for reading duals).
    limit_count
        Number of rows r of the limits.
    """

    rows: np.ndarray
    cols: np.ndarray
    vals: FloatArray
    section: np.ndarray
    sizes: tuple[int, int, int]
    b_ineq: FloatArray
    contacts: int
    cap: float
    limit_rows: tuple[np.ndarray, np.ndarray] = field(repr=False)
    limit_count: int = 0

    @property
    def block(self) -> int:
        """Variables per block: the scale and three force components per contact."""
        return 1 + 3 * self.contacts


def ray_template(
    frame_wrenches: tuple[FloatArray, FloatArray, FloatArray], friction: FloatArray, limits: ForceLimits, cap: float
) -> RayTemplate:
    r"""The template of one block (see the module docstring).

    Parameters
    ----------
    frame_wrenches
        :math:`(G^n, G^1, G^2)`, each of shape (k, 6): torque-scaled wrenches of unit forces along each contact's
        normal and tangents.
    friction
        Coulomb coefficients :math:`\mu_i`, shape (k,).
    limits
        Linear force limits (aggregation or joint torques).
    cap
        Upper bound :math:`\bar s` [N] of every scale.
    """
    Gn, G1, G2 = (np.asarray(G, dtype=float) for G in frame_wrenches)
    mu = np.asarray(friction, dtype=float)
    k = Gn.shape[0]
    n = 1 + 3 * k
    equality = np.hstack([np.zeros((6, 1)), Gn.T, G1.T, G2.T])
    L = np.hstack([limits.normal.T, limits.tangent1.T, limits.tangent2.T])  # (r, 3k)
    upper, lower = np.flatnonzero(np.isfinite(limits.upper)), np.flatnonzero(np.isfinite(limits.lower))
    bounded = np.vstack([L[upper], -L[lower]])
    inequality = np.zeros((len(bounded) + 2 + k, n))
    inequality[: len(bounded), 1:] = bounded
    inequality[len(bounded), 0] = 1.0  # s <= cap
    inequality[len(bounded) + 1, 0] = -1.0  # s >= 0
    inequality[len(bounded) + 2 + np.arange(k), 1 + np.arange(k)] = -1.0  # f_n >= 0
    b_ineq = np.concatenate([limits.upper[upper], -limits.lower[lower], [cap, 0.0], np.zeros(k)])
    cone = np.zeros((3 * k, n))
    i = np.arange(k)
    cone[3 * i, 1 + i] = -mu
    cone[3 * i + 1, 1 + k + i] = -1.0
    cone[3 * i + 2, 1 + 2 * k + i] = -1.0
    rows, cols, vals, section = [], [], [], []
    for s, M in enumerate((equality, inequality, cone)):
        r, c = np.nonzero(M)
        rows.append(r)
        cols.append(c)
        vals.append(M[r, c])
        section.append(np.full(len(r), s))
    return RayTemplate(
        rows=np.concatenate(rows),
        cols=np.concatenate(cols),
        vals=np.concatenate(vals),
        section=np.concatenate(section),
        sizes=(6, len(inequality), 3 * k),
        b_ineq=b_ineq,
        contacts=k,
        cap=float(cap),
        limit_rows=(upper, lower),
        limit_count=int(limits.upper.shape[0]),
    )


@dataclass(frozen=True, eq=False)
class RayProgram:
    """A batch of ray blocks in Clarabel's standard form, built and not yet solved (inspect it, then solve it).

    Attributes
    ----------
    template
        The block template.
    directions
        The rays, shape (B, 6).
    A, b, q
        Constraint matrix (CSC), right-hand side and linear objective.
    """

    template: RayTemplate
    directions: FloatArray
    A: sp.csc_matrix = field(repr=False)
    b: FloatArray = field(repr=False)
    q: FloatArray = field(repr=False)

    @property
    def blocks(self) -> int:
        """Number of rays B."""
        return int(self.directions.shape[0])

    @property
    def variables(self) -> int:
        """Scalar variables."""
        return int(self.A.shape[1])

    @property
    def constraints(self) -> int:
        """Scalar constraint rows (cones counted by size)."""
        return int(self.A.shape[0])


def build_rays(template: RayTemplate, directions: FloatArray) -> RayProgram:
    """Stack one block per ray direction (B, 6) into a :class:`RayProgram`.

    The CSC arrays are written directly: a block's nonzeros in column order are its ray's six entries (column 0,
    the equality rows) and the template's entries sorted by column, section and row
    (:func:`_block_order`); every block repeats that pattern with its rows and columns shifted.
    """
    D = np.asarray(directions, dtype=float).reshape(-1, 6)
    B, n = len(D), template.block
    sizes = np.array(template.sizes)
    starts = np.concatenate([[0], np.cumsum(sizes * B)[:-1]])
    order, counts = _block_order(template)
    section = np.concatenate([np.zeros(6, dtype=int), template.section[order]])
    local = np.concatenate([np.arange(6), template.rows[order]])
    blk = np.arange(B)[:, None]
    indices = starts[section][None, :] + blk * sizes[section][None, :] + local[None, :]
    data = np.hstack([-D, np.broadcast_to(template.vals[order], (B, len(order)))])
    indptr = np.concatenate([[0], np.cumsum(np.tile(counts, B))])
    m = int(sizes.sum()) * B
    A = sp.csc_matrix((data.ravel(), indices.ravel(), indptr), shape=(m, n * B))
    b = np.zeros(m)
    b[starts[1] : starts[1] + sizes[1] * B] = np.tile(template.b_ineq, B)
    q = np.zeros(n * B)
    q[np.arange(B) * n] = -1.0
    return RayProgram(template, D, A, b, q)


def _block_order(template: RayTemplate) -> tuple[np.ndarray, np.ndarray]:
    """The template's nonzeros in CSC order (by column, section, row), and each column's count with the ray's six.

    Returns the permutation of the template's nonzeros and the counts, shape (1 + 3k,).
    """
    order = np.lexsort((template.rows, template.section, template.cols))
    counts = np.bincount(template.cols, minlength=template.block)
    counts[0] += 6  # the ray's entries in column 0
    return order, counts


@dataclass(frozen=True, eq=False)
class RaySolution:
    r"""Optimal scales, contact forces and multipliers of a solved :class:`RayProgram`.

    Attributes
    ----------
    scales
        :math:`s_b` [N], shape (B,), ``inf`` where the cap was reached.
    forces
        Contact forces in each contact's frame :math:`(f_n, f_1, f_2)` [N], shape (B, k, 3).
    wrench_duals
        Multipliers :math:`y_b` of the equality rows, shape (B, 6): :math:`\partial s_b / \partial` (a wrench
        added to the grasp's side of the balance).
    limit_duals
        Multipliers of the finite upper and lower limit rows, each shape (B, r): zero where a row is absent.
    cone_duals
        Multipliers of each contact's cone :math:`(\mu_i f_n, f_1, f_2) \in \mathcal{L}^3`, shape (B, k, 3).
    """

    scales: FloatArray
    forces: FloatArray
    wrench_duals: FloatArray
    limit_duals: tuple[FloatArray, FloatArray]
    cone_duals: FloatArray


def solve_rays(program: RayProgram, *, name: str = "conic ray SOCP", backend: str = "conic") -> RaySolution:
    """Solve a :class:`RayProgram` with Clarabel.

    Raises
    ------
    SolverFailed
        Clarabel did not report ``Solved`` (the status, the backend and the program size are carried).
    """
    from ..solvers import solve_standard_form

    t = program.template
    B, n, k = program.blocks, t.block, t.contacts
    cones = [("zero", 6 * B), ("nonneg", t.sizes[1] * B)] + [("soc", 3)] * (k * B)

    def certified(x: FloatArray, gap: float) -> bool:
        # the blocks are independent, so each block's error is at most the total gap: accept it when that is within
        # the relative accuracy asked of the smallest positive scale (ill-conditioned limits stall Clarabel near
        # 1e-7 relative gap, short of its 1e-8 default, with the optimum already that accurate)
        smallest = max(float(np.min(x[::n])), TOL.accuracy * t.cap)
        return gap <= TOL.accuracy * smallest

    x, z = solve_standard_form(program.q, program.A, program.b, cones, name=name, backend=backend, certify=certified)
    X = x.reshape(B, n)
    s = np.clip(X[:, 0], 0.0, None)
    s[s >= t.cap * (1.0 - TOL.cap)] = np.inf
    forces = np.stack([X[:, 1 : 1 + k], X[:, 1 + k : 1 + 2 * k], X[:, 1 + 2 * k :]], axis=2)
    y = z[: 6 * B].reshape(B, 6)
    ineq = z[6 * B : 6 * B + t.sizes[1] * B].reshape(B, t.sizes[1])
    upper, lower = t.limit_rows
    up_duals, lo_duals = np.zeros((B, t.limit_count)), np.zeros((B, t.limit_count))
    up_duals[:, upper] = ineq[:, : len(upper)]
    lo_duals[:, lower] = ineq[:, len(upper) : len(upper) + len(lower)]
    cone = z[6 * B + t.sizes[1] * B :].reshape(B, k, 3)
    return RaySolution(s, forces, y, (up_duals, lo_duals), cone)


def solve_scales(template: RayTemplate, directions: FloatArray) -> FloatArray:
    """Exact scales [N] of the rays (B, 6) in one program, halved where Clarabel stalls.

    A stalled program (``AlmostSolved`` whose duality gap does not certify the accuracy asked, see
    :func:`solve_rays`) is split in two and each half solved again: the gap of a program is the sum of its blocks'
    gaps, so the few ill-conditioned rays end up in programs small enough to certify, or alone. A single ray
    that still cannot be certified raises.

    Raises
    ------
    SolverFailed
        Clarabel failed on a single ray.
    """
    D = np.asarray(directions, dtype=float).reshape(-1, 6)
    try:
        return solve_rays(build_rays(template, D)).scales
    except SolverFailed as exn:
        if exn.status != "AlmostSolved" or len(D) == 1:
            raise
    half = len(D) // 2
    return np.concatenate([solve_scales(template, D[:half]), solve_scales(template, D[half:])])


def ray_scales(template: RayTemplate, directions: FloatArray, *, batch: int = BATCH) -> FloatArray:
    """Exact scales [N] of every ray (N, 6), solved in programs of at most ``batch`` rays (bounded memory)."""
    D = np.asarray(directions, dtype=float).reshape(-1, 6)
    out = np.empty(len(D))
    for start in range(0, len(D), batch):
        out[start : start + batch] = solve_scales(template, D[start : start + batch])
    return out
