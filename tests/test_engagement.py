"""Continuous contact engagement: the weight function, the weighted limits, the converged closing, Q under rounding."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from egws import GraspAnalyzer
from egws.closing import DEFAULT_TOLERANCE, ClosingScene, engagement
from egws.closing.engagement import (
    DEFAULT_ENGAGEMENT_BAND,
    ENGAGEMENT_LAWS,
    EXPONENTIAL_BAND,
    check_band,
    decay_length,
    engagement_slope,
)
from egws.closing.touch import NORMAL_BLEND, surface_normals
from egws.exceptions import EgwsError, InvalidInput
from egws.hand import barrett_hand
from egws.limits import ForceLimits, engaged_limits
from egws.objects import object_path
from egws.planning import sample_candidates
from egws.tolerances import TOL

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_continuity import relative_change, rounded  # noqa: E402

FULL, BAND = DEFAULT_TOLERANCE, DEFAULT_ENGAGEMENT_BAND


def test_weight_is_one_at_contact_zero_beyond_the_band_and_a_smoothstep_between() -> None:
    """w = 1 up to the tolerance, 0 from the band on; at the middle of (d0, b), x = 1/2: 1 - 3/4 + 1/4 = 1/2."""
    assert engagement(-1e-4, FULL, BAND) == 1.0 and engagement(FULL, FULL, BAND) == 1.0
    assert engagement(BAND, FULL, BAND) == 0.0 and engagement(5e-3, FULL, BAND) == 0.0
    assert engagement(0.5 * (FULL + BAND), FULL, BAND) == pytest.approx(0.5, abs=1e-15)
    gaps = np.linspace(0.0, 2.0 * BAND, 2001)
    w = engagement(gaps, FULL, BAND)
    assert np.all(np.diff(w) <= 0.0) and np.all((w >= 0.0) & (w <= 1.0))


def test_weight_slope_matches_differences_and_vanishes_at_both_ends() -> None:
    """C1: the derivative is -6 x (1 - x) / (b - d0), 0 at both ends; its largest value 1.5 / (b - d0) at x = 1/2."""
    gaps = np.linspace(FULL - 1e-4, BAND + 1e-4, 301)
    h = 1e-9
    fd = (engagement(gaps + h, FULL, BAND) - engagement(gaps - h, FULL, BAND)) / (2.0 * h)
    assert np.allclose(engagement_slope(gaps, FULL, BAND), fd, atol=1e-3 * 1.5 / (BAND - FULL))
    assert engagement_slope(FULL, FULL, BAND) == 0.0 and engagement_slope(BAND, FULL, BAND) == 0.0
    assert float(-engagement_slope(0.5 * (FULL + BAND), FULL, BAND)) == pytest.approx(1.5 / (BAND - FULL))


def test_band_is_validated() -> None:
    """None and 0 mean no engagement; a band must otherwise exceed the tolerance."""
    assert check_band(None, FULL) is None and check_band(0.0, FULL) is None and check_band(1e-3, FULL) == 1e-3
    for bad in (FULL, 5e-5, -1.0, float("nan"), "wide"):
        with pytest.raises(InvalidInput, match="engagement_band"):
            check_band(bad, FULL)
    with pytest.raises(InvalidInput, match="engagement_band"):
        GraspAnalyzer(barrett_hand(), object_path("box"), engagement_band=5e-5)


def test_engagement_is_the_coupled_models_default() -> None:
    """Settings resolve the band to the force model's: 0.5 mm for the coupled model (the registry's literal equals
    the closing's constant), 0 (off) for the paper's, also after replacing the force model; 0 turns it off."""
    from egws.force_models import FORCE_MODELS
    from egws.settings import Settings

    assert FORCE_MODELS["coupled"].engagement_band == DEFAULT_ENGAGEMENT_BAND
    assert Settings().engagement_band == DEFAULT_ENGAGEMENT_BAND
    assert Settings(force_model="paper").engagement_band == 0.0
    assert Settings().replace(force_model="paper").engagement_band == 0.0
    assert Settings(engagement_band=0).engagement_band == 0.0
    analyzer = GraspAnalyzer(barrett_hand(), object_path("box"))
    assert analyzer.scene.engagement_band == DEFAULT_ENGAGEMENT_BAND
    assert GraspAnalyzer(barrett_hand(), object_path("box"), engagement_band=0).scene.engagement_band is None


def test_engaged_limits_divide_each_contacts_rows_by_its_weight() -> None:
    """Rows of contact i over w_i, bounds unchanged, a structural row per fading contact; all 1: the same object."""
    rng = np.random.default_rng(3)
    N, T1, T2 = (rng.normal(size=(3, 4)) for _ in range(3))
    limits = ForceLimits(N, T1, T2, -np.ones(4), np.ones(4))
    assert engaged_limits(limits, np.ones(3)) is limits
    w = np.array([1.0, 0.5, 0.25])
    out = engaged_limits(limits, w, structural=10.0)
    assert np.allclose(out.normal[:, :4] * w[:, None], N) and np.allclose(out.tangent2[:, :4] * w[:, None], T2)
    assert np.array_equal(out.upper[:4], limits.upper) and np.array_equal(out.lower[:4], limits.lower)
    # one structural row f_n <= F w / (1 - w) per contact of weight below 1: 10 N for w = 1/2, 10/3 N for 1/4
    assert np.array_equal(out.normal[:, 4:], [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert not out.tangent1[:, 4:].any() and np.allclose(out.upper[4:], [10.0, 10.0 / 3.0])


def test_surface_normals_take_the_facet_on_the_surface_and_the_direction_above_an_edge() -> None:
    """A corner on a face (offset 0) takes the facet normal; one 0.1 mm above an edge the direction to it."""
    facet = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    offsets = np.array([[0.0, 0.0, 0.0], [1e-4, 0.0, 1e-4]])
    out = surface_normals(offsets, facet)
    assert np.allclose(out[0], [0.0, 0.0, 1.0])
    assert np.allclose(out[1], np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0), atol=10 * NORMAL_BLEND / 1e-4)
    assert np.allclose(np.linalg.norm(out, axis=1), 1.0)


@pytest.fixture(scope="module")
def hand():  # type: ignore[no-untyped-def]
    return barrett_hand()


def test_links_within_the_band_are_weighted_contacts(hand) -> None:  # type: ignore[no-untyped-def]
    """After approach_pose with a 0.3 mm clearance the knuckles sit 0.3 mm above the box top: contacts of weight
    w(0.3 mm) (not contacts without a band, near links instead); a contact's evaluated bound is w times the
    unweighted one."""
    weighted = ClosingScene(hand, object_path("box"), engagement_band=BAND)
    binary = ClosingScene(hand, object_path("box"))
    pose = weighted.approach_pose("pinch", (0.0, 0.0, -1.0), clearance=3e-4)
    g, g0 = weighted.close("pinch", pose), binary.close("pinch", pose)
    knuckles = [c for c in g.contacts if c.link.endswith("knuckle")]
    assert knuckles and not [c for c in g0.contacts if c.link.endswith("knuckle")]
    for c in knuckles:
        assert c.distance == pytest.approx(3e-4, abs=1e-9)
        assert c.engagement == pytest.approx(float(engagement(c.distance, FULL, BAND)), abs=1e-15)
        assert 0.0 < c.engagement < 1.0
    assert all(c.engagement == 1.0 for c in g.contacts if not c.link.endswith("knuckle"))
    analyzer = GraspAnalyzer(hand, object_path("box"), engagement_band=BAND)
    evaluated = analyzer.evaluate(analyzer.close("pinch", pose))
    for c in evaluated.contacts:
        assert 0.0 < c.engagement <= 1.0


def test_a_fading_contact_leaves_q_continuously_at_the_band_edge(hand) -> None:  # type: ignore[no-untyped-def]
    """The box pinch approached to a clearance just inside the 0.5 mm band: the knuckles are contacts of weight
    w(b - 10 um) = 1.9e-3 and w(b - 1 um) = 1.9e-5, and Q comes down to the Q without them (at the band) as the
    weight does: within 5 % at 10 um and 0.1 % at 1 um (a knuckle's structural force fades by the row
    f_n <= F w / (1 - w), :func:`egws.limits.engaged_limits`; without it Q stayed 75 % above until w = 0)."""
    analyzer = GraspAnalyzer(hand, object_path("box"), engagement_band=BAND)

    def q_at(clearance: float) -> tuple[float, list[float]]:
        pose = analyzer.scene.approach_pose("pinch", (0.0, 0.0, -1.0), clearance=clearance)
        result = analyzer.grasp("pinch", pose, metrics=False)
        return result.q, [c.engagement for c in result.grasp.contacts if c.link.endswith("knuckle")]

    q_band, none = q_at(BAND)
    q_10, w_10 = q_at(BAND - 1e-5)
    q_1, w_1 = q_at(BAND - 1e-6)
    assert not none and w_10 and w_1
    assert np.allclose(w_10, float(engagement(BAND - 1e-5, FULL, BAND)), rtol=1e-6)
    assert abs(q_10 - q_band) <= 0.05 * q_band and abs(q_1 - q_band) <= 1e-3 * q_band
    assert abs(q_1 - q_band) < abs(q_10 - q_band)


def test_closing_is_a_function_of_the_pose_under_rounding(hand) -> None:  # type: ignore[no-untyped-def]
    """Each finger stops where its first link's gap reaches half the tolerance, to TOL.gap_root: the final joint
    values of 60 cup candidates move by at most 1e-7 rad when the pose is rounded to 9 significant digits (a change
    of at most 5e-10 m or rad; the lever of a Barrett link is about 0.1 m)."""
    scene = ClosingScene(hand, object_path("cup"), engagement_band=BAND)
    worst = 0.0
    for candidate in sample_candidates(60, ("spherical",), seed=1):
        try:
            pose = np.asarray(candidate.palm_pose(scene))
            g1, g2 = scene.close(candidate.preshape, pose), scene.close(candidate.preshape, rounded(pose, 9))
        except EgwsError:
            continue
        assert g1.links == g2.links
        worst = max(worst, float(np.abs(g1.q - g2.q).max()))
    assert worst <= 1e-7


def test_q_under_rounding_on_the_shipped_objects(hand) -> None:  # type: ignore[no-untyped-def]
    """Q of the force-closure grasps of 60 candidates per shipped object at the pose and at its 9-digit rounding,
    with the default analyzer (engaged): none loses force closure, the median change is below 1e-8 relative and the
    largest within the issue's 1e-6 (measured on 2026-12-24: 51 grasps, median 3.6e-9, largest 8.5e-7 on a cup grasp
    of Q = 2.0e-4 N at the edge of force closure, 9e-8 on the next; 1.4e-6 on 2026-12-23, before the nearest-feature
    search of egws.closing.features; before the exact separation of egws.closing.separation the largest was 1.2e-4, a
    normal over a facet edge turning by a witness error / gap; benchmarks/bench_continuity.py has the 1000-candidate
    figures, docs/closing.md what remains above 1e-6 there)."""
    changes = []
    for name in ("box", "cylinder", "cup", "arbitrary"):
        analyzer = GraspAnalyzer(hand, object_path(name))
        assert analyzer.scene.engagement_band == BAND
        for candidate in sample_candidates(60, ("spherical",), seed=0):
            try:
                pose = np.asarray(candidate.palm_pose(analyzer.scene))
                r1 = analyzer.grasp(candidate.preshape, pose, metrics=False)
            except EgwsError:
                continue
            if not r1.force_closure:
                continue
            r2 = analyzer.grasp(candidate.preshape, rounded(pose, 9), metrics=False)
            assert r2.force_closure
            changes.append(relative_change(r1.q, r2.q))  # relative to the larger: a force-closure Q can be 0
    assert len(changes) >= 40
    assert float(np.median(changes)) <= 1e-8 and max(changes) <= 1e-6
    assert TOL.gap_root <= 1e-12


def test_statics_hold_what_the_evaluation_predicts_with_fading_contacts(hand) -> None:  # type: ignore[no-untyped-def]
    """The box pinch approached to a 0.3 mm clearance has knuckle contacts of weight w(0.3 mm) = 0.5: the coupled
    statics (:func:`egws.simulate.statics.coupled_hold`, the feed-forward torques' SOCP) weigh them as the
    evaluation does (torque rows over w, the structural cap F w / (1 - w)), so the largest force it holds on each
    chosen facet equals egws's coupled facet force; with the weights left out it holds more."""
    from dataclasses import replace

    from egws.simulate.check import Predictions, _loads
    from egws.simulate.statics import coupled_hold, grasp_statics

    analyzer = GraspAnalyzer(hand, object_path("box"))
    grasp = analyzer.close("pinch", analyzer.scene.approach_pose("pinch", (0.0, 0.0, -1.0), clearance=3e-4))
    predictions = Predictions(analyzer, grasp)
    weights = [c.engagement for c in predictions.contacts]
    assert min(weights) == pytest.approx(0.5, abs=1e-6) and max(weights) == 1.0
    statics = grasp_statics(analyzer.hand, grasp, predictions.contacts, 0.5, analyzer.object.center_of_mass)
    unweighted = grasp_statics(
        analyzer.hand,
        grasp,
        [replace(c, engagement=1.0) for c in predictions.contacts],
        0.5,
        analyzer.object.center_of_mass,
    )
    loads = _loads(predictions, "weakest+faces", None)
    assert len(loads) >= 5
    more = 0
    for load in loads:
        held = coupled_hold(statics, load.wrench).scale
        assert held == pytest.approx(load.predicted["coupled"], rel=1e-4)
        more += coupled_hold(unweighted, load.wrench).scale > 1.01 * held
    assert more >= 1


# ------------------------------------------------------------------------------ the exponential law (opt-in)

EXP_BAND = EXPONENTIAL_BAND


def exponential(gap, full, band):  # type: ignore[no-untyped-def]
    return engagement(gap, full, band, "exponential")


def exponential_slope(gap, full, band):  # type: ignore[no-untyped-def]
    return engagement_slope(gap, full, band, "exponential")


def test_exponential_weight_is_one_at_contact_zero_from_the_band_and_exponential_between() -> None:
    """w = 1 up to the tolerance, exactly 0 from the band on, monotone between. With lam = (b - d0) / (phi_c + 1/2)
    and eps = TOL.engagement: at one decay length beyond d0, phi = 1/2; at three, phi = 5/2; w there is
    (e^-phi - eps (1 + phi_c - phi)) / (1 - eps (1 + phi_c)), e^-phi to 2e-4 relative (eps 19 / e^-2.5 = 1.4e-4)."""
    assert exponential(-1e-4, FULL, EXP_BAND) == 1.0 and exponential(FULL, FULL, EXP_BAND) == 1.0
    assert exponential(EXP_BAND, FULL, EXP_BAND) == 0.0 and exponential(2.0 * EXP_BAND, FULL, EXP_BAND) == 0.0
    lam = decay_length(FULL, EXP_BAND)
    assert lam == pytest.approx((EXP_BAND - FULL) / (np.log(1.0 / TOL.engagement) + 0.5), rel=1e-15)
    eps, phi_c = TOL.engagement, np.log(1.0 / TOL.engagement)
    for k, phi in ((1.0, 0.5), (3.0, 2.5)):
        exact = (np.exp(-phi) - eps * (1.0 + phi_c - phi)) / (1.0 - eps * (1.0 + phi_c))
        assert exponential(FULL + k * lam, FULL, EXP_BAND) == pytest.approx(exact, rel=1e-12)
        assert exact == pytest.approx(np.exp(-phi), rel=2e-4)
    gaps = np.linspace(0.0, 1.2 * EXP_BAND, 4001)
    w = exponential(gaps, FULL, EXP_BAND)
    assert np.all(np.diff(w) <= 0.0) and np.all((w >= 0.0) & (w <= 1.0))
    assert np.all(w[gaps < EXP_BAND] > 0.0)


def test_exponential_weight_slope_matches_differences_and_is_continuous_at_the_joins() -> None:
    """C1: the derivative matches central differences everywhere; it is 0 at d0, continuous at one decay length
    (where phi turns from quadratic to linear: (eps - e^-1/2) / (lam (1 - eps (1 + phi_c))) on both sides) and tends
    to 0 at the cut: delta before it, e^-phi - eps = eps (e^(delta / lam) - 1), so w' is about eps delta / lam^2."""
    lam = decay_length(FULL, EXP_BAND)
    gaps = np.linspace(FULL - 1e-4, EXP_BAND + 1e-4, 3001)
    h = 1e-10
    fd = (exponential(gaps + h, FULL, EXP_BAND) - exponential(gaps - h, FULL, EXP_BAND)) / (2.0 * h)
    assert np.allclose(exponential_slope(gaps, FULL, EXP_BAND), fd, rtol=1e-5, atol=1e-6 / lam)
    assert exponential_slope(FULL, FULL, EXP_BAND) == 0.0 and exponential_slope(EXP_BAND, FULL, EXP_BAND) == 0.0
    eps, phi_c = TOL.engagement, np.log(1.0 / TOL.engagement)
    join = [float(exponential_slope(FULL + lam * (1.0 + s), FULL, EXP_BAND)) for s in (-1e-9, 1e-9)]
    assert join == pytest.approx([(eps - np.exp(-0.5)) / lam / (1.0 - eps * (1.0 + phi_c))] * 2, rel=1e-6)
    near_cut = abs(float(exponential_slope(EXP_BAND - 1e-9, FULL, EXP_BAND)))
    assert near_cut == pytest.approx(TOL.engagement * 1e-9 / lam**2, rel=1e-3)


def test_log_derivative_of_the_exponential_weight_is_bounded_by_the_decay_length() -> None:
    """|d ln w / dd| <= (1 / lam) (e^t - 1) / (e^t - 1 - t), t = phi_c - phi, at every gap of weight above the cut
    (from finite differences of ln w, independent of engagement_slope); where w >= 1e-3 (e^t about 1000) that is
    at most 1.0071 / lam (999 / (999 - 6.9)), where w >= 1e-4 at most 1.05 / lam (99 / (99 - 4.6)), and the linear
    part reaches 1 / lam to 1 %. So a Q proportional to a fading link's weight moves by at most 1.0071 |dd| / lam
    relative: 1e-10 m of gap, the rounding of a pose to 9 digits, gives 7.6e-7 at the default band (lam = 0.133 mm;
    the smoothstep's |w'/w| grew as 2 / (b - d))."""
    lam = decay_length(FULL, EXP_BAND)
    phi_c = np.log(1.0 / TOL.engagement)
    gaps = np.linspace(FULL + 1e-6, EXP_BAND - 1e-6, 20001)
    h = 1e-10
    w_plus, w_minus = exponential(gaps + h, FULL, EXP_BAND), exponential(gaps - h, FULL, EXP_BAND)
    keep = w_minus > 0.0
    slope = np.abs(np.log(w_plus[keep]) - np.log(w_minus[keep])) / (2.0 * h)
    u = (gaps[keep] - FULL) / lam
    t = phi_c - np.where(u <= 1.0, 0.5 * u * u, u - 0.5)
    assert np.all(slope <= (np.expm1(t) / (np.expm1(t) - t)) / lam * (1.0 + 1e-4))
    w = exponential(gaps[keep], FULL, EXP_BAND)
    assert slope[w >= 1e-3].max() <= 1.0071 / lam and slope[w >= 1e-4].max() <= 1.05 / lam
    assert slope[w >= 1e-3].max() >= 0.99 / lam
    assert 1e-10 * slope[w >= 1e-3].max() <= 7.6e-7


def test_under_the_exponential_law_a_fading_contact_leaves_q_continuously_as_its_weight(hand) -> None:  # type: ignore[no-untyped-def]
    """The box pinch approached to clearances of d0 + k lam (k = 4, 7, 10 decay lengths): the three knuckles are
    contacts of weight w = e^-(k - 1/2) (3e-2, 1.5e-3, 7.5e-5), and the Q they add to the same grasp without them is
    proportional to w over those three decades (within 20 % of one constant), positive, and at most their structural
    caps F w / (1 - w) (F = 10 N, :func:`egws.limits.engaged_limits`) times sqrt(1 + mu^2): Q leaves continuously,
    about 8e-6 relative at the weight TOL.engagement where the evaluation drops them (measured on 2026-12-24 with the
    3 mm band: 7.5 w to 8.4 w relative)."""
    from dataclasses import replace

    analyzer = GraspAnalyzer(hand, object_path("box"), engagement_law="exponential")
    lam = decay_length(FULL, EXP_BAND)
    ratios = []
    for clearance in (FULL + 4.0 * lam, FULL + 7.0 * lam, FULL + 10.0 * lam):
        grasp = analyzer.close("pinch", analyzer.scene.approach_pose("pinch", (0.0, 0.0, -1.0), clearance=clearance))
        weights = [c.engagement for c in grasp.contacts if c.link.endswith("knuckle")]
        assert len(weights) >= 2 and weights == pytest.approx(
            [float(exponential(clearance, FULL, EXP_BAND))] * len(weights)
        )

        def others(contacts):  # type: ignore[no-untyped-def]
            return tuple(c for c in contacts if not c.link.endswith("knuckle"))

        q = analyzer.evaluate(grasp, metrics=False).q
        q0 = analyzer.evaluate(
            replace(grasp, contacts=others(grasp.contacts), patches=others(grasp.patches)), metrics=False
        ).q
        caps = sum(analyzer.palm_max_force * w / (1.0 - w) for w in weights) * np.sqrt(1.0 + analyzer.friction**2)
        assert 0.0 < q - q0 <= caps
        ratios.append((q - q0) / (q0 * weights[0]))
    assert max(ratios) <= 1.2 * min(ratios)


def test_engagement_laws_are_a_registry_the_settings_and_the_cli_name() -> None:
    """Settings take the law by name (smoothstep by default, with its 0.5 mm band; the exponential law brings its
    2 mm band where the force model engages, and none under the paper's); the CLI's literal names are the registry's;
    an unknown name is refused with the valid ones; with the band off (0) the law is never consulted."""
    from egws.cli.options import ENGAGEMENT_LAW_NAMES
    from egws.settings import Settings

    assert set(ENGAGEMENT_LAW_NAMES) == set(ENGAGEMENT_LAWS)
    assert Settings().engagement_law == "smoothstep" and Settings().engagement_band == DEFAULT_ENGAGEMENT_BAND
    assert Settings(engagement_law="exponential").engagement_band == EXPONENTIAL_BAND
    assert Settings(engagement_law="exponential", force_model="paper").engagement_band == 0.0
    assert Settings(engagement_law="exponential", engagement_band=1e-3).engagement_band == 1e-3
    with pytest.raises(InvalidInput, match="engagement_law must be one of smoothstep, exponential"):
        Settings(engagement_law="linear")
    with pytest.raises(InvalidInput, match="engagement_law"):
        engagement(1e-4, FULL, BAND, "linear")
    analyzer = GraspAnalyzer(barrett_hand(), object_path("box"), engagement_law="exponential")
    assert analyzer.scene.engagement_law == "exponential" and analyzer.scene.engagement_band == EXPONENTIAL_BAND


def test_without_a_band_both_laws_close_the_same_grasp_bit_for_bit(hand) -> None:  # type: ignore[no-untyped-def]
    """Band 0 (the hard rule, the paper model's): the law is never consulted, so the closing and Q of the box pinch
    are equal to the last bit under either law, every weight exactly 1."""
    pose = None
    results = []
    for law in ENGAGEMENT_LAWS:
        analyzer = GraspAnalyzer(hand, object_path("box"), engagement_band=0, engagement_law=law)
        pose = analyzer.scene.approach_pose("pinch", (0.0, 0.0, -1.0)) if pose is None else pose
        results.append(analyzer.grasp("pinch", pose, metrics=False))
    a, b = results
    assert a.q == b.q and a.grasp.contacts == b.grasp.contacts and a.grasp.patches == b.grasp.patches
    assert all(c.engagement == 1.0 for c in a.grasp.contacts)
