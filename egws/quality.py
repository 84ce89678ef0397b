r"""The grasp quality Q: the largest force that can push on the weakest facet without breaking the grasp.

Sign convention. A unit force pushing into facet :math:`f` exerts the task wrench :math:`w_f` on the object; to
hold the object the contacts must produce :math:`-w_f`. The facet's scale is

.. math::

    s_f = \max\{s \ge 0 : -s\, w_f \in \mathrm{GWS}\} \quad [\text{N}],

the largest push [N] on that facet the grasp can resist, and

.. math::

    Q = \min_f s_f, \qquad f^\star = \arg\min_f s_f \ \text{(the weakest facet)}.

A grasp that is not force closure (the origin is not an interior point of the GWS) has :math:`Q = 0`, with the
reason stated in the result, and no weakest facet, point or direction (there is no weakest spot when nothing is
held); its facet scales are still reported.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from numpy.typing import ArrayLike

from .arrays import single_threaded_blas
from .contacts import Contact
from .limits import ForceLimits
from .mesh import MeshLike
from .result import QualityResult
from .shooting import (
    TIE_TOLERANCE,
    TORQUE_LENGTH_RANGE,
    QualityProblem,
    build_quality_problem,
    check_method,
    solve_quality_problem,
)
from .validation import check_cone_edges, check_length

__all__ = [
    "TIE_TOLERANCE",
    "TORQUE_LENGTH_RANGE",
    "QualityProblem",
    "QualityResult",
    "build_quality_problem",
    "check_cone_edges",
    "check_length",
    "check_method",
    "grasp_quality",
    "solve_quality_problem",
]


def grasp_quality(
    mesh: MeshLike,
    contacts: Sequence[Contact],
    *,
    reference: ArrayLike | None = None,
    gws: str = "l1",
    cone_edges: int = 8,
    method: str = "hull",
    torque_length: float | None = None,
    prune: bool = False,
    metrics: bool = True,
    limits: ForceLimits | None = None,
    surface_tolerance: float | None = None,
    flip_normals: bool = False,
    all_facets: bool = False,
    facets: Sequence[int | None] | None = None,
) -> QualityResult:
    r"""Quality Q of a grasp: ray shooting from every facet's task wrench to the grasp wrench space boundary.

    Parameters
    ----------
    mesh
        The object: a mesh file path, a :class:`trimesh.Trimesh`, or an :class:`~egws.mesh.ObjectModel` from
        :func:`~egws.mesh.load_object` (load once, evaluate many grasps: caches live on it).
    contacts
        The contacts, in the mesh's frame (positions [m] on the surface, inward normals, ``max_force`` [N]).
    reference
        Reference point of the torques [m], shape (3,); default the object's centre of mass.
    gws
        ``"l1"`` (shared normal-force budget, the paper's convention) or ``"linf"`` (independent bounds).
    cone_edges
        Edges M of the linearised friction pyramid (``"hull"``, ``"lp"``, and epsilon / volume), 3 to
        :data:`~egws.validation.MAX_CONE_EDGES`.
    method
        A backend of :data:`~egws.backends.BACKENDS`: ``"hull"`` (Qhull facets, vectorised), ``"lp"`` (the
        paper's eq. (5), one LP per facet) or ``"conic"`` (exact Coulomb cones, one SOCP for all facets).
    torque_length
        L [m] of the torque scaling used by epsilon and volume; default
        :meth:`~egws.mesh.ObjectModel.default_torque_length` (Dex-Net's). Q does not depend on it.
    prune
        Evaluate only the facets whose task wrench is a vertex of the TWS hull (the paper's steps 2-3). Q and
        the weakest facet are unchanged; the other facets' forces are ``nan``. The set is computed once per
        object and reference point and cached on the :class:`~egws.mesh.ObjectModel`; it is skipped, with a
        note, where it would keep most facets or cost too much (:func:`~egws.tws.prune_facets`).
    metrics
        Compute Ferrari-Canny epsilon and the GWS volume from the linearised hull. With ``"linf"`` that hull is
        a Minkowski sum whose size grows as :math:`(M + 1)^k`; beyond :data:`~egws.gws.MAX_LINF_SUMS` the metrics
        are skipped with a note (``"lp"``, ``"conic"``) or the call is refused (``"hull"``). ``False`` skips them
        (epsilon and volume are then ``nan``).
    limits
        Linear limits on the contact forces replacing the aggregation's normal-force bounds, for example the
        shared joint torques of :func:`egws.limits.coupled_limits`; ``method="conic"`` only. Epsilon and volume
        still describe the pyramid set of ``gws``.
    surface_tolerance
        Largest distance [m] of a contact from the surface (:func:`egws.surface.check_contacts`); default a
        fraction of the object's size.
    flip_normals
        Reverse a contact normal that points out of the object, with a warning and a note, instead of refusing it.
    all_facets
        Solve every facet exactly with ``"conic"`` (for a heat map). By default the conic backend solves only the
        facets that can still be the weakest (:mod:`egws.backends.screening`): Q, the weakest facet and its ties
        are the same, the other facets' forces are ``nan`` and a note says how many were solved. The hull and LP
        backends always give every facet.
    facets
        The input facet each contact lies on, where known (a closing's contacts): a contact within the surface
        tolerance of its facet, with that facet's inward normal, is accepted without searching the mesh
        (:func:`egws.surface.check_contacts`).

    Returns
    -------
    QualityResult
        Q [N], the weakest facet, point and direction, every facet's force and the classic metrics.

    Raises
    ------
    InvalidInput
        Bad mesh, contacts (off the surface, normals pointing out), reference point, aggregation, method or cone
        size; :class:`~egws.exceptions.ProblemTooLarge` when the hull or the SOCP would be too large to build.
    SolverFailed
        The LP or SOCP solver failed (``"lp"`` and ``"conic"`` only).
    DegenerateHull
        ``"hull"`` on a force-closure grasp whose hull Qhull could not build: Q is unknown (never reported as 0).
    """
    with single_threaded_blas():
        start = time.perf_counter()
        problem = build_quality_problem(
            mesh,
            contacts,
            reference=reference,
            gws=gws,
            cone_edges=cone_edges,
            method=method,
            torque_length=torque_length,
            prune=prune,
            limits=limits,
            surface_tolerance=surface_tolerance,
            flip_normals=flip_normals,
            facets=facets,
        )
        return solve_quality_problem(problem, metrics=metrics, all_facets=all_facets, start=start)
