r"""Candidate sampling: the uniform lattice (approaches evenly over the sphere, random rolls) or guided approaches.

:data:`SAMPLERS`: ``"lattice"`` (below) or ``"guided"`` (:mod:`~egws.planning.guided`: approaches from the object's
surface normals, principal axes and antipodal pairs, rolls across the object's local width; it needs the closing
scene, for the object and the hand's preshapes).

Directions come from a Fibonacci sphere turned by a random rotation drawn from the seed, so every seed gives an
even cover and different seeds give different covers. Candidate :math:`k` of preshape :math:`p` draws its roll,
standoff and offset from its own generator seeded with ``(seed, p, k)``: the same arguments give the same
candidates on every machine, and any slice of them can be made alone (a dataset makes them chunk by chunk).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..contacts import tangent_basis
from ..exceptions import InvalidInput
from ..sphere import fibonacci_sphere
from ..validation import check_choice, check_count
from .candidates import DEFAULT_STANDOFF, Candidate

__all__ = ["SAMPLERS", "fibonacci_sphere", "random_rotation", "sample_candidates"]

#: Candidate samplers: name -> what it does.
SAMPLERS: dict[str, str] = {
    "lattice": "approaches evenly over the sphere through the centre of mass, random rolls and offsets",
    "guided": "approaches from surface normals, principal axes and antipodal pairs, rolls across the local width",
}


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation matrix drawn uniformly from SO(3) (a unit quaternion from four normal deviates), shape (3, 3)."""
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def sample_candidates(
    count: int,
    preshapes: Sequence[str] = ("spherical",),
    *,
    seed: int = 0,
    standoff: tuple[float, float] | None = None,
    max_offset: float = 0.0,
    start: int = 0,
    stop: int | None = None,
    sampler: str = "lattice",
    scene: Any = None,
    friction: float = 0.5,
    surface_offset: float = 0.5,
) -> tuple[Candidate, ...]:
    r"""``count`` candidates per preshape: approaches over the sphere, random rolls, standoffs and offsets.

    For preshape :math:`p` the approach directions are the :func:`fibonacci_sphere` of ``count`` points turned by
    the :func:`random_rotation` of the generator seeded with ``(seed, p)``. Candidate :math:`k` gets, from the
    generator seeded with ``(seed, p, k)``, a roll :math:`\rho \sim U[0, 2\pi)`, a standoff
    :math:`\epsilon \sim U[\epsilon_0, \epsilon_1]` and a lateral offset uniform over the disc of radius
    :math:`r_{\max}` = ``max_offset`` in the plane normal to its approach :math:`a`:
    :math:`o = r (\cos\theta\, t_1 + \sin\theta\, t_2)`, :math:`r = r_{\max}\sqrt{u}`, :math:`\theta \sim U[0, 2\pi)`,
    :math:`(t_1, t_2)` the tangents of :func:`egws.contacts.tangent_basis`.

    Parameters
    ----------
    count
        Candidates per preshape, >= 1.
    preshapes
        Preshape names, at least one.
    seed
        Seed (an integer >= 0); the result depends only on the arguments.
    standoff
        Range :math:`[\epsilon_0, \epsilon_1]` [m] of the gap between hand and object at the start pose
        (``None``: the sampler's own, 1 mm for the lattice, :func:`~egws.planning.guided.guided_standoff` for the
        guided sampler).
    max_offset
        Radius :math:`r_{\max}` [m] of the disc of lateral offsets (0: every approach line goes through the centre
        of mass).
    start, stop
        Slice of the ``count * len(preshapes)`` candidates to make (default all): the same candidates as the
        slice of the whole tuple.
    sampler
        A key of :data:`SAMPLERS`. ``"guided"`` needs ``scene`` and ignores ``max_offset`` (its offsets follow
        the object).
    scene
        The :class:`~egws.closing.ClosingScene` (hand and object) of a guided sampler.
    friction
        Friction coefficient of the guided antipodal test (:mod:`~egws.planning.guided`).
    surface_offset
        Largest fraction of a surface point's lateral offset a guided surface approach keeps (0: through the
        centre of mass).

    Returns
    -------
    tuple of Candidate
        Preshape by preshape, then in lattice order.

    Raises
    ------
    InvalidInput
        ``count`` < 1, no preshape, a negative seed, a bad standoff range or a negative offset radius, an unknown
        sampler, or a guided sampler without a scene.
    """
    n, names, gaps, radius = _checked(count, preshapes, seed, standoff, max_offset, sampler, scene)
    total = n * len(names)
    first, last, _ = slice(start, stop).indices(total)
    out: list[Candidate] = []
    for p in range(first // n, (last - 1) // n + 1 if last > first else first // n):
        k0, k1 = max(first - p * n, 0), min(last - p * n, n)
        if sampler == "guided":
            out += _guided(scene, names[p], p, range(k0, k1), int(seed), gaps, friction, surface_offset)
            continue
        out += _lattice(n, names[p], p, range(k0, k1), int(seed), gaps or (DEFAULT_STANDOFF,) * 2, radius)
    return tuple(out)


def _checked(
    count: int,
    preshapes: Sequence[str],
    seed: int,
    standoff: tuple[float, float] | None,
    max_offset: float,
    sampler: str,
    scene: Any,
) -> tuple[int, tuple[str, ...], tuple[float, float] | None, float]:
    """The checked count, preshape names, standoff range [m] and offset radius [m] (see :func:`sample_candidates`)."""
    check_choice(sampler, "sampler", SAMPLERS)
    if sampler == "guided" and scene is None:
        raise InvalidInput("the guided sampler needs the closing scene (hand and object): pass scene=...")
    n = check_count(count, "count")
    names = tuple(preshapes)
    if not names:
        raise InvalidInput("preshapes must name at least one preshape")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidInput(f"seed must be an integer >= 0, got {seed!r}")
    radius = float(max_offset)
    if not math.isfinite(radius) or radius < 0.0:
        raise InvalidInput(f"max_offset must be finite and >= 0 [m], got {max_offset!r}")
    if standoff is None:
        return n, names, None, radius
    lo, hi = (float(x) for x in standoff)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi < lo:
        raise InvalidInput(f"standoff must be a range 0 <= low <= high [m], got {standoff!r}")
    return n, names, (lo, hi), radius


def _lattice(
    n: int, name: str, p: int, ks: range, seed: int, standoff: tuple[float, float], radius: float
) -> list[Candidate]:
    """Lattice candidates ``ks`` of preshape ``name`` (index ``p``) of ``n``, as :func:`sample_candidates` says."""
    lo, hi = standoff
    rotation = random_rotation(np.random.default_rng((seed, p)))
    directions = fibonacci_sphere(n, np.arange(ks.start, ks.stop)) @ rotation.T
    out = []
    for k, a in zip(ks, directions, strict=True):
        roll, gap, u, theta = np.random.default_rng((seed, p, k)).random(4)
        offset = (0.0, 0.0, 0.0)
        if radius > 0.0:
            t1, t2 = tangent_basis(a)
            angle = 2.0 * math.pi * theta
            offset = tuple(radius * math.sqrt(u) * (math.cos(angle) * t1 + math.sin(angle) * t2))
        out.append(Candidate(name, tuple(a), 2.0 * math.pi * roll, offset, lo + (hi - lo) * gap))
    return out


def _guided(
    scene: Any,
    name: str,
    p: int,
    ks: range,
    seed: int,
    standoff: tuple[float, float] | None,
    friction: float,
    surface_offset: float,
) -> list[Candidate]:
    """Guided candidates ``ks`` of preshape ``name`` (index ``p``), each from the generator ``(seed, p, k)``."""
    from .guided import ObjectGuide, guided_pose, guided_standoff, preshape_guide

    guide = preshape_guide(scene, name)
    shape = ObjectGuide(scene.obj)
    out = []
    for k in ks:
        rng = np.random.default_rng((seed, p, k))
        a, roll, offset, _ = guided_pose(shape, guide, rng, friction, surface_offset)
        gap = rng.random()
        if standoff is None:
            gap = guided_standoff(guide, rng)
        else:
            gap = standoff[0] + (standoff[1] - standoff[0]) * gap
        out.append(Candidate(name, tuple(a), roll, tuple(offset), gap, offset_line=True))
    return out
