r"""Robust Q: the quality of a grasp under the pose and friction errors a real robot makes, sampled and re-closed.

Sample :math:`j` perturbs the palm pose in the palm's own frame, :math:`T_j = T \exp(\hat\xi_j)` with
:math:`\xi_j = (\delta_j, \theta_j)`, :math:`\delta_j \sim \mathcal{N}(0, \sigma_t^2 I_3)` [m] and
:math:`\theta_j \sim \mathcal{N}(0, \sigma_r^2 I_3)` [rad] (``pose_noise = (σ_t [mm], σ_r [deg])``), and draws
:math:`\mu_j \sim \mathcal{U}(\mu_{lo}, \mu_{hi})`; the hand is re-closed from the preshape at :math:`T_j` and
:math:`Q_j` [N] evaluated (0 when the perturbed grasp is not force closure). Reported: the mean
:math:`\bar Q`, the 5th percentile :math:`Q_{5\%}` and :math:`P(\text{force closure})` -- Dex-Net's robust
metrics, in newtons. The samples are drawn in the calling process from one seed (one child seed per sample), so
the result does not depend on the worker count; workers are processes (``forkserver``, else ``spawn``), each
building its analyzer once (:func:`egws.planning.evaluate.analyzer_for`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..arrays import FloatArray, frozen
from ..exceptions import InvalidInput
from ..planning.engines import capped_workers, worker_pool
from ..planning.evaluate import AnalyzerSpec, analyzer_for, warm_up

__all__ = ["RobustQuality", "perturbations", "quality_at_friction", "robust_quality"]


@dataclass(frozen=True, eq=False)
class RobustQuality:
    r"""Q over perturbed grasps.

    Attributes
    ----------
    nominal
        Q [N] of the unperturbed grasp at the nominal friction.
    samples
        :math:`Q_j` [N], shape (N,): 0 for a sample that is not force closure or whose start pose intersects
        the object (a collision, counted in :attr:`collisions`).
    frictions
        :math:`\mu_j`, shape (N,).
    twists
        :math:`\xi_j` [m, rad], shape (N, 6), palm frame.
    seed
        The seed.
    """

    nominal: float
    samples: FloatArray
    frictions: FloatArray
    twists: FloatArray
    seed: int
    collisions: int = 0

    @property
    def mean(self) -> float:
        r""":math:`\bar Q` [N]."""
        return float(np.mean(self.samples))

    @property
    def percentile5(self) -> float:
        r""":math:`Q_{5\%}` [N] (linear interpolation between samples)."""
        return float(np.percentile(self.samples, 5.0))

    @property
    def force_closure_probability(self) -> float:
        """Fraction of samples that are force closure (Q > 0)."""
        return float(np.mean(self.samples > 0.0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary with every sample."""
        return {
            "nominal_q": self.nominal,
            "mean_q": self.mean,
            "q_5th_percentile": self.percentile5,
            "force_closure_probability": self.force_closure_probability,
            "samples": len(self.samples),
            "seed": self.seed,
            "start_collisions": self.collisions,
            "sample_q": np.asarray(self.samples).tolist(),
            "sample_friction": np.asarray(self.frictions).tolist(),
        }


def perturbations(
    count: int, pose_noise: tuple[float, float], friction_range: tuple[float, float], seed: int
) -> tuple[FloatArray, FloatArray]:
    r"""The twists :math:`\xi_j` (N, 6) [m, rad] and frictions :math:`\mu_j` (N,): one child seed per sample."""
    mm, deg = (float(v) for v in pose_noise)
    lo, hi = (float(v) for v in friction_range)
    if count < 1 or mm < 0.0 or deg < 0.0 or not 0.0 <= lo <= hi:
        raise InvalidInput(
            f"robust Q needs samples >= 1, pose noise >= 0 and 0 <= lo <= hi, got {count}, {pose_noise}, "
            f"{friction_range}"
        )
    twists, mus = np.zeros((count, 6)), np.zeros(count)
    for j, child in enumerate(np.random.SeedSequence(seed).spawn(count)):
        rng = np.random.default_rng(child)
        twists[j, :3] = rng.normal(0.0, mm * 1e-3, 3)
        twists[j, 3:] = rng.normal(0.0, np.radians(deg), 3)
        mus[j] = rng.uniform(lo, hi)
    return twists, mus


def quality_at_friction(analyzer: Any, evaluation: Any, friction: float) -> float:
    r"""Q [N] of an evaluated grasp with every contact's friction set to ``friction`` (same force limits).

    Neither the paper's bounds :math:`f_{c,\max}` nor the coupled limits depend on :math:`\mu`, so only the
    quality is recomputed.
    """
    from ..quality import grasp_quality

    if not evaluation.contacts:
        return 0.0
    if friction == analyzer.friction:
        return float(evaluation.q)
    contacts = [dataclasses.replace(c, friction=friction) for c in evaluation.contacts]
    result = grasp_quality(
        analyzer.object,
        contacts,
        gws=analyzer.gws,
        cone_edges=analyzer.cone_edges,
        method=analyzer.method,
        limits=evaluation.limits,
        metrics=False,
    )
    return float(result.q)


def _sample(spec: AnalyzerSpec, preshape: str, pose: FloatArray, twist: FloatArray, friction: float) -> float:
    """Q of one perturbed sample (run in a worker); ``nan`` when the perturbed start pose intersects the object."""
    from .hand_gradients import twist_pose

    analyzer = analyzer_for(spec)
    moved = np.asarray(pose) @ twist_pose(np.eye(4), twist)  # T exp(xi): the error in the palm's frame
    try:
        grasp = analyzer.close(preshape, moved)
    except InvalidInput:  # the closing refuses a start pose inside the object: the robot would collide
        return float("nan")
    return quality_at_friction(analyzer, analyzer.evaluate(grasp), friction)


def _chunk(spec: AnalyzerSpec, preshape: str, pose: FloatArray, twists: FloatArray, mus: FloatArray) -> list[float]:
    """Q of several samples (a worker's task)."""
    return [_sample(spec, preshape, pose, t, m) for t, m in zip(twists, mus, strict=True)]


def robust_quality(
    spec: AnalyzerSpec,
    preshape: str,
    pose: FloatArray | Sequence[Sequence[float]],
    *,
    pose_noise: tuple[float, float] = (2.0, 2.0),
    friction_range: tuple[float, float] | None = None,
    samples: int = 32,
    seed: int = 0,
    workers: int = 1,
) -> RobustQuality:
    r"""Robust Q of a grasp (see the module docstring).

    Parameters
    ----------
    spec
        The analyzer recipe (:class:`egws.planning.AnalyzerSpec`: hand, object, force model...).
    preshape
        The preshape the hand closes from.
    pose
        Nominal palm pose in the object frame, shape (4, 4).
    pose_noise
        :math:`(\sigma_t, \sigma_r)` in [mm] and [deg].
    friction_range
        :math:`(\mu_{lo}, \mu_{hi})`; default the spec's friction (no friction error).
    samples, seed
        N and the seed; the same seed gives the same samples and result for any ``workers``.
    workers
        Worker processes (1: this process).

    Raises
    ------
    InvalidInput
        Bad counts, noise or range, or bad analyzer settings.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"workers must be an integer >= 1, got {workers!r}")
    mus_range = (spec.friction, spec.friction) if friction_range is None else friction_range
    twists, mus = perturbations(samples, pose_noise, mus_range, seed)
    T = np.asarray(pose, dtype=float)
    analyzer = analyzer_for(spec)
    nominal = float(analyzer.evaluate(analyzer.close(preshape, T)).q)
    if workers == 1:
        values = _chunk(spec, preshape, T, twists, mus)
    else:
        workers = capped_workers(workers)
        size = max(1, -(-samples // (2 * workers)))
        with worker_pool(workers, warm_up, (spec,)) as pool:  # terminated on Ctrl-C, no process left
            futures = [
                pool.submit(_chunk, spec, preshape, T, twists[i : i + size], mus[i : i + size])
                for i in range(0, samples, size)
            ]
            values = [v for f in futures for v in f.result()]
    q = np.array(values)
    collided = int(np.isnan(q).sum())
    return RobustQuality(nominal, frozen(np.nan_to_num(q, nan=0.0)), frozen(mus), frozen(twists), int(seed), collided)
