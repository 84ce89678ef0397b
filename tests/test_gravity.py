import numpy as np
import pytest

import egws
from egws.gravity import STANDARD_GRAVITY, gravity_load, zero_torque_inscribed_radius
from egws.gws import GraspWrenchSpace


def _face_centre_grasp(gws: str = "l1", mu: float = 0.5, force: float = 2.0) -> GraspWrenchSpace:
    axes = np.vstack([np.eye(3), -np.eye(3)])
    contacts = tuple(egws.Contact(0.03 * e, -e, mu, force) for e in axes)
    return GraspWrenchSpace.build(contacts, np.zeros(3), gws, 4, 0.03)


@pytest.mark.parametrize(
    ("gws", "method"), [("l1", "hull"), ("l1", "lp"), ("l1", "conic"), ("linf", "conic"), ("linf", "lp")]
)
def test_gravity_down_on_the_face_centre_grasp(gws, method):
    """Six face-centre contacts of max_force F = 2 N and mu = 0.5 (mu < 1). Gravity along -z needs the resultant
    +z with zero torque: the -z face contact pushes up with its normal force, up to F (the l1 budget binds, friction
    adds less per unit of budget); with independent bounds (linf) the four side contacts add mu F each through
    friction, paired so that their torques cancel: F (1 + 4 mu) = 3F. The pyramid (hull) has edges along the
    axes here, so it reaches the same values as the exact cones."""
    grasp = _face_centre_grasp(gws)
    result = gravity_load(grasp, [0, 0, -1], mass=0.1, method=method, worst=(gws == "l1"))
    expected = 2.0 if gws == "l1" else 2.0 * (1 + 4 * 0.5)
    assert result.allowable_mass * STANDARD_GRAVITY == pytest.approx(expected, rel=1e-6)
    assert result.safety_factor == pytest.approx(result.allowable_mass / 0.1)


def test_worst_direction_matches_sampling_and_the_hull():
    rng = np.random.default_rng(0)
    contacts = (
        egws.Contact([0.03, 0.015, 0.01], [-1, 0, 0], 0.5, 1.5),
        egws.Contact([0.03, -0.015, 0.01], [-1, 0, 0], 0.5, 1.5),
        egws.Contact([-0.03, 0.0, 0.0], [1, 0, 0], 0.5, 2.5),
    )
    grasp = GraspWrenchSpace.build(contacts, np.zeros(3), "l1", 8, 0.03)
    worst, direction = zero_torque_inscribed_radius(grasp)
    assert direction is not None and worst > 0
    # the worst direction reaches the radius exactly ...
    assert gravity_load(grasp, direction).allowable_mass * STANDARD_GRAVITY == pytest.approx(worst, rel=1e-9)
    # ... and no sampled direction does better than it
    samples = rng.normal(size=(4000, 3))
    samples /= np.linalg.norm(samples, axis=1, keepdims=True)
    W = grasp.scale(np.hstack([samples, np.zeros((4000, 3))]))
    sampled = grasp.polytope.scales(-W)
    assert sampled.min() >= worst * (1 - 1e-9)
    assert sampled.min() <= worst * 1.05


def test_not_force_closure_gives_zero_and_bad_input_is_rejected():
    contacts = (egws.Contact([0.03, 0, 0], [-1, 0, 0], 0.5, 1.0), egws.Contact([-0.03, 0, 0], [1, 0, 0], 0.5, 1.0))
    grasp = GraspWrenchSpace.build(contacts, np.zeros(3), "l1", 8, 0.03)
    result = gravity_load(grasp, [0, 0, -1], mass=0.2)
    assert result.worst_allowable_mass == 0.0 and result.worst_gravity_direction is None
    with pytest.raises(egws.InvalidInput, match="non-zero"):
        gravity_load(grasp, [0, 0, 0])
    with pytest.raises(egws.InvalidInput, match="mass must be finite"):
        gravity_load(grasp, [0, 0, -1], mass=-1.0)
    with pytest.raises(egws.InvalidInput, match="shape"):
        gravity_load(grasp, [0, -1])


def test_gravity_backends_come_from_the_registry_and_limits_need_the_conic_one():
    grasp = _face_centre_grasp("l1")
    with pytest.raises(egws.InvalidInput, match="^method must be one of hull, lp, conic, got 'qhull'$"):
        gravity_load(grasp, [0, 0, -1], method="qhull")
    with pytest.raises(egws.InvalidInput, match="^force limits need method='conic', got method='hull'$"):
        gravity_load(grasp, [0, 0, -1], limits=egws.ForceLimits.l1(grasp.contacts))
    with pytest.raises(egws.InvalidInput, match=r"^gravity must be finite and > 0 \[m/s\^2\], got -9.8$"):
        gravity_load(grasp, [0, 0, -1], gravity=-9.8)


def test_exact_cone_worst_direction_matches_dense_sampling(random_grasps) -> None:
    """The conic worst direction (1024 screened samples, then Nelder-Mead) against 3000 exact directions."""
    from egws.backends import BACKENDS
    from egws.backends.conic import default_cap
    from egws.backends.socp import ray_scales, ray_template
    from egws.gws import GraspWrenchSpace
    from egws.sphere import fibonacci_sphere

    for contacts in random_grasps[:3]:
        space = GraspWrenchSpace.build(tuple(contacts), np.zeros(3), "l1", 8, 0.03)
        worst, direction = BACKENDS["conic"].worst_force(space)
        mu = np.array([c.friction for c in contacts])
        template = ray_template(space.frame_wrenches, mu, space.limits(), default_cap(space))
        U = fibonacci_sphere(3000)
        dense = ray_scales(template, -space.scale(np.hstack([U, np.zeros((len(U), 3))])))
        assert worst <= dense.min() * (1 + 1e-6)
        assert worst >= dense.min() * 0.98  # the dense samples are 0.065 rad apart
        at = ray_scales(template, -space.scale(np.concatenate([direction, np.zeros(3)])[None, :]))[0]
        assert at == pytest.approx(worst, rel=1e-6)
        pyramid, _ = BACKENDS["hull"].worst_force(space)
        assert pyramid <= worst * (1 + 1e-6)  # the inscribed pyramids hold less than the cones


def _one_sided_grasps(random_grasps) -> list[GraspWrenchSpace]:
    """Force-closure grasps and, from the same contacts, grasps that are not (the first contact or two only)."""
    spaces = []
    for contacts in random_grasps:
        for count in (len(contacts), 2, 1):
            for gws in ("l1", "linf"):
                spaces.append(GraspWrenchSpace.build(tuple(contacts[:count]), np.zeros(3), gws, 4, 0.03))
    return spaces


def test_few_rays_without_a_hull_are_the_hull_rays(random_grasps) -> None:
    """A few rays on a space whose hull is not built are LPs on its edges: the hull's scales to 1e-6 of the set's
    reach along each ray, zeros included (rays that leave the set at once), for both aggregations; with the hull
    built the hull answers."""
    from egws.backends.hull import FEW_RAYS, HULL, generator_scales

    rng = np.random.default_rng(5)
    zeros = 0
    for space in _one_sided_grasps(random_grasps):
        W = space.scale(np.hstack([rng.normal(size=(FEW_RAYS, 3)), rng.normal(size=(FEW_RAYS, 3)) * 0.01]))
        fast = HULL.scales(space, W)
        assert not space.hull_built  # answered without Qhull
        hull = space.polytope.scales(-W)
        assert space.hull_built
        reach = len(set(space.generator_groups.tolist())) * np.linalg.norm(space.edges, axis=2).max()
        reach = reach / np.linalg.norm(W, axis=1)
        np.testing.assert_allclose(fast, hull, rtol=0.0, atol=1e-6 * reach.max())
        np.testing.assert_array_equal(fast == 0.0, hull == 0.0)
        zeros += int(np.sum(hull == 0.0))
        np.testing.assert_array_equal(HULL.scales(space, W), hull)  # now from the hull
        np.testing.assert_allclose(generator_scales(space, W), hull, atol=1e-6 * reach.max())
    assert zeros > 10  # the one- and two-contact grasps hold nothing along most rays


@pytest.mark.parametrize("model", ["paper", "coupled"])
def test_certified_zero_gravity_rays_agree_with_the_solvers(model: str) -> None:
    """On sampled cup grasps, a direction that separates every cone and opposes holding the weight
    (holds_nothing_along) gives allowable mass 0 only where the backend's own ray solve finds the ray blocked
    (below 1e-9 of the set's scale); and it settles some of them."""
    from egws.analyzer import GraspAnalyzer
    from egws.backends import BACKENDS
    from egws.closure import holds_nothing_along
    from egws.exceptions import InvalidInput
    from egws.gravity import gravity_wrench
    from egws.hand.registry import load_hand
    from egws.objects import object_path
    from egws.planning import sample_candidates

    analyzer = GraspAnalyzer(load_hand("barrett"), object_path("cup"), force_model=model)
    settled = 0
    for candidate in sample_candidates(60, ("spherical", "pinch"), seed=8):
        try:
            result = analyzer.grasp(candidate.preshape, candidate.palm_pose(analyzer.scene), metrics=False)
        except InvalidInput:
            continue
        if len(result.contacts) < 1:
            continue
        gravity = analyzer.gravity(result, worst=False)
        space = result.quality.space
        W = space.scale(gravity_wrench(np.array([0.0, 0.0, -1.0]))[None, :])
        if holds_nothing_along(space, -W[0]):
            settled += 1
            assert gravity.allowable_mass == 0.0
            solved = float(BACKENDS[analyzer.method].scales(space, W, result.limits)[0])
            assert solved <= 1e-9 * max(1.0, float(np.abs(space.edges).max()))
    assert settled > 0
