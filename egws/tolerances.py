"""Every numerical tolerance of egws in one frozen object, :data:`TOL`, each value with its meaning and unit."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances; use the shared instance :data:`TOL` (fields are documented in the source)."""

    #: Relative tolerance of hull work (dimensionless): offsets below ``hull * scale`` are zero, points closer than
    #: it are merged, singular values below it drop a dimension. ``scale`` is the point set's size in its units.
    hull: float = 1e-9
    #: Relative area / volume below which a facet or a closed mesh is degenerate (dimensionless, times size**2 or **3).
    area: float = 1e-12
    #: Relative tolerance under which two facets' forces tie for the weakest (dimensionless).
    tie: float = 1e-6
    #: An LP optimum below this is zero (dimensionless ray scale).
    lp_zero: float = 1e-12
    #: Smallest usable normal-force bound [N]: a contact at or below it pushes nothing.
    min_force: float = 1e-9
    #: Tolerance of orthonormality / unit-length checks of frames and rotation matrices (dimensionless).
    orthonormal: float = 1e-6
    #: Norm below which a vector is zero (same unit as the vector; directions, normals).
    zero_norm: float = 1e-12
    #: Norm below which a tangent is taken as parallel to the normal (dimensionless, unit vectors).
    parallel: float = 1e-9
    #: Relative gap under which an LP value counts as reaching its cap, i.e. unbounded (dimensionless).
    cap: float = 1e-6
    #: Relative accuracy of an exact-cone scale that a duality gap must certify when Clarabel stalls short of its
    #: own tolerances (dimensionless; the agreement asked of Q between backends and paths).
    accuracy: float = 1e-6
    #: Accuracy [m] of the root-find that stops a closing link at its target gap: the final joint values are a
    #: function of the pose to this gap (coal's distances between convex shapes and triangles are continuous).
    gap_root: float = 1e-12
    #: Engagement weight below which a contact is left out of the evaluation (dimensionless): its capacity is that
    #: fraction of a touching contact's, and its torque rows, divided by the weight, would grow beyond it.
    engagement: float = 1e-6
    #: Relative smallest singular value under which a wrench set is not full-dimensional (dimensionless).
    rank: float = 1e-9


#: The tolerances used by every module.
TOL = Tolerances()
