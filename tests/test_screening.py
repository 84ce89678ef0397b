"""The screened exact-cone search gives the full solve's Q, weakest facet and ties (issue 8: fast and exact)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from egws import Contact, grasp_quality, load_object
from egws.backends.screening import cross_polytope_scales, screen_weakest
from egws.backends.socp import build_rays, ray_scales, ray_template, solve_rays
from egws.limits import ForceLimits
from egws.objects import object_path


def surface_grasp(obj, rng: np.random.Generator, count: int) -> list[Contact]:
    """``count`` contacts at random facet centroids, inward normals, random friction and force bounds."""
    facets = rng.choice(obj.facet_count, count, replace=False)
    return [
        Contact(obj.centroids[f], -obj.normals[f], float(rng.uniform(0.3, 0.9)), float(rng.uniform(0.5, 4.0)))
        for f in facets
    ]


def assert_same_weakest(screened, full) -> None:
    assert screened.force_closure == full.force_closure
    assert screened.q == pytest.approx(full.q, rel=1e-6, abs=1e-12)
    if full.force_closure:
        assert screened.weakest_facet in full.weakest_facets
        assert set(screened.weakest_facets) == set(full.weakest_facets)
        solved = ~np.isnan(screened.facet_forces)
        np.testing.assert_allclose(screened.facet_forces[solved], full.facet_forces[solved], rtol=1e-6)


@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_screened_equals_full_on_random_grasps_of_a_sphere(aggregation: str) -> None:
    """A smooth object (every facet's wrench a hull vertex): the bounds, not pruning, must do the work."""
    obj = load_object(trimesh.creation.icosphere(subdivisions=2, radius=0.05))
    rng = np.random.default_rng(8)
    closed = 0
    for _ in range(6):
        contacts = surface_grasp(obj, rng, int(rng.integers(3, 6)))
        kwargs = dict(method="conic", gws=aggregation, metrics=False)
        full = grasp_quality(obj, contacts, all_facets=True, **kwargs)
        screened = grasp_quality(obj, contacts, **kwargs)
        assert_same_weakest(screened, full)
        closed += full.force_closure
    assert closed >= 2  # the comparison ran on held grasps too


def test_screened_equals_full_on_the_paper_box_with_ties() -> None:
    """The demo pinch on the 1200-facet box: a face of tied facets, all of them solved and listed."""
    from egws.cli import DEMO_CONTACTS
    from egws.io import read_contacts

    obj = load_object(object_path("box"))
    contacts = read_contacts(DEMO_CONTACTS)
    full = grasp_quality(obj, contacts, method="conic", metrics=False, all_facets=True)
    screened = grasp_quality(obj, contacts, method="conic", metrics=False)
    assert_same_weakest(screened, full)
    solved = int(np.sum(~np.isnan(screened.facet_forces)))
    assert solved < obj.facet_count / 4
    assert any(f"exact cone forces of {solved} of {obj.facet_count} facets" in n for n in screened.notes)


def test_screened_equals_full_under_torque_limits(make_box_contact) -> None:
    """Arbitrary linear limits (a shared 'joint' coupling two contacts) on a fine box."""
    box = load_object(trimesh.creation.box(extents=[0.08, 0.06, 0.05]).subdivide().subdivide())
    contacts = [
        make_box_contact(0, 1, 0.2, -0.1, 0.5, 1.0),
        make_box_contact(0, -1, -0.3, 0.2, 0.5, 1.0),
        make_box_contact(2, 1, 0.1, 0.1, 0.4, 1.0),
    ]
    k = len(contacts)
    rng = np.random.default_rng(3)
    normal, t1, t2 = rng.normal(size=(k, 2)), 0.3 * rng.normal(size=(k, 2)), 0.3 * rng.normal(size=(k, 2))
    limits = ForceLimits(normal, t1, t2, np.array([-1.5, -2.0]), np.array([1.0, 2.5]))
    full = grasp_quality(box, contacts, method="conic", limits=limits, metrics=False, all_facets=True)
    screened = grasp_quality(box, contacts, method="conic", limits=limits, metrics=False)
    assert_same_weakest(screened, full)


def test_cross_polytope_scale_is_the_hull_scale() -> None:
    """Closed form against Qhull: the cross-polytope conv{a+_i e_i, -a-_i e_i} and 200 random rays."""
    from egws.polytope import compute_polytope

    rng = np.random.default_rng(0)
    plus, minus = rng.uniform(0.5, 2.0, 6), rng.uniform(0.5, 2.0, 6)
    points = np.vstack([np.diag(plus), -np.diag(minus)])
    D = rng.normal(size=(200, 6))
    np.testing.assert_allclose(cross_polytope_scales(D, plus, minus), compute_polytope(points).scales(D), rtol=1e-9)


def test_ray_blocks_solve_a_hand_derived_case() -> None:
    r"""One frictionless contact pushing along +x with :math:`f_n \le 2` N: the ray +x reaches 2, -x nothing.

    With :math:`\mu = 0` the force is :math:`f_n e_x` and the wrench :math:`(f_n, 0, 0, 0, 0, 0)` about the
    contact point: the ray :math:`d = e_x` scales to the bound 2 N, :math:`d = -e_x` to 0, and
    :math:`d = e_y` to 0 (no tangential force).
    """
    Gn = np.array([[1.0, 0, 0, 0, 0, 0]])
    zero = np.zeros((1, 6))
    limits = ForceLimits(np.ones((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.array([-np.inf]), np.array([2.0]))
    template = ray_template((Gn, zero, zero), np.zeros(1), limits, cap=100.0)
    D = np.array([[1.0, 0, 0, 0, 0, 0], [-1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]])
    np.testing.assert_allclose(ray_scales(template, D), [2.0, 0.0, 0.0], atol=1e-7)
    solution = solve_rays(build_rays(template, D[:1]))
    np.testing.assert_allclose(solution.forces[0, 0], [2.0, 0.0, 0.0], atol=1e-7)
    assert solution.limit_duals[0][0, 0] == pytest.approx(1.0 / 1.0, rel=1e-6)  # ds/du = 1 for this ray
    assert screen_weakest(template, D).certified is False  # one contact holds nothing


def test_an_ill_conditioned_sphere_grasp_is_solved_accurately_not_refused() -> None:
    """The issue's 1280-facet icosphere: three contacts whose bounds span 2000x (100, 0.05 and 1 N), mu = 1.

    Clarabel stalls near a 1e-7 relative duality gap on two facets (its default asks 1e-8) and reports
    ``AlmostSolved`` (cvxpy: ``optimal_inaccurate``). The gap bounds each block's error, so the answer is accepted
    when it certifies 1e-6 of the smallest scale: the full solve then runs and agrees with the screened one.
    """
    sphere = load_object(trimesh.creation.icosphere(subdivisions=3, radius=0.05))
    points = np.array(
        [
            [0.00295350689831398, -0.04959257175269369, -0.0040802662878642],
            [0.03588361264329363, 0.03428142673336959, -0.00429340134792697],
            [-0.04915567576590664, 0.00778057960070669, -0.00374304967279565],
        ]
    )
    facets = [773, 1261, 308]
    contacts = [
        Contact(p, -sphere.normals[f], 1.0, bound)
        for p, f, bound in zip(points, facets, (100.0, 0.05, 1.0), strict=True)
    ]
    full = grasp_quality(sphere, contacts, method="conic", metrics=False, all_facets=True)
    screened = grasp_quality(sphere, contacts, method="conic", metrics=False)
    assert full.force_closure and full.q > 0
    assert_same_weakest(screened, full)
    assert np.isfinite(full.facet_forces).sum() > 1000


def test_a_blocked_axis_names_what_the_grasp_cannot_produce(make_box_contact) -> None:
    """One frictionless contact on the +x face pushes along -x only: no force along +x, +-y, +-z, no torque."""
    box = load_object(trimesh.creation.box(extents=[0.08, 0.06, 0.05]))
    result = grasp_quality(box, [make_box_contact(0, 1, 0.0, 0.0, 0.0, 1.0)], method="conic", metrics=False)
    assert result.q == 0.0 and not result.force_closure
    assert result.reason is not None and result.reason.startswith("not force closure: the contact wrenches span only")
    assert "; the contacts can produce " in result.reason
    for missing in ("no force along +x", "no force along +y", "no force along -z", "no torque about +x"):
        assert missing in result.reason
    assert "no force along -x" not in result.reason  # the one thing this contact does


@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_a_ray_that_leaves_at_once_has_scale_zero_not_solver_noise(aggregation: str) -> None:
    """Two antipodal contacts on a box cannot twist it about their line: those facets' forces are exactly 0.

    Clarabel renders such a ray as about 1e-18 N; below :func:`egws.backends.conic.resolution` (1e-6 of the bounds'
    sum) the conic backend reports 0, so a ratio against the prediction is never 1e18.
    """
    from egws.backends.conic import resolution
    from egws.gws import GraspWrenchSpace

    box = load_object(trimesh.creation.box(extents=[0.08, 0.06, 0.05]))
    contacts = [
        Contact(position=[0.04, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], friction=0.5, max_force=10.0),
        Contact(position=[-0.04, 0.0, 0.0], normal=[1.0, 0.0, 0.0], friction=0.5, max_force=10.0),
    ]
    space = GraspWrenchSpace.build(tuple(contacts), np.zeros(3), aggregation, 8, 0.05)
    assert resolution(space) == pytest.approx(1e-6 * 2 * 10.0 * np.sqrt(1.25))
    result = grasp_quality(box, contacts, method="conic", gws=aggregation, metrics=False, all_facets=True)
    forces = np.asarray(result.facet_forces)
    assert not result.force_closure and result.q == 0.0
    assert np.count_nonzero(forces == 0.0) == 8  # the four side faces' facets: a twist about x
    assert np.all(forces[forces > 0.0] > 1e-3)  # the +-x faces' facets: pushes the pinch takes
