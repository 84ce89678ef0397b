"""Grasp quality Q: analytic cube grasps, epsilon, the public vector, the sign convention and backend agreement."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
import trimesh

from egws import (
    Contact,
    GraspWrenchSpace,
    InvalidContact,
    InvalidInput,
    InvalidMesh,
    ProblemTooLarge,
    QualityResult,
    grasp_quality,
    load_object,
)
from egws.arrays import frozen
from egws.backends import scales_conic, scales_hull, scales_lp
from egws.cli import read_contacts
from egws.objects import object_path
from egws.tws import hull_facets, task_wrench_space

#: Half-size a [m] of the analytic cube.
A = 0.05

#: The six face axes e: +x, +y, +z, -x, -y, -z.
AXES = np.vstack([np.eye(3), -np.eye(3)])

BACKENDS = {"hull": scales_hull, "lp": scales_lp, "conic": scales_conic}


def exactly(message: str) -> str:
    return "^" + re.escape(message) + "$"


def six_face_contacts(mu: float, force: float) -> tuple[Contact, ...]:
    """Contacts at the face centres p = a e of the cube of half-size a, inward normals n = -e (default tangents)."""
    return tuple(Contact(A * e, -e, mu, force) for e in AXES)


def face_pushes() -> np.ndarray:
    """Task wrenches of a unit push at each face centre about the centre: [-e; (a e) x (-e)] = [-e; 0], (6, 6)."""
    return np.hstack([-AXES, np.zeros((6, 3))])


@pytest.fixture(scope="module")
def cube_space():
    """Cached :class:`GraspWrenchSpace` of the six-contact cube grasp (M = 4, L = a), so that each Qhull hull
    (seconds for the linf Minkowski sum) is built once per module."""
    cache: dict[tuple[str, float, float], GraspWrenchSpace] = {}

    def get(aggregation: str, mu: float, force: float) -> GraspWrenchSpace:
        key = (aggregation, mu, force)
        if key not in cache:
            cache[key] = GraspWrenchSpace.build(six_face_contacts(mu, force), np.zeros(3), aggregation, 4, A)
        return cache[key]

    return get


def support(space: GraspWrenchSpace, U: np.ndarray) -> np.ndarray:
    r"""Support function :math:`h(u)` of the linearised GWS for rows u of ``U`` (torque-scaled coordinates).

    l1: :math:`h(u) = \max(0, \max_j g_j \cdot u)` over every edge wrench; linf (Minkowski sum of
    :math:`\mathrm{conv}(\{0\} \cup \text{edges}_i)`): :math:`h(u) = \sum_i \max(0, \max_k g_{ik} \cdot u)`.
    """
    per_edge = np.einsum("kmi,ni->nkm", space.edges, U)  # (N, contacts, M)
    if space.aggregation == "l1":
        return np.maximum(0.0, per_edge.max(axis=(1, 2)))
    return np.maximum(0.0, per_edge.max(axis=2)).sum(axis=1)


def assert_support_minimum(space: GraspWrenchSpace, expected: float, seed: int, U: np.ndarray | None = None) -> None:
    """h(u) equals ``expected`` along the directions U (default the pure-torque diagonals
    u = (0, +-1, +-1, +-1)/sqrt(3)), and no sampled unit direction goes below it (epsilon = min_u h(u))."""
    if U is None:
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        U = np.hstack([np.zeros((8, 3)), signs / math.sqrt(3.0)])
    np.testing.assert_allclose(support(space, U), expected, rtol=1e-12)
    R = np.random.default_rng(seed).normal(size=(20000, 6))
    R /= np.linalg.norm(R, axis=1, keepdims=True)
    assert support(space, R).min() >= expected - 1e-12


# --- the six-contact cube -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("backend", "aggregation", "mu", "force"),
    [
        (backend, aggregation, mu, force)
        for backend in BACKENDS
        for aggregation in ("l1", "linf")
        for mu, force in ((0.5, 1.0), (0.3, 2.5))
        # the linf hull of six pyramids (15625 vertex sums) is refused, see the next test; the hull backend's linf
        # set is checked on four contacts (test_four_contact_square_face_pushes)
        if not (backend == "hull" and aggregation == "linf")
    ],
)
def test_six_contact_cube_face_pushes(cube_space, backend: str, aggregation: str, mu: float, force: float) -> None:
    r"""Six contacts at the face centres of a cube of half-size a, :math:`p = a e`, :math:`n = -e`,
    :math:`\mu < 1`, bound F, M = 4 (the default frame puts the four edges along the face axes).

    Push at the +x face centre: :math:`w = [-x; 0]` about the centre; the contacts must produce
    :math:`-s w = [s x; 0]`, so s is the largest :math:`w_x` the set reaches on the torque-free x axis.

    l1 (convex hull of all edge wrenches): every edge has :math:`w_x \le F` (the -x contact's normal part is F,
    a side contact's friction part at most :math:`\mu F < F`, the +x contact's is -F), so :math:`s \le F`; the
    average of the four edges of the -x contact is :math:`F(x + \mu \bar t) = [F x; 0]` (the friction parts and
    their torques :math:`-a x \times \mu F t` cancel), so :math:`s = F`.

    linf (Minkowski sum): :math:`w_x \le F` (-x contact) :math:`+ 4 \mu F` (the friction of the four side contacts)
    :math:`+ 0` (+x contact); it is reached with zero torque by pairing opposite side contacts: at :math:`\pm a y`
    the edges :math:`F(\mp y + \mu x)` have torques :math:`\pm a y \times F(\mp y + \mu x) = \mp a \mu F z`, which
    cancel, as do their normal forces (same for :math:`\pm z`). So :math:`s = F(1 + 4\mu)`.

    The exact cone gives the same values: :math:`|f_t \cdot x| \le \|f_t\| \le \mu f_n`, with equality for a friction
    force along x, which the pyramid's edges already reach.
    """
    space = cube_space(aggregation, mu, force)
    expected = force if aggregation == "l1" else force * (1.0 + 4.0 * mu)
    scales = BACKENDS[backend](space, space.scale(face_pushes()))
    np.testing.assert_allclose(scales, expected, rtol=1e-7 if backend == "hull" else 1e-6)


def test_six_contact_cube_l1_epsilon(cube_space) -> None:
    r"""l1 epsilon of the six-contact cube (:math:`L = a`, :math:`\mu = 0.5`, F = 1) is :math:`\mu F / \sqrt 3`.

    Scaled edge wrenches: :math:`g = F(-e + \mu t,\ (a e \times F(-e + \mu t)) / (aF)) = F(-e + \mu t,\ \mu e \times t)`
    with :math:`t \in \{\pm t_1, \pm t_2\}` two face axes, so :math:`e \times t` is a unit axis. Along
    :math:`u = (0, \hat\tau)`, :math:`\hat\tau = (\pm 1, \pm 1, \pm 1) / \sqrt 3`: :math:`g \cdot u = \mu F\,
    (e \times t) \cdot \hat\tau = \pm \mu F / \sqrt 3`, hence :math:`h(u) = \mu F / \sqrt 3` and
    :math:`\epsilon = \min_u h(u) \le \mu F / \sqrt 3`; Qhull finds the equality.
    Checks: (a) the facade's epsilon, (b) h along those u, (c) h over random directions never below epsilon.
    """
    mu, force = 0.5, 1.0
    expected = mu * force / math.sqrt(3.0)
    result = grasp_quality(
        trimesh.creation.box(extents=[2 * A] * 3),
        list(six_face_contacts(mu, force)),
        reference=np.zeros(3),
        gws="l1",
        cone_edges=4,
        torque_length=A,
    )
    assert result.force_closure
    assert result.epsilon == pytest.approx(expected, abs=1e-9)
    space = cube_space("l1", mu, force)
    assert space.polytope.inscribed_radius() == pytest.approx(result.epsilon, rel=1e-12)  # the facade's epsilon
    assert_support_minimum(space, expected, seed=0)


def test_six_contact_cube_linf_hull_is_refused_before_it_is_built(cube_space) -> None:
    """The linf hull of six 4-edge pyramids has 5^6 = 15625 vertex sums (it took 32 s and 10 GB): it is refused at
    once with one line naming the cheaper options, and the LP and conic backends still answer without the metrics."""
    space = cube_space("linf", 0.5, 1.0)
    message = "gws='linf' with 6 contacts and 4 cone edges would build a Minkowski hull of 15625 vertex sums"
    with pytest.raises(ProblemTooLarge, match=re.escape(message)) as info:
        scales_hull(space, space.scale(face_pushes()))
    assert "metrics=False" in str(info.value) and "gws='l1'" in str(info.value) and "\n" not in str(info.value)
    assert isinstance(info.value, InvalidInput)
    mesh = trimesh.creation.box(extents=[2 * A] * 3)
    contacts = list(six_face_contacts(0.5, 1.0))
    with pytest.raises(ProblemTooLarge):
        grasp_quality(mesh, contacts, reference=np.zeros(3), gws="linf", cone_edges=4, torque_length=A)
    lp = grasp_quality(mesh, contacts, reference=np.zeros(3), gws="linf", cone_edges=4, torque_length=A, method="lp")
    assert lp.force_closure and lp.q > 0.0
    assert math.isnan(lp.epsilon) and any("epsilon and volume skipped" in note for note in lp.notes)


def test_six_contact_cube_linf_epsilon(cube_space) -> None:
    r"""linf epsilon of the same grasp is :math:`2\sqrt 3\, \mu F`.

    The support function of a Minkowski sum is the sum of the supports: along :math:`u = (0, \hat\tau)` each of the
    six pyramids contributes :math:`\max(0, \max_k g_{ik} \cdot u) = \mu F / \sqrt 3`, so
    :math:`h(u) = 6 \mu F / \sqrt 3 = 2 \sqrt 3\, \mu F \ge \epsilon`, and no sampled direction goes below it. The
    support function needs no hull; Qhull's epsilon of a linf set is checked on four contacts
    (:func:`test_four_contact_square_linf_epsilon`), since this hull is refused as too large.
    """
    mu, force = 0.5, 1.0
    assert_support_minimum(cube_space("linf", mu, force), 2.0 * math.sqrt(3.0) * mu * force, seed=1)


#: The four side faces +x, +y, -x, -y of the cube.
SIDES = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def four_side_contacts(mu: float, force: float) -> tuple[Contact, ...]:
    """Contacts at the centres of the four side faces p = a e, e in {+-x, +-y}, inward normals n = -e."""
    return tuple(Contact(A * e, -e, mu, force) for e in SIDES)


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize(("mu", "force"), [(0.5, 1.0), (0.3, 2.5)])
def test_four_contact_square_face_pushes(backend: str, mu: float, force: float) -> None:
    r"""linf on four contacts at the side-face centres of the cube (M = 4: the default frames put the edges along
    the face axes, :math:`\pm z` and the other side axis), the hull backend's Minkowski hull (625 vertex sums,
    under a second).

    Push at the +x face centre, :math:`w = [-x; 0]`: the -x contact pushes F along x, the +x contact nothing, and
    the :math:`\pm a y` contacts' edges :math:`F(\mp y + \mu x)` add :math:`\mu F` each, their torques
    :math:`\pm a y \times \mu F x = \mp a \mu F z` and normal forces cancelling: :math:`s = F(1 + 2\mu)` (same for
    :math:`\pm y`). Push at the +z face centre, :math:`w = [-z; 0]`: no contact pushes along z, each of the four adds
    its friction :math:`\mu F` along z, opposite contacts' torques :math:`\pm a e \times \mu F z` cancelling:
    :math:`s = 4 \mu F`. The exact cones reach the same values (the pyramid's edges reach them).
    """
    space = GraspWrenchSpace.build(four_side_contacts(mu, force), np.zeros(3), "linf", 4, A)
    expected = force * np.array([1 + 2 * mu, 1 + 2 * mu, 4 * mu, 1 + 2 * mu, 1 + 2 * mu, 4 * mu])
    scales = BACKENDS[backend](space, space.scale(face_pushes()))
    np.testing.assert_allclose(scales, expected, rtol=1e-7 if backend == "hull" else 1e-6)


@pytest.mark.parametrize(("mu", "force"), [(0.5, 1.0), (0.3, 2.5)])
def test_four_contact_square_linf_epsilon(mu: float, force: float) -> None:
    r"""linf epsilon of the four side contacts (:math:`L = a`) is :math:`2 \mu F`.

    Scaled edges :math:`g = F(-e + \mu t,\ \mu\, e \times t)`. Along the pure torque :math:`u = (0, \pm x)`:
    the :math:`\pm y` contacts have :math:`t = \pm z` with :math:`e \times t = \pm x`, each contributing
    :math:`\mu F`; the :math:`\pm x` contacts have :math:`e \times t \in \{\pm y, \pm z\}`, contributing 0. So
    :math:`h(u) = 2 \mu F`, and the same along :math:`(0, \pm y)`; no sampled direction goes below it, and
    Qhull's inscribed radius of the Minkowski hull equals it, also through :func:`grasp_quality`.
    """
    expected = 2.0 * mu * force
    space = GraspWrenchSpace.build(four_side_contacts(mu, force), np.zeros(3), "linf", 4, A)
    U = np.hstack([np.zeros((4, 3)), np.vstack([np.eye(3)[:2], -np.eye(3)[:2]])])
    assert_support_minimum(space, expected, seed=2, U=U)
    assert space.polytope.contains_origin_strictly()
    assert space.polytope.inscribed_radius() == pytest.approx(expected, rel=1e-7)
    result = grasp_quality(
        trimesh.creation.box(extents=[2 * A] * 3),
        list(four_side_contacts(mu, force)),
        reference=np.zeros(3),
        gws="linf",
        cone_edges=4,
        torque_length=A,
    )
    assert result.force_closure and result.epsilon == pytest.approx(expected, rel=1e-7)


def test_q_does_not_depend_on_the_torque_length(box, random_grasps) -> None:
    """The ray scale is the same in any linear coordinates, so Q and every s_f ignore L; epsilon does not."""
    short = grasp_quality(box, random_grasps[0], torque_length=0.01)
    long = grasp_quality(box, random_grasps[0], torque_length=0.5)
    np.testing.assert_allclose(short.facet_forces, long.facet_forces, rtol=1e-9)
    assert (short.torque_length, long.torque_length) == (0.01, 0.5)
    assert short.epsilon != pytest.approx(long.epsilon, rel=1e-3)


# --- the public test vector -----------------------------------------------------------------------------------


def expected_forces(values: list) -> np.ndarray:
    return np.array([np.inf if v is None else v for v in values], dtype=float)


@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_public_vector_conic(vector: dict, aggregation: str) -> None:
    """The conic backend reproduces the independent SOCP: every facet to 1e-5, Q, and the weakest facets."""
    expected = vector["expected"][f"conic_{aggregation}"]
    result = grasp_quality(
        vector["object"],
        vector["contacts"],
        reference=vector["reference"],
        gws=aggregation,
        method="conic",
        metrics=False,
        all_facets=True,
    )
    want = expected_forces(expected["facet_forces"])
    assert result.facet_count == vector["expected"]["facet_count"] == len(want)
    np.testing.assert_array_equal(np.isinf(result.facet_forces), np.isinf(want))
    finite = np.isfinite(want)
    np.testing.assert_allclose(result.facet_forces[finite], want[finite], rtol=1e-5)
    assert result.force_closure and result.reason is None
    assert result.q == pytest.approx(expected["q"], rel=1e-5)
    assert sorted(result.weakest_facets) == sorted(expected["weakest_facets"])
    assert result.weakest_facet in expected["weakest_facets"]
    normals = vector["object"].normals[list(result.weakest_facets)]
    np.testing.assert_allclose(normals, np.tile(expected["weakest_facet_normals"][0], (len(normals), 1)), atol=1e-12)


@pytest.mark.parametrize(
    ("aggregation", "method", "edges"),
    [("l1", "conic", 8), ("linf", "conic", 8), ("l1", "hull", 8), ("linf", "hull", 4), ("l1", "lp", 8)],
)
def test_public_vector_sign_convention(vector: dict, aggregation: str, method: str, edges: int) -> None:
    """The cube is centrally symmetric, so only the weakest facets reveal the sign: with s_f defined by
    -s_f w_f in the GWS they are on the -x face (pushed +x, against the weak fingers), never the +x facets that
    the opposite convention would single out."""
    expected = vector["expected"][f"conic_{aggregation}"]
    flipped = set(expected["if_the_sign_were_flipped"]["weakest_facets"])
    result = grasp_quality(
        vector["object"],
        vector["contacts"],
        reference=vector["reference"],
        gws=aggregation,
        method=method,
        cone_edges=edges,
        metrics=False,
    )
    assert set(result.weakest_facets) == set(expected["weakest_facets"])
    assert flipped.isdisjoint(result.weakest_facets)
    np.testing.assert_allclose(vector["object"].normals[sorted(flipped)], [[1, 0, 0]] * len(flipped), atol=1e-12)
    np.testing.assert_allclose(result.weakest_point, vector["object"].centroids[result.weakest_facet])
    w = task_wrench_space(vector["object"], vector["reference"]).wrenches[result.weakest_facet]
    np.testing.assert_allclose(result.direction, w / np.linalg.norm(w), atol=1e-15)
    assert result.direction[0] == pytest.approx(1.0 / np.linalg.norm(w))  # the push points +x


@pytest.mark.parametrize(("aggregation", "edges"), [("l1", 8), ("linf", 4)])
@pytest.mark.parametrize("method", ["hull", "lp", "conic"])
def test_weak_finger_side_is_the_weakest(box, make_box_contact, aggregation: str, edges: int, method: str) -> None:
    r"""Two strong fingers (4 N) on the -x face pushing +x, one weak finger (1 N) on the +x face pushing -x.

    A push into a facet of the -x face (outward normal -x) is the force +x; the contacts must answer with a -x
    force, and only the weak finger has one: the strong fingers' normal forces point +x and their friction lies
    in the y-z plane. So those facets hold at most 1 N (:math:`s_f \le 1`), while a push into the +x face is
    opposed by the strong fingers. The weakest facet therefore has outward normal -x; the opposite sign convention
    would put it on the +x face.
    """
    contacts = [
        make_box_contact(0, -1, 0.5, 0.3, 1.0, 4.0),
        make_box_contact(0, -1, -0.5, -0.3, 1.0, 4.0),
        make_box_contact(0, 1, 0.0, 0.0, 1.0, 1.0),
    ]
    result = grasp_quality(box, contacts, gws=aggregation, cone_edges=edges, method=method, metrics=False)
    obj = load_object(box)
    assert result.force_closure
    assert result.q <= 1.0 + 1e-9
    for facet in result.weakest_facets:
        np.testing.assert_allclose(obj.normals[facet], [-1.0, 0.0, 0.0], atol=1e-12)
    plus_x = np.flatnonzero(obj.normals[:, 0] > 0.5)
    assert result.facet_forces[plus_x].min() > 2.0 * result.q


# --- backend agreement ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(("aggregation", "edges"), [("l1", 8), ("linf", 4)])
def test_lp_matches_hull_on_the_vector(vector: dict, aggregation: str, edges: int) -> None:
    kwargs = {"reference": vector["reference"], "gws": aggregation, "cone_edges": edges}
    hull = grasp_quality(vector["object"], vector["contacts"], method="hull", **kwargs)
    lp = grasp_quality(vector["object"], vector["contacts"], method="lp", metrics=False, **kwargs)
    np.testing.assert_allclose(lp.facet_forces, hull.facet_forces, rtol=1e-6)
    assert lp.q == pytest.approx(hull.q, rel=1e-6)
    assert lp.force_closure and hull.force_closure


@pytest.mark.parametrize(("aggregation", "edges", "grasps"), [("l1", 8, range(5)), ("linf", 4, range(3))])
def test_lp_matches_hull_on_random_grasps(box, random_grasps, aggregation: str, edges: int, grasps: range) -> None:
    for k in grasps:
        kwargs = {"gws": aggregation, "cone_edges": edges}
        hull = grasp_quality(box, random_grasps[k], method="hull", **kwargs)
        lp = grasp_quality(box, random_grasps[k], method="lp", metrics=False, **kwargs)
        np.testing.assert_allclose(lp.facet_forces, hull.facet_forces, rtol=1e-6, err_msg=f"grasp {k}")
        assert lp.q > 0.0


def with_friction(contacts: list[Contact], factor: float) -> list[Contact]:
    return [dataclasses.replace(c, friction=c.friction * factor) for c in contacts]


def assert_sandwich(mesh, contacts: list[Contact], aggregation: str, **kwargs) -> None:
    r"""Pyramid inscribed in the cone :math:`\subset` cone :math:`\subset` pyramid with :math:`\mu / \cos(\pi/M)`
    (whose edge polygon has inradius :math:`\mu`), so the scales are ordered facet by facet, and so is Q.

    The linearised linf value comes from the LP backend (equal to the hull, see the agreement tests): the linf
    hull with M = 8 takes seconds per grasp.
    """
    edges = 8
    linear = "hull" if aggregation == "l1" else "lp"
    common = {"gws": aggregation, "cone_edges": edges, "metrics": False, **kwargs}
    inner = grasp_quality(mesh, contacts, method=linear, **common)
    exact = grasp_quality(mesh, contacts, method="conic", all_facets=True, **common)
    outer = grasp_quality(mesh, with_friction(contacts, 1.0 / math.cos(math.pi / edges)), method=linear, **common)
    tol = 1e-6
    assert inner.q > 0.0
    assert inner.q <= exact.q * (1 + tol)
    assert exact.q <= outer.q * (1 + tol)
    assert np.all(inner.facet_forces <= exact.facet_forces * (1 + tol))
    assert np.all(exact.facet_forces <= outer.facet_forces * (1 + tol))
    assert outer.q > inner.q * (1 + 1e-4)  # the two pyramids differ, so the sandwich is not a tautology


@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_conic_between_inscribed_and_circumscribed_pyramids_on_the_vector(vector: dict, aggregation: str) -> None:
    assert_sandwich(vector["object"], vector["contacts"], aggregation, reference=vector["reference"])


@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_conic_between_inscribed_and_circumscribed_pyramids_on_random_grasps(
    box, random_grasps, aggregation: str
) -> None:
    for contacts in random_grasps:
        assert_sandwich(box, contacts, aggregation)


# --- grasps that are not force closure ------------------------------------------------------------------------


def not_closure_cases(make_box_contact) -> dict[str, list[Contact]]:
    return {
        # two antipodal point contacts cannot resist a torque about the line through them: a 5-D span
        "two-contacts": [make_box_contact(0, 1, 0.0, 0.0, 0.5, 1.0), make_box_contact(0, -1, 0.0, 0.0, 0.5, 1.0)],
        # every contact pushes +x: no -x force at all, the origin is on the boundary
        "one-face": [
            make_box_contact(0, -1, 0.5, 0.5, 0.8, 1.0),
            make_box_contact(0, -1, -0.5, 0.5, 0.8, 1.0),
            make_box_contact(0, -1, 0.0, -0.6, 0.8, 1.0),
        ],
        # a single friction cone spans 3 dimensions
        "single": [make_box_contact(2, 1, 0.1, 0.2, 1.0, 1.0)],
        # frictionless contacts at the face centres exert no torque: forces only, a 3-D span
        "frictionless": [make_box_contact(k % 3, 1 - 2 * (k // 3), 0.0, 0.0, 0.0, 1.0) for k in range(6)],
    }


@pytest.mark.parametrize("case", ["two-contacts", "one-face", "single", "frictionless"])
@pytest.mark.parametrize("method", ["hull", "lp", "conic"])
@pytest.mark.parametrize("aggregation", ["l1", "linf"])
def test_not_force_closure_gives_zero(box, make_box_contact, case: str, method: str, aggregation: str) -> None:
    contacts = not_closure_cases(make_box_contact)[case]
    result = grasp_quality(box, contacts, method=method, gws=aggregation, cone_edges=4, all_facets=True)
    assert result.q == 0.0
    assert result.force_closure is False
    assert result.reason is not None and "not force closure" in result.reason
    # issue 9: with Q = 0 nothing is held, so there is no weakest spot; the facet scales are still reported
    assert result.weakest_facet is None and result.weakest_facets == ()
    assert result.weakest_point is None and result.direction is None
    data = result.to_dict()
    assert data["weakest_facet"] is None and data["weakest_facets"] == []
    assert data["weakest_point"] is None and data["direction"] is None
    assert not np.isnan(result.facet_forces).any()
    if method == "conic":  # screened by default: nothing is held, so no facet is solved, and a note says so
        screened = grasp_quality(box, contacts, method=method, gws=aggregation, cone_edges=4)
        assert screened.q == 0.0 and screened.force_closure is False and screened.weakest_facet is None
        assert np.isnan(screened.facet_forces).all()
        assert any("not force closure" in note for note in screened.notes)
    assert result.epsilon == 0.0
    if method != "conic":
        dimension = {"two-contacts": 5, "single": 3, "frictionless": 3}.get(case)
        if dimension is None:
            assert "origin lies on the boundary" in result.reason
        else:
            assert f"span only a {dimension}-dimensional subspace" in result.reason


# --- pruning, results, metrics --------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["hull", "conic"])
def test_prune_keeps_q_and_the_weakest_facet(method: str) -> None:
    """On the paper's 1200-facet box only the facets whose wrench is a vertex of the TWS hull are evaluated."""
    obj = load_object(object_path("box"))
    contacts = demo_contacts()
    full = grasp_quality(obj, contacts, method=method, metrics=False, all_facets=True)
    pruned = grasp_quality(obj, contacts, method=method, metrics=False, prune=True, all_facets=True)
    assert pruned.q == pytest.approx(full.q, rel=1e-6)
    assert pruned.weakest_facet in full.weakest_facets
    tws = task_wrench_space(obj, obj.center_of_mass)
    kept = hull_facets(tws.wrenches * np.r_[np.ones(3), np.full(3, 1 / full.torque_length)], tws.valid)
    assert 0 < len(kept) < obj.facet_count
    skipped = np.setdiff1d(np.arange(obj.facet_count), kept)
    assert np.isnan(pruned.facet_forces[skipped]).all()
    np.testing.assert_allclose(pruned.facet_forces[kept], full.facet_forces[kept], rtol=1e-6)
    assert not np.isnan(full.facet_forces).any()


def demo_contacts() -> list[Contact]:
    from egws.cli import DEMO_CONTACTS

    return read_contacts(DEMO_CONTACTS)


def test_to_dict(vector: dict) -> None:
    result = grasp_quality(vector["object"], vector["contacts"], reference=vector["reference"])
    assert isinstance(result, QualityResult)
    data = result.to_dict()
    keys = {
        "q",
        "force_closure",
        "reason",
        "weakest_facet",
        "weakest_point",
        "direction",
        "facet_count",
        "method",
        "time_s",
        "epsilon",
        "volume",
        "torque_length",
    }
    assert keys <= set(data)
    assert "facet_forces" not in data
    assert data["facet_count"] == 48 and data["method"] == "hull" and data["q"] == result.q
    assert data["weakest_point"] == result.weakest_point.tolist()
    assert isinstance(data["time_s"], float)
    json.dumps(data, allow_nan=False)
    with_facets = result.to_dict(facets=True)
    assert with_facets["facet_forces"] == result.facet_forces.tolist()

    forces = np.array(result.facet_forces)
    forces[[3, 7]] = [np.inf, np.nan]
    odd = dataclasses.replace(result, facet_forces=frozen(forces), epsilon=math.inf, volume=math.nan, q=math.inf)
    data = odd.to_dict(facets=True)
    assert data["q"] is None and data["epsilon"] is None and data["volume"] is None
    assert data["facet_forces"][3] is None and data["facet_forces"][7] is None
    assert data["facet_forces"][0] == forces[0]
    text = json.dumps(data, allow_nan=False)
    assert "Infinity" not in text and "NaN" not in text


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"gws": "l2"}, InvalidInput, "gws must be one of l1, linf, got 'l2'"),
        ({"method": "qhull"}, InvalidInput, "method must be one of hull, lp, conic, got 'qhull'"),
        ({"cone_edges": 2}, InvalidInput, "cone_edges must be an integer >= 3, got 2"),
        ({"cone_edges": 3.5}, InvalidInput, "cone_edges must be an integer >= 3, got 3.5"),
        ({"cone_edges": True}, InvalidInput, "cone_edges must be an integer >= 3, got True"),
        ({"reference": [np.nan, 0.0, 0.0]}, InvalidInput, "reference must be finite, got [nan, 0.0, 0.0]"),
        ({"reference": [0.0, 0.0]}, InvalidInput, "reference must have shape (3,), got (2,)"),
        ({"torque_length": -1.0}, InvalidInput, "torque_length must be a finite length > 0 [m], got -1.0"),
        ({"torque_length": math.nan}, InvalidInput, "torque_length must be a finite length > 0 [m], got nan"),
        ({"contacts": []}, InvalidContact, "at least one contact is needed, got none"),
        ({"contacts": "not contacts"}, InvalidContact, "contact 0 must be an egws.Contact, got str"),
        ({"extra": {"position": [0, 0, 0]}}, InvalidContact, "contact 3 must be an egws.Contact, got dict"),
        ({"mesh": 3}, InvalidMesh, "mesh must be a path, a trimesh.Trimesh or an ObjectModel, got int"),
    ],
)
def test_bad_input(box, random_grasps, kwargs: dict, error: type, message: str) -> None:
    args = {"mesh": box, "contacts": list(random_grasps[0])} | kwargs
    if "extra" in args:
        args["contacts"] = args["contacts"] + [args.pop("extra")]
    with pytest.raises(error, match=exactly(message)) as info:
        grasp_quality(args.pop("mesh"), args.pop("contacts"), **args)
    assert isinstance(info.value, InvalidInput)


def test_torque_length_that_is_not_a_number(box, random_grasps) -> None:
    with pytest.raises(InvalidInput, match="^torque_length must be"):
        grasp_quality(box, random_grasps[0], torque_length="long")  # type: ignore[arg-type]


@pytest.mark.parametrize("method", ["lp", "conic"])
def test_metrics_false(box, random_grasps, method: str) -> None:
    fast = grasp_quality(box, random_grasps[1], method=method, metrics=False)
    full = grasp_quality(box, random_grasps[1], method=method, metrics=True)
    assert math.isnan(fast.epsilon) and math.isnan(fast.volume)
    assert full.epsilon > 0.0 and full.volume > 0.0
    assert fast.q == full.q
    assert fast.weakest_facet == full.weakest_facet


@pytest.mark.parametrize("length", [1e-12, 1e300])
def test_torque_length_far_from_the_object_size_is_rejected(vector, length) -> None:
    with pytest.raises(InvalidInput, match="not comparable to the object's size"):
        grasp_quality(vector["mesh"], vector["contacts"], torque_length=length)


def test_hull_facets_keep_every_copy_of_a_vertex_wrench() -> None:
    """Two facets with the same wrench: both are vertices of the TWS hull or neither is."""
    rng = np.random.default_rng(5)
    wrenches = rng.normal(size=(40, 6))
    wrenches[7] = wrenches[3] = 10.0 * np.ones(6)  # far out: a vertex, twice
    wrenches[11] = wrenches[12] = np.zeros(6)  # the centre: inside, twice
    kept = set(hull_facets(wrenches, np.ones(40, dtype=bool)).tolist())
    assert {3, 7} <= kept and not ({11, 12} & kept)


# --- registries, sizes, guards (issues 7 and 9) ---------------------------------------------------------------


def test_backends_build_an_inspectable_problem_then_solve_it(cube_space) -> None:
    """Every registered backend builds a problem (with its size) that solve() turns into the same scales as the
    one-call function."""
    from egws.backends import BACKENDS as REGISTRY
    from egws.backends import RayProblem

    space = cube_space("l1", 0.5, 1.0)
    W = space.scale(face_pushes())
    for name in REGISTRY:
        backend = REGISTRY[name]
        problem = backend.build(space, W)
        assert isinstance(problem, RayProblem) and problem.backend == name and problem.W.shape == (6, 6)
        assert problem.constraints > 0
        np.testing.assert_allclose(backend.solve(problem), BACKENDS[name](space, W), rtol=1e-9)
    assert REGISTRY["conic"].build(space, W).variables == 6 * (3 * 6 + 1)


def test_solver_failed_carries_backend_status_and_size() -> None:
    from egws import SolverFailed

    old = SolverFailed("ray LP", "infeasible", "detail")  # the old positional form
    assert old.problem == "ray LP" and old.status == "infeasible" and old.backend is None
    assert str(old) == "ray LP: solver returned status 'infeasible' (detail)"
    new = SolverFailed("conic ray SOCP", "infeasible_inaccurate", backend="conic", variables=190, constraints=250)
    assert (new.backend, new.variables, new.constraints) == ("conic", 190, 250)
    assert "backend 'conic'" in str(new) and "190 variables, 250 constraints" in str(new)


def test_solver_failed_raised_by_a_backend_names_it(cube_space) -> None:
    from egws import SolverFailed
    from egws.backends import BACKENDS as REGISTRY

    space = cube_space("l1", 0.5, 1.0)
    W = space.scale(face_pushes())
    W[0, 0] = np.nan  # cvxpy refuses NaN data
    with pytest.raises(SolverFailed) as info:
        REGISTRY["lp"].scales(space, W)
    assert info.value.backend == "lp" and info.value.variables == 6 and info.value.constraints == 24


def test_exact_forces_of_too_many_facets_are_refused_before_anything_is_solved(cube_space, monkeypatch) -> None:
    import egws.backends.conic as conic

    monkeypatch.setattr(conic, "MAX_EXACT_FACETS", 5)
    space = cube_space("l1", 0.5, 1.0)
    W = space.scale(face_pushes())
    with pytest.raises(
        ProblemTooLarge,
        match=exactly(
            "exact cone forces of all 6 facets would take about 0 s (egws solves every facet up to 5); leave "
            "all_facets=False (Q and the weakest facet stay exact) or use method='hull' for a heat map"
        ),
    ):
        conic.CONIC.build(space, W, all_facets=True)
    screened = conic.CONIC.shoot(conic.CONIC.build(space, W, all_facets=False))  # no bound on the screened search
    assert np.nanmin(screened.scales) > 0 and screened.verdict is not None and screened.verdict.force_closure


@pytest.mark.parametrize("edges", [65, 200, 1000])
def test_cone_edges_above_the_bound_is_one_clear_error(box, random_grasps, edges: int) -> None:
    message = f"cone_edges must be at most 64, got {edges}; for a finer cone use method='conic', which uses the exact"
    with pytest.raises(InvalidInput, match="^" + re.escape(message)):
        grasp_quality(box, random_grasps[0], cone_edges=edges)
    if edges == 65:
        assert grasp_quality(box, random_grasps[0], cone_edges=64, method="conic", metrics=False).cone_edges == 64


def test_implausible_friction_warns_and_absurd_friction_is_refused() -> None:
    from egws import EgwsWarning

    with pytest.warns(EgwsWarning, match="friction 100 is above any plausible Coulomb coefficient"):
        Contact([0, 0, A], [0, 0, -1], 100.0, 1.0)
    with pytest.raises(InvalidContact, match="friction must be at most 1000"):
        Contact([0, 0, A], [0, 0, -1], 1e4, 1.0)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Contact([0, 0, A], [0, 0, -1], 2.0, 1.0)  # plausible: no warning


def test_prune_is_cached_on_the_object_and_skipped_on_a_sphere() -> None:
    """An icosphere about its centre: every facet's wrench is a hull vertex of a nearly flat set (Qhull took 26 s
    at 5120 facets), so pruning is skipped with a note and Q is the unpruned one; the box's pruned set is computed
    once and reused."""
    from egws.tws import prune_facets

    sphere = load_object(trimesh.creation.icosphere(subdivisions=4, radius=A))
    contacts = [Contact(A * e, -e, 0.5, 1.0) for e in AXES]
    full = grasp_quality(sphere, contacts, metrics=False)
    pruned = grasp_quality(sphere, contacts, metrics=False, prune=True)
    assert pruned.q == full.q and pruned.weakest_facet == full.weakest_facet
    assert any("prune skipped" in note and "nearly flat" in note for note in pruned.notes)
    assert not np.isnan(pruned.facet_forces).any()

    obj = load_object(object_path("box"))
    first = prune_facets(obj, obj.center_of_mass)
    assert prune_facets(obj, obj.center_of_mass) is first  # cached on the object, keyed by the reference point
    assert prune_facets(obj, obj.center_of_mass + 0.001) is not first
    assert first.note is None and 0 < len(first.rows) < obj.facet_count


def test_conic_without_metrics_builds_no_pyramid_hull(box, random_grasps) -> None:
    """The exact-cone closure test decides force closure; the l1 pyramid hull is left unbuilt unless the metrics
    ask for it (or the exact test fails and the reason needs it)."""
    fast = grasp_quality(box, random_grasps[1], method="conic", metrics=False)
    assert fast.force_closure and "closure_polytope" not in vars(fast.space) and "polytope" not in vars(fast.space)
    full = grasp_quality(box, random_grasps[1], method="conic")
    assert "closure_polytope" in vars(full.space) and full.q == fast.q


def test_standard_form_adapter_solves_and_reports_failures() -> None:
    """min -x1 - x2 s.t. x <= 1 (nonneg slack) and ||(x1, x2)|| <= sqrt(2) (second-order cone): x = (1, 1). Asking
    x1 <= -1 and -x1 <= -1 at once is infeasible: a SolverFailed with the backend and the size, never Clarabel's."""
    from egws import SolverFailed
    from egws.solvers import solve_standard_form

    A = np.vstack([np.eye(2), [[0.0, 0.0]], -np.eye(2)])  # rows: x <= 1; soc: (sqrt2, x1, x2)
    b = np.array([1.0, 1.0, math.sqrt(2.0), 0.0, 0.0])
    x, z = solve_standard_form(np.array([-1.0, -1.0]), A, b, [("nonneg", 2), ("soc", 3)], name="test LP")
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-7)
    assert z.shape == (5,)
    with pytest.raises(SolverFailed) as info:
        solve_standard_form(
            np.zeros(1), np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0]), [("nonneg", 2)], name="p", backend="b"
        )
    assert (info.value.backend, info.value.variables, info.value.constraints) == ("b", 1, 2)
    assert "infeasible" in info.value.status.lower()


def test_resultant_directions_only_settle_grasps_the_cone_program_rejects() -> None:
    """The directions built from the normal wrenches (tried before the closure SOCP) separate only grasps whose
    SOCP margin is not above CLOSURE_MARGIN, and they settle some of the sampled cup grasps."""
    from egws.analyzer import GraspAnalyzer
    from egws.closure import CLOSURE_MARGIN, _interior_margin, cone_reach, resultant_directions
    from egws.hand.registry import load_hand
    from egws.planning import sample_candidates

    analyzer = GraspAnalyzer(load_hand("barrett"), object_path("cup"), force_model="paper")
    settled = programs = 0
    for candidate in sample_candidates(80, ("spherical", "pinch"), seed=2):
        try:
            result = analyzer.grasp(candidate.preshape, candidate.palm_pose(analyzer.scene), metrics=False)
        except InvalidInput:  # the hand starts inside the object: no grasp to test
            continue
        space = result.quality.space
        if len(space.contacts) < 2:
            continue
        Gn, Gt1, Gt2 = space.frame_wrenches
        mu = np.array([c.friction for c in space.contacts])
        closes = _interior_margin(Gn, Gt1, Gt2, mu) > CLOSURE_MARGIN
        programs += 1
        if np.any(np.all(cone_reach(space, resultant_directions(Gn)) <= 0.0, axis=1)):
            settled += 1
            assert not closes
    assert programs > 20 and settled > 0
