"""egws.explain: binding limits, marginal values and gradients against central finite differences, robust Q, refine.

Every derivative is checked against a central difference of a re-solved ray problem (the same facet's scale, so
ties between facets do not make the check one-sided): relative 1e-4 of the gradient's norm where Q is smooth.
"""

from __future__ import annotations

import dataclasses
import io
import json
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import egws
from egws.cli import main
from egws.contacts import Contact
from egws.explain.binding import explain
from egws.explain.gradients import contact_gradient, quality_gradient, soft_min, soft_min_gradient
from egws.explain.hand_gradients import hand_gradient, moved_grasp
from egws.explain.rays import NoWeakestFacet, solve_facets, solve_hull_facet
from egws.explain.refine import refine_pose
from egws.explain.robust import perturbations, robust_quality
from egws.gws import GraspWrenchSpace
from egws.limits import ForceLimits
from egws.mesh import load_object
from egws.objects import object_path
from egws.planning.evaluate import AnalyzerSpec
from egws.quality import grasp_quality
from egws.reproduce import CASES, case_pose

#: Central-difference steps: contact data [m, 1, N] and joint angles / twists [rad, m]. Not smaller: a re-solved
#: scale is accurate to about 1e-8 N, which a step of 1e-6 turns into a 1 % error of a difference quotient.
STEP = 1e-5

#: Relative agreement with the finite differences, of each gradient's norm.
RTOL = 1e-4


def close_to(analytic: Any, numeric: Any, rtol: float = RTOL) -> None:
    """Every entry within ``rtol`` of the larger norm of the two (plus a solver-noise floor of 1e-6)."""
    a, n = np.asarray(analytic, dtype=float), np.asarray(numeric, dtype=float)
    scale = max(float(np.linalg.norm(a)), float(np.linalg.norm(n)))
    np.testing.assert_allclose(a, n, rtol=0.0, atol=rtol * scale + 1e-6)


def central(f: Callable[..., float], *args: Any, step: float = STEP) -> float:
    """:math:`(f(*args, h) - f(*args, -h)) / 2h`."""
    return (f(*args, step) - f(*args, -step)) / (2.0 * step)


@cache
def case(name: str, model: str, method: str = "conic") -> tuple[Any, Any]:
    """The analyzer and evaluated grasp of a reproduce case (``"box pinch"``, ``"cup spherical"``)."""
    obj, preshape = name.split()
    shipped = next(c for c in CASES if c.object == obj and c.grasp == preshape)
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path(obj), method=method, force_model=model)
    return analyzer, analyzer.grasp(preshape, case_pose(analyzer, shipped))


def facet_scale(
    obj: Any, contacts: list[Contact], facet: int, like: GraspWrenchSpace, limits: Any, hull: bool
) -> float:
    """The scale of one facet for other contacts (the same reference, aggregation and torque length)."""
    space = GraspWrenchSpace.build(
        tuple(contacts), like.reference, like.aggregation, like.cone_edges, like.torque_length
    )
    if hull:
        return solve_hull_facet(obj, space, facet).scale
    return solve_facets(obj, space, [facet], limits)[0].scale


def check_contact_gradient(obj: Any, space: GraspWrenchSpace, facet: int, limits: Any, hull: bool) -> None:
    """Positions, normals, friction and (aggregation limits) force bounds against central differences."""
    solution = solve_hull_facet(obj, space, facet) if hull else solve_facets(obj, space, [facet], limits)[0]
    grad = contact_gradient(space, solution)
    base = list(space.contacts)

    def moved(i: int, name: str, e: Any, h: float) -> float:
        contacts = [
            dataclasses.replace(c, **{name: getattr(c, name) + h * e}) if j == i else c for j, c in enumerate(base)
        ]
        return facet_scale(obj, contacts, facet, space, limits, hull)

    position, normal = np.zeros((len(base), 3)), np.zeros((len(base), 3))
    friction, max_force = np.zeros(len(base)), np.zeros(len(base))
    for i in range(len(base)):
        for ax in range(3):
            e = np.eye(3)[ax]
            position[i, ax] = central(moved, i, "position", e)
            normal[i, ax] = central(moved, i, "normal", e)
        friction[i] = central(moved, i, "friction", 1.0)
        max_force[i] = central(moved, i, "max_force", 1.0, step=1e-5)
    close_to(grad.position, position)
    close_to(grad.normal, normal)
    close_to(grad.friction, friction)
    if grad.max_force is not None:
        close_to(grad.max_force, max_force)


def solved(result: Any) -> tuple[GraspWrenchSpace, int]:
    """The space and weakest facet of a force-closure result."""
    assert result.space is not None and result.weakest_facet is not None
    return result.space, int(result.weakest_facet)


def with_tangents(space: GraspWrenchSpace) -> GraspWrenchSpace:
    """The same space with each contact's tangent fixed to its current t1 (a smooth frame under normal changes)."""
    contacts = tuple(dataclasses.replace(c, tangent=c.frame()[0]) for c in space.contacts)
    return GraspWrenchSpace.build(contacts, space.reference, space.aggregation, space.cone_edges, space.torque_length)


# --- binding -------------------------------------------------------------------------------------------------


def test_binding_of_the_coupled_box_pinch() -> None:
    r"""Coupled box pinch: the relations the weakest facet's optimum must satisfy, derived by hand.

    - equilibrium: :math:`\sum_i (F_i, (p_i - c) \times F_i) = -Q\, w_f` (the forces resist a push of Q);
    - the joint torques are :math:`\tau = \sum_i J_i^T F_i`, within the limits, and the binding joints are
      exactly those at a limit; every joint below its limits has zero marginal value (complementarity);
    - Euler: :math:`s` is positively homogeneous of degree 1 in the torque limits :math:`(\ell, u)` (the cones are
      cones), so :math:`\sum_j (u_j\, \partial s/\partial u_j + \ell_j\, \partial s/\partial \ell_j) = s`;
    - a sliding contact has :math:`\|f_t\| = \mu f_n`, an unloaded one :math:`F_i = 0`.
    """
    analyzer, evaluation = case("box pinch", "coupled")
    b = explain(analyzer, evaluation)
    assert b.facet == evaluation.quality.weakest_facet
    assert b.scale == pytest.approx(evaluation.q, rel=1e-6)
    space, _ = solved(evaluation.quality)
    w = egws.tws.task_wrench_space(analyzer.object, space.reference).wrenches[b.facet]
    F = np.asarray(b.contact_forces)
    p = np.array([c.position for c in space.contacts]) - space.reference
    net = np.concatenate([F.sum(axis=0), np.cross(p, F).sum(axis=0)])
    np.testing.assert_allclose(net, -b.scale * w, atol=1e-6 * np.abs(F).max())
    hand = analyzer.hand
    tau, tau_max, tau_min = np.asarray(b.joint_torques), np.asarray(hand.tau_max), np.asarray(hand.tau_min)
    assert np.all(tau <= tau_max + 1e-6) and np.all(tau >= tau_min - 1e-6)
    at_limit = {
        n for n, t, lo, hi in zip(hand.joint_names, tau, tau_min, tau_max, strict=True) if min(hi - t, t - lo) < 1e-4
    }
    d = b.to_dict()
    assert set(d["binding"]["joints"]) == at_limit and at_limit
    free = [j for j, name in enumerate(b.joint_names) if name not in at_limit]
    assert np.abs(b.torque_limit[free]).max() < 1e-6 and np.abs(b.torque_limit_min[free]).max() < 1e-6
    euler = float(b.torque_limit @ tau_max + b.torque_limit_min @ tau_min)
    assert euler == pytest.approx(b.scale, rel=1e-5)
    comp, mu = np.asarray(b.solution.components), np.array([c.friction for c in space.contacts])
    for i in b.sliding_contacts:
        assert np.linalg.norm(comp[i, 1:]) == pytest.approx(mu[i] * comp[i, 0], rel=1e-4)
    for i in b.unloaded_contacts:
        assert np.linalg.norm(F[i]) < 1e-5 * np.abs(F).max()
    assert set(d) >= {"contact_forces", "joint_torques", "binding", "sensitivities"}
    assert len(d["contact_forces"]) == len(evaluation.contacts) == len(d["sensitivities"]["friction"])
    json.dumps(d)


@pytest.mark.parametrize("model", ["coupled", "paper"])
def test_torque_limit_sensitivity_matches_finite_differences(model: str) -> None:
    """dQ/dtau_max,j of the weakest facet against re-evaluating the same grasp with joint j's limit moved."""
    analyzer, evaluation = case("box pinch", model)
    b = explain(analyzer, evaluation)
    hand = analyzer.hand

    def scale(j: int, h: float) -> float:
        upper = np.array(hand.tau_max)
        upper[j] += h
        limits = {n: (float(lo), float(hi)) for n, lo, hi in zip(hand.joint_names, hand.tau_min, upper, strict=True)}
        other = egws.GraspAnalyzer(hand.with_torque_limits(limits), analyzer.object, method="conic", force_model=model)
        e = other.evaluate(evaluation.grasp)
        return solve_facets(other.object, solved(e.quality)[0], [b.facet], e.limits)[0].scale

    numeric = [central(scale, j, step=1e-5) for j in range(hand.nv)]
    close_to(b.torque_limit, numeric)
    assert np.abs(b.torque_limit).max() > 0.05


def test_friction_sensitivity_matches_finite_differences() -> None:
    """dQ/dmu_i per contact (coupled box pinch, the limits held), non-zero only at sliding contacts."""
    analyzer, evaluation = case("box pinch", "coupled")
    b = explain(analyzer, evaluation)
    space = evaluation.quality.space

    def scale(i: int, h: float) -> float:
        contacts = [
            dataclasses.replace(c, friction=c.friction + h) if j == i else c for j, c in enumerate(space.contacts)
        ]
        return facet_scale(analyzer.object, contacts, b.facet, space, evaluation.limits, hull=False)

    close_to(b.friction, [central(scale, i) for i in range(len(space.contacts))])
    assert set(np.flatnonzero(b.friction > 1e-3)) <= set(b.sliding_contacts)  # only a sliding contact gains


def test_paper_hull_binding_uses_the_hull_facet() -> None:
    """A hull result is explained on its own pyramid facet: the scale is its Q and the torques balance its forces."""
    analyzer, evaluation = case("box pinch", "paper", "hull")
    b = explain(analyzer, evaluation)
    assert b.solution.method == "hull"
    assert b.scale == pytest.approx(evaluation.q, rel=1e-9)
    assert b.binding_joints  # the paper's bound of some contact binds through its finger's joints


def test_not_force_closure_has_nothing_to_explain() -> None:
    """A grasp that holds nothing raises NoWeakestFacet (an InvalidInput), never a made-up answer."""
    analyzer, evaluation = case("box pinch", "coupled")
    empty = dataclasses.replace(evaluation, quality=dataclasses.replace(evaluation.quality, weakest_facet=None))
    with pytest.raises(NoWeakestFacet):
        explain(analyzer, empty)
    with pytest.raises(NoWeakestFacet):
        hand_gradient(analyzer, empty)


def test_hold_torques_balance_the_object() -> None:
    """The balancing squeeze (egws.simulate.squeeze reused): a command {joint: N*m} with a zero net wrench."""
    from egws.explain.binding import hold_torques

    analyzer, evaluation = case("box pinch", "coupled")
    squeeze = hold_torques(analyzer, evaluation.grasp)
    assert set(squeeze.joint_torques) == set(analyzer.hand.joint_names)
    assert np.abs(squeeze.net_wrench).max() < 1e-6
    assert squeeze.min_normal_force > 0.0


# --- gradients w.r.t. contacts and limits ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "model", "method"),
    [("box pinch", "paper", "conic"), ("box pinch", "paper", "hull"), ("cup spherical", "paper", "conic")],
)
def test_contact_gradients_of_the_shipped_grasps(name: str, model: str, method: str) -> None:
    """Positions, normals, friction and f_c,max (paper model: the l1 limits) of Q's facet, exact cones and hull."""
    analyzer, evaluation = case(name, model, method)
    q = evaluation.quality
    check_contact_gradient(analyzer.object, *solved(q), None, hull=method == "hull")


def test_contact_gradients_under_coupled_limits() -> None:
    """Coupled box pinch, the limit matrices held, tangents fixed on the contacts (a smooth frame)."""
    analyzer, evaluation = case("box pinch", "coupled")
    q = evaluation.quality
    space, facet = solved(q)
    check_contact_gradient(analyzer.object, with_tangents(space), facet, evaluation.limits, hull=False)


def random_limits(k: int, rng: np.random.Generator) -> ForceLimits:
    """Two coupled rows over k contacts (every coefficient non-zero) with asymmetric bounds."""
    rows = 2
    return ForceLimits(
        rng.uniform(0.02, 0.1, (k, rows)),
        rng.uniform(-0.03, 0.03, (k, rows)),
        rng.uniform(-0.03, 0.03, (k, rows)),
        -rng.uniform(0.5, 1.0, rows),
        rng.uniform(0.5, 1.0, rows),
    )


def test_gradients_of_a_random_four_contact_grasp(box: Any, random_grasps: list[list[Contact]]) -> None:
    """A seeded 4-contact grasp on the 12-facet box: contacts (l1, hull and cones) and every limit datum."""
    contacts = random_grasps[3]
    assert len(contacts) == 4
    obj = load_object(box)
    for method in ("conic", "hull"):
        result = grasp_quality(obj, contacts, method=method, metrics=method == "hull")
        check_contact_gradient(obj, *solved(result), None, hull=method == "hull")
    lp = grasp_quality(obj, contacts, method="lp", metrics=False)  # the LP shoots at the same pyramid set as the hull
    assert quality_gradient(obj, lp).value == pytest.approx(lp.q, rel=1e-6)
    limits = random_limits(4, np.random.default_rng(7))
    result = grasp_quality(obj, contacts, method="conic", limits=limits, metrics=False)
    space, facet = solved(result)
    grad = quality_gradient(obj, result, limits)
    assert grad.value == pytest.approx(result.q, rel=1e-6)
    check_contact_gradient(obj, space, facet, limits, hull=False)

    def scale(name: str, index: tuple[int, ...], h: float) -> float:
        value = np.array(getattr(limits, name))
        value[index] += h
        return solve_facets(obj, space, [facet], dataclasses.replace(limits, **{name: value}))[0].scale

    for name, analytic in (("upper", grad.upper), ("lower", grad.lower)):
        close_to(analytic, [central(scale, name, (r,)) for r in range(2)])
    for name, analytic in (
        ("normal", grad.normal_rows),
        ("tangent1", grad.tangent1_rows),
        ("tangent2", grad.tangent2_rows),
    ):
        numeric = [[central(scale, name, (i, r)) for r in range(2)] for i in range(4)]
        close_to(analytic, numeric)


def test_soft_min_gradient_and_bounds(box: Any, random_grasps: list[list[Contact]]) -> None:
    r""":math:`Q - T \log F \le S_T \le Q`, and :math:`\nabla S_T` (all facets) against central differences."""
    contacts = random_grasps[3]
    obj = load_object(box)
    result = grasp_quality(obj, contacts, method="conic", all_facets=True, metrics=False)
    T = 0.05 * result.q
    value, weights = soft_min(result.facet_forces, T)
    finite = int(np.isfinite(result.facet_forces).sum())
    assert result.q - T * np.log(finite) - 1e-9 <= value <= result.q + 1e-9
    assert weights.sum() == pytest.approx(1.0)
    base, _ = solved(result)
    grad = soft_min_gradient(obj, base, T)
    assert grad.value == pytest.approx(value, rel=1e-6)

    def smooth(i: int, ax: int, field: str, h: float) -> float:
        e = np.eye(3)[ax]
        moved = [
            dataclasses.replace(c, **{field: getattr(c, field) + h * e}) if j == i else c
            for j, c in enumerate(contacts)
        ]
        space = GraspWrenchSpace.build(tuple(moved), base.reference, "l1", 8, base.torque_length)
        return soft_min_gradient(obj, space, T).value

    for field, analytic in (("position", grad.position), ("normal", grad.normal)):  # batched solves: a larger step
        numeric = [[central(smooth, i, ax, field, step=1e-4) for ax in range(3)] for i in range(4)]
        close_to(analytic, numeric)


# --- gradients w.r.t. the hand's configuration and palm pose --------------------------------------------------


@pytest.mark.parametrize(
    ("name", "model", "method"),
    [
        ("box pinch", "coupled", "conic"),
        ("box pinch", "paper", "conic"),
        ("box pinch", "paper", "hull"),
        ("cup spherical", "coupled", "conic"),
    ],
)
def test_hand_gradient_matches_finite_differences(name: str, model: str, method: str) -> None:
    """dQ/dq and dQ/dxi, contacts carried by their links, against re-evaluating the moved grasp (same facet)."""
    analyzer, evaluation = case(name, model, method)
    hand, grasp = analyzer.hand, evaluation.grasp
    grad = hand_gradient(analyzer, evaluation)
    assert grad.value == pytest.approx(evaluation.q, rel=1e-6)

    def scale(kind: str, j: int, h: float) -> float:
        if kind == "q":
            moved = moved_grasp(hand, grasp, q=grasp.q + h * np.eye(hand.nq)[j])
        else:
            moved = moved_grasp(hand, grasp, twist=h * np.eye(6)[j])
        e = analyzer.evaluate(moved)
        space, _ = solved(e.quality)
        if method == "hull":
            return solve_hull_facet(analyzer.object, space, grad.facet).scale
        return solve_facets(analyzer.object, space, [grad.facet], e.limits)[0].scale

    dq = [central(scale, "q", j, step=1e-5) for j in range(hand.nq)]  # 1e-5: above the solver's noise
    dx = [central(scale, "twist", j, step=1e-5) for j in range(6)]
    close_to(grad.joints, dq)
    close_to(grad.twist, dx)


def test_moved_grasp_keeps_contacts_on_their_links() -> None:
    """A pure palm twist moves every contact rigidly; a zero motion changes nothing."""
    analyzer, evaluation = case("box pinch", "coupled")
    grasp = evaluation.grasp
    same = moved_grasp(analyzer.hand, grasp)
    np.testing.assert_allclose([c.position for c in same.contacts], [c.position for c in grasp.contacts], atol=1e-12)
    xi = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    up = moved_grasp(analyzer.hand, grasp, twist=xi)
    np.testing.assert_allclose(
        [c.position for c in up.contacts], [np.asarray(c.position) + xi[:3] for c in grasp.contacts], atol=1e-12
    )


# --- robust Q and refine -------------------------------------------------------------------------------------


def test_perturbations_are_seeded_per_sample() -> None:
    """The first samples of a larger draw are the same samples (one child seed each)."""
    a = perturbations(3, (1.0, 1.0), (0.4, 0.6), seed=5)
    b = perturbations(5, (1.0, 1.0), (0.4, 0.6), seed=5)
    np.testing.assert_array_equal(a[0], b[0][:3])
    assert np.all((b[1] >= 0.4) & (b[1] <= 0.6))


def test_robust_quality_is_deterministic_over_workers() -> None:
    """The same seed gives the same samples and statistics with one worker and with two."""
    spec = AnalyzerSpec(object="box", method="conic", force_model="coupled", gravity=False)
    analyzer, _ = case("box pinch", "coupled")
    pose = case_pose(analyzer, CASES[0])
    kwargs: dict[str, Any] = {"pose_noise": (0.5, 0.5), "friction_range": (0.4, 0.6), "samples": 4, "seed": 11}
    one = robust_quality(spec, "pinch", pose, workers=1, **kwargs)
    two = robust_quality(spec, "pinch", pose, workers=2, **kwargs)
    np.testing.assert_array_equal(one.samples, two.samples)
    assert one.to_dict() == two.to_dict()
    assert one.nominal == pytest.approx(case("box pinch", "coupled")[1].q)
    # each sample re-derived here: the documented draw, T exp(xi_j) by Pinocchio's exp6, a fresh analyzer at mu_j
    twists, frictions = perturbations(4, (0.5, 0.5), (0.4, 0.6), seed=11)
    np.testing.assert_array_equal(one.twists, twists)
    np.testing.assert_array_equal(one.frictions, frictions)
    for twist, mu, q in zip(twists, frictions, one.samples, strict=True):
        moved = pose @ pin.exp6(pin.Motion(twist[:3], twist[3:])).homogeneous
        fresh = egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), friction=float(mu), force_model="coupled")
        assert q == pytest.approx(fresh.evaluate(fresh.close("pinch", moved)).q, rel=1e-7, abs=1e-9)
    assert one.mean == pytest.approx(float(np.mean(one.samples)))
    assert one.force_closure_probability == np.mean(np.asarray(one.samples) > 0.0)


@pytest.mark.parametrize("model", ["paper", "coupled"])
def test_refine_improves_the_reproduce_box_pinch(model: str) -> None:
    r"""From egws reproduce's box pinch pose, two steps of at most 2 mm and 2 deg each (the twist
    :math:`\log(T_{k+1} T_k^{-1})` by Pinocchio), every recorded Q the one a fresh analyzer finds by re-closing the
    hand at the recorded pose, and Q rising."""
    analyzer, evaluation = case("box pinch", model, "hull" if model == "paper" else "conic")
    result = refine_pose(analyzer, "pinch", evaluation.grasp.palm_pose, steps=2)
    q = np.array(result.qualities)
    assert len(q) == len(result.poses) == len(result.moves) + 1 == 3
    np.testing.assert_array_equal(result.poses[0], evaluation.grasp.palm_pose)
    fresh = case("box pinch", model, "hull" if model == "paper" else "conic")[0]
    for pose, recorded in zip(result.poses, q, strict=True):
        assert fresh.evaluate(fresh.close("pinch", pose)).q == pytest.approx(recorded, rel=1e-9)
    for before, after in zip(result.poses[:-1], result.poses[1:], strict=True):
        twist = pin.log6(after @ np.linalg.inv(before)).np
        assert np.linalg.norm(twist) > 0.0 and np.linalg.norm(twist[:3]) <= 2e-3 * (1 + 1e-9)
        assert np.linalg.norm(twist[3:]) <= np.radians(2.0) * (1 + 1e-9)
    assert np.all(np.diff(q) > 0.0) and result.improvement == pytest.approx(q[-1] - q[0])
    assert result.evaluation.q == pytest.approx(q[-1])
    lean = refine_pose(analyzer, "pinch", evaluation.grasp.palm_pose, steps=2, metrics=False)  # as the planner runs it
    np.testing.assert_array_equal(lean.poses, result.poses)
    assert lean.qualities == result.qualities and np.isnan(lean.evaluation.quality.epsilon)
    given = analyzer.grasp("pinch", evaluation.grasp.palm_pose, metrics=False)  # the start evaluation, not made again
    reused = refine_pose(analyzer, "pinch", evaluation.grasp.palm_pose, steps=2, metrics=False, start=given)
    assert reused.qualities == result.qualities and reused.closings == lean.closings - 1


# --- command line ---------------------------------------------------------------------------------------------


def run_cli(*argv: str) -> dict[str, Any]:
    out = io.StringIO()
    assert main(list(argv), out=out) == 0
    data: dict[str, Any] = json.loads(out.getvalue())
    return data


def test_cli_refine_and_robust_json() -> None:
    """``egws refine --json`` and ``egws robust --json`` on the box pinch (one step, three samples)."""
    grasp = ["--object", "box", "--grasp", "pinch", "--roll", "90"]
    refined = run_cli("refine", *grasp, "--steps", "1", "--json")
    assert refined["final_q"] >= refined["start_q"] > 0.0 and len(refined["q_per_step"]) <= 2
    robust = run_cli(
        "robust",
        *grasp,
        "--pose-noise",
        "0.3,0.3",
        "--friction-range",
        "0.4,0.6",
        "--samples",
        "3",
        "--seed",
        "2",
        "--json",
    )
    assert robust["samples"] == 3 and len(robust["sample_q"]) == 3
    assert robust["nominal_q"] == pytest.approx(refined["start_q"])


def test_motor_rows_are_refused_not_misnamed() -> None:
    """Under torque_model='motors' the limit rows are motors: explain says so instead of naming them as joints."""
    from egws.exceptions import InvalidInput
    from egws.explain.binding import weakest_binding

    analyzer = egws.GraspAnalyzer(egws.barrett_hand(), object_path("box"), force_model="coupled", torque_model="motors")
    evaluation = analyzer.evaluate(case("box pinch", "coupled")[1].grasp)
    with pytest.raises(InvalidInput, match="motor"):
        explain(analyzer, evaluation)
    assert weakest_binding(analyzer, evaluation) is None


def test_cli_evaluate_json_has_the_weakest_facets_binding() -> None:
    """``egws evaluate --json``: contact forces (one per contact), joint torques, binding, sensitivities."""
    data = run_cli("evaluate", "--object", "box", "--grasp", "pinch", "--roll", "90", "--json")
    assert len(data["contact_forces"]) == len(data["contacts"]) == len(data["sensitivities"]["friction"])
    assert set(data["joint_torques"]) == set(egws.barrett_hand().joint_names)
    assert data["binding"]["joints"] and set(data["binding"]["joints"]) <= set(data["sensitivities"]["torque_limit"])
    net = np.array(data["contact_forces"]).sum(axis=0)  # = -Q w_f: opposite to the push's force part
    push = np.array(data["direction"][:3])
    assert float(net @ push) < 0.0 and np.linalg.norm(np.cross(net, push)) < 1e-6 * np.linalg.norm(net)


def test_the_picture_marks_the_sliding_contacts_and_binding_joints(tmp_path, monkeypatch) -> None:
    """render_grasp(binding=...) labels each sliding contact and lists the joints at a torque limit."""
    from egws.explain.binding import weakest_binding
    from egws.plotting import drawing, render_grasp

    analyzer, evaluation = case("box pinch", "coupled")
    binding = weakest_binding(analyzer, evaluation)
    assert binding is not None and binding.binding_joints and binding.sliding_contacts
    seen: dict[str, Any] = {}
    original = drawing.summary

    def spy(picture, weak):
        seen.update(labels=list(picture.labels), info=list(picture.info))
        return original(picture, weak)

    monkeypatch.setattr("egws.plotting.grasp.summary", spy)
    path = render_grasp(analyzer.hand, analyzer.object, evaluation, tmp_path / "b.png", binding=binding)
    assert path.stat().st_size > 0
    assert all(seen["labels"][k].endswith(" sliding") for k in binding.sliding_contacts)
    joints = next(line for line in seen["info"] if line.startswith("binding "))
    assert all(joint in joints for joint, _ in binding.binding_joints)
