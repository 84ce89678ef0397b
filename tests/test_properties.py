"""Invariance properties of Q on random force-closure box grasps (hypothesis, derandomised for reproducible CI)."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from egws import Contact, grasp_quality

PROPERTY = settings(max_examples=25, deadline=None, derandomize=True)

#: The LP backend costs about 1.5 ms per facet and per solve: keep its examples few.
LP_PROPERTY = settings(max_examples=5, deadline=None, derandomize=True)

Spec = tuple[int, int, float, float, float, float, float]

fraction = st.floats(-0.8, 0.8)


@st.composite
def grasp_specs(draw: st.DrawFn, min_contacts: int = 3, max_contacts: int = 5) -> list[Spec]:
    """Contacts on the box's faces as (axis, sign, u, v, mu, max_force, tangent angle); the first two on opposite
    faces of one axis, which makes most draws force closure."""
    count = draw(st.integers(min_contacts, max_contacts))
    axis = draw(st.integers(0, 2))
    specs = []
    for k in range(count):
        ax, sign = (axis, 1 - 2 * k) if k < 2 else (draw(st.integers(0, 2)), draw(st.sampled_from([-1, 1])))
        specs.append(
            (
                ax,
                sign,
                draw(fraction),
                draw(fraction),
                draw(st.floats(0.3, 1.0)),
                draw(st.floats(0.5, 5.0)),
                draw(st.floats(0.0, 2 * np.pi)),
            )
        )
    return specs


rotations = st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3).map(lambda v: Rotation.from_rotvec(v))
translations = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


def build(make_box_contact, specs: list[Spec]) -> list[Contact]:
    return [make_box_contact(*spec) for spec in specs]


def require_closure(result) -> None:
    """Keep only clear force-closure examples (a marginal grasp has Q near 0, where relative checks are noise)."""
    assume(result.force_closure and result.q > 1e-3)


def moved(contact: Contact, R: np.ndarray, t: np.ndarray) -> Contact:
    return dataclasses.replace(
        contact, position=R @ contact.position + t, normal=R @ contact.normal, tangent=R @ contact.tangent
    )


def assert_close(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    np.testing.assert_allclose(a, b, rtol=rtol, atol=0.0)


@PROPERTY
@given(specs=grasp_specs(), rotation=rotations, translation=translations)
def test_rigid_motion_leaves_q_unchanged(box, make_box_contact, specs, rotation, translation) -> None:
    """Rotating and translating the mesh and every contact (position, normal and tangent, so the pyramid turns
    with it) leaves every facet's force unchanged; the facet order is kept, so the weakest facet is too. The default
    torque length changes (the bounding box is axis-aligned) but Q does not depend on it."""
    contacts = build(make_box_contact, specs)
    R, t = rotation.as_matrix(), translation
    mesh = box.copy()
    mesh.apply_transform(np.vstack([np.column_stack([R, t]), [0, 0, 0, 1]]))
    motion = [moved(c, R, t) for c in contacts]
    for method in ("hull", "conic"):
        before = grasp_quality(box, contacts, method=method, metrics=False)
        require_closure(before)
        after = grasp_quality(mesh, motion, method=method, metrics=False)
        assert after.force_closure
        assert_close(after.q, before.q, 1e-6)
        assert_close(after.facet_forces, before.facet_forces, 1e-6)
        assert before.facet_forces[after.weakest_facet] <= before.q * (1 + 1e-6)  # the same facet, or a tie
        np.testing.assert_allclose(after.reference, R @ before.reference + t, atol=1e-12)


@PROPERTY
@given(specs=grasp_specs(), factor=st.floats(0.1, 10.0))
def test_q_scales_with_the_force_bounds(box, make_box_contact, specs, factor) -> None:
    """Multiplying every max_force by c multiplies the GWS, hence every scale and Q, by c (l1 and linf)."""
    contacts = build(make_box_contact, specs)
    stronger = [dataclasses.replace(c, max_force=factor * c.max_force) for c in contacts]
    for method, aggregation in (("hull", "l1"), ("conic", "linf")):
        base = grasp_quality(box, contacts, method=method, gws=aggregation, metrics=False)
        require_closure(base)
        scaled = grasp_quality(box, stronger, method=method, gws=aggregation, metrics=False)
        assert_close(scaled.q, factor * base.q, 1e-6)
        assert_close(scaled.facet_forces, factor * base.facet_forces, 1e-6)


def assert_friction_never_hurts(box, contacts: list[Contact], growth: float, aggregation: str, edges: int) -> None:
    """With the same frame, the pyramid with the larger mu contains the smaller one, so the GWS only grows."""
    base = grasp_quality(box, contacts, gws=aggregation, cone_edges=edges, metrics=False)
    require_closure(base)
    rougher = [dataclasses.replace(c, friction=growth * c.friction) for c in contacts]
    grown = grasp_quality(box, rougher, gws=aggregation, cone_edges=edges, metrics=False)
    assert grown.force_closure
    assert grown.q >= base.q * (1 - 1e-7)
    assert np.all(grown.facet_forces >= base.facet_forces * (1 - 1e-7))


@PROPERTY
@given(specs=grasp_specs(), growth=st.floats(1.0, 3.0))
def test_more_friction_never_lowers_q_l1(box, make_box_contact, specs, growth) -> None:
    assert_friction_never_hurts(box, build(make_box_contact, specs), growth, "l1", 8)


@PROPERTY
@given(specs=grasp_specs(3, 3), growth=st.floats(1.0, 3.0))
def test_more_friction_never_lowers_q_linf(box, make_box_contact, specs, growth) -> None:
    """linf hull with three contacts and M = 4 (more contacts or edges cost seconds per Minkowski hull)."""
    assert_friction_never_hurts(box, build(make_box_contact, specs), growth, "linf", 4)


@LP_PROPERTY
@given(specs=grasp_specs(3, 4))
def test_lp_matches_hull(box, make_box_contact, specs) -> None:
    contacts = build(make_box_contact, specs)
    for aggregation, edges in (("l1", 8), ("linf", 4)):
        if aggregation == "linf" and len(contacts) > 3:
            continue
        hull = grasp_quality(box, contacts, gws=aggregation, cone_edges=edges, method="hull", metrics=False)
        require_closure(hull)
        lp = grasp_quality(box, contacts, gws=aggregation, cone_edges=edges, method="lp", metrics=False)
        assert lp.force_closure
        assert_close(lp.facet_forces, hull.facet_forces, 1e-6)
