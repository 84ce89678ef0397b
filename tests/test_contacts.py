"""Contacts: validation with exact messages, normalisation, friction pyramids, tangent frames, wrench maps."""

from __future__ import annotations

import re

import numpy as np
import pytest

from egws import Contact, EgwsError, InvalidContact, InvalidInput
from egws.contacts import check_contacts, contact_wrench_maps, tangent_basis

P0 = [0.01, 0.02, 0.03]
N0 = [0.0, 0.0, 1.0]


def exactly(message: str) -> str:
    """A ``match`` pattern for the whole message."""
    return "^" + re.escape(message) + "$"


def random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


# --- validation -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position": [0.0, 1.0]}, "position must have shape (3,), got (2,)"),
        ({"normal": [[0.0, 0.0, 1.0]]}, "normal must have shape (3,), got (1, 3)"),
        ({"position": [np.nan, 0.0, 0.0]}, "position must be finite, got [nan, 0.0, 0.0]"),
        ({"normal": [0.0, np.inf, 1.0]}, "normal must be finite, got [0.0, inf, 1.0]"),
        ({"position": "abc"}, "position must be 3 numbers, got 'abc'"),
        ({"normal": [0.0, 0.0, 0.0]}, "normal must be a non-zero vector, got [0.0, 0.0, 0.0]"),
        ({"friction": -0.1}, "friction must be finite and >= 0, got -0.1"),
        ({"friction": np.nan}, "friction must be finite and >= 0, got nan"),
        ({"friction": np.inf}, "friction must be finite and >= 0, got inf"),
        ({"max_force": 0.0}, "max_force must be finite and > 0, got 0.0"),
        ({"max_force": -2}, "max_force must be finite and > 0, got -2.0"),
        ({"max_force": np.inf}, "max_force must be finite and > 0, got inf"),
        ({"friction": True}, "friction must be a number, got True"),
        ({"max_force": False}, "max_force must be a number, got False"),
        ({"max_force": "1.0"}, "max_force must be a number, got '1.0'"),
        ({"friction": None}, "friction must be a number, got None"),
        ({"link": 3}, "link must be a string or None, got 3"),
        ({"tangent": [0.0, 0.0, 2.0]}, "tangent must not be parallel to the normal, got tangent [0.0, 0.0, 2.0]"),
        ({"tangent": [0.0, 1.0]}, "tangent must have shape (3,), got (2,)"),
    ],
)
def test_bad_contact_raises_invalid_contact_with_exact_message(kwargs: dict, message: str) -> None:
    args = {"position": P0, "normal": N0, "friction": 0.5, "max_force": 1.0} | kwargs
    with pytest.raises(InvalidContact, match=exactly(message)) as info:
        Contact(**args)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, EgwsError)
    assert isinstance(info.value, InvalidInput)


def test_vector_fields_reject_strings_and_bools() -> None:
    for field in ("position", "normal", "tangent"):
        for value in (["1", "0", "1"], [True, False, True]):
            args = {"position": P0, "normal": N0, "friction": 0.5, "max_force": 1.0, field: value}
            if field == "tangent":
                args["normal"] = [0.0, 1.0, 0.0]
            with pytest.raises(InvalidContact, match=f"^{field} must be"):
                Contact(**args)


def test_valid_contact_is_normalised_and_read_only() -> None:
    c = Contact(P0, [0.0, 3.0, 4.0], 1, np.float32(2.5), link="finger_tip")
    np.testing.assert_allclose(c.normal, [0.0, 0.6, 0.8], rtol=0, atol=1e-15)
    assert np.linalg.norm(c.normal) == pytest.approx(1.0, abs=1e-15)
    assert isinstance(c.friction, float) and c.friction == 1.0
    assert isinstance(c.max_force, float) and c.max_force == 2.5
    assert c.link == "finger_tip"
    for arr in (c.position, c.normal):
        assert not arr.flags.writeable
    zero_friction = Contact(P0, N0, 0, 1.0)
    assert zero_friction.friction == 0.0


def test_contact_arrays_are_copies() -> None:
    position = np.array(P0)
    c = Contact(position, N0, 0.5, 1.0)
    position[0] = 99.0
    assert c.position[0] == P0[0]


def test_contacts_compare_and_hash_as_values() -> None:
    a = Contact(P0, N0, 0.5, 1.0)
    b = Contact(list(P0), list(N0), 0.5, 1.0)
    assert a == b
    assert hash(a) == hash(b)


def test_check_contacts() -> None:
    c = Contact(P0, N0, 0.5, 1.0)
    assert check_contacts(c) == (c,)
    assert check_contacts([c, c]) == (c, c)
    with pytest.raises(InvalidContact, match=exactly("at least one contact is needed, got none")):
        check_contacts([])
    with pytest.raises(InvalidContact, match=exactly("contact 1 must be an egws.Contact, got dict")):
        check_contacts([c, {"position": P0}])


# --- friction pyramid -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("edges", [3, 4, 5, 8, 13])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pyramid_edges_lie_on_the_cone_and_are_evenly_spaced(edges: int, seed: int) -> None:
    r"""Edges :math:`e_k = F(n + \mu(\cos\theta_k t_1 + \sin\theta_k t_2))`, :math:`\theta_k = 2\pi k/M`.

    So :math:`e_k \cdot n = F`, the tangential part :math:`e_k - F n` has norm :math:`\mu F`, consecutive tangential
    parts make the angle :math:`2\pi/M` counter-clockwise about :math:`n` (cross product along :math:`+n`), and the
    tangential parts sum to zero.
    """
    rng = np.random.default_rng(seed)
    mu, force = rng.uniform(0.1, 1.5), rng.uniform(0.5, 10.0)
    c = Contact(rng.normal(size=3), 7.0 * random_unit(rng), mu, force)
    E = c.pyramid_edges(edges)
    assert E.shape == (edges, 3)
    np.testing.assert_allclose(E @ c.normal, force, rtol=1e-12)
    T = E - force * c.normal
    np.testing.assert_allclose(np.linalg.norm(T, axis=1), mu * force, rtol=1e-12)
    nxt = np.roll(T, -1, axis=0)
    angle = np.arctan2(np.cross(T, nxt) @ c.normal, np.einsum("ij,ij->i", T, nxt))
    np.testing.assert_allclose(angle, 2 * np.pi / edges, rtol=1e-10)
    np.testing.assert_allclose(T.sum(axis=0), 0.0, atol=1e-12 * force)


def test_frictionless_pyramid_collapses_to_the_normal_force() -> None:
    c = Contact(P0, [0.0, 2.0, 0.0], 0.0, 3.0)
    np.testing.assert_array_equal(c.pyramid_edges(6), np.tile([0.0, 3.0, 0.0], (6, 1)))


@pytest.mark.parametrize("edges", [2, 0, -4, 3.5, "8", None])
def test_pyramid_edges_rejects_bad_counts(edges: object) -> None:
    c = Contact(P0, N0, 0.5, 1.0)
    with pytest.raises(InvalidContact, match=exactly(f"cone_edges must be an integer >= 3, got {edges!r}")):
        c.pyramid_edges(edges)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", range(5))
def test_tangent_basis_is_right_handed_orthonormal(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = random_unit(rng)
    for tangent in (None, rng.normal(size=3)):
        t1, t2 = tangent_basis(n, tangent)
        frame = np.column_stack([t1, t2, n])
        np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(np.cross(n, t1), t2, atol=1e-12)


@pytest.mark.parametrize(
    ("normal", "t1", "t2"),
    [
        # t1 is the first axis least aligned with n, t2 = n x t1.
        ([1, 0, 0], [0, 1, 0], [0, 0, 1]),
        ([-1, 0, 0], [0, 1, 0], [0, 0, -1]),
        ([0, 1, 0], [1, 0, 0], [0, 0, -1]),
        ([0, -1, 0], [1, 0, 0], [0, 0, 1]),
        ([0, 0, 1], [1, 0, 0], [0, 1, 0]),
        ([0, 0, -1], [1, 0, 0], [0, -1, 0]),
    ],
)
def test_axis_aligned_normal_puts_edges_along_the_other_axes(normal: list, t1: list, t2: list) -> None:
    r"""For :math:`n = \pm e_i` the default frame is two coordinate axes, so with M = 4 the edges are
    :math:`F(n + \mu t_1), F(n + \mu t_2), F(n - \mu t_1), F(n - \mu t_2)`: the tangential parts lie along the other
    two axes (this is what the analytic cube tests rely on)."""
    c = Contact(P0, normal, 0.5, 2.0)
    got1, got2 = c.frame()
    np.testing.assert_allclose(got1, t1, atol=1e-15)
    np.testing.assert_allclose(got2, t2, atol=1e-15)
    n, a, b = np.array(normal, float), np.array(t1, float), np.array(t2, float)
    expected = 2.0 * np.array([n + 0.5 * a, n + 0.5 * b, n - 0.5 * a, n - 0.5 * b])
    np.testing.assert_allclose(c.pyramid_edges(4), expected, atol=1e-15)


def test_explicit_tangent_fixes_t1() -> None:
    r"""With :math:`n = e_z` and tangent (1, 1, 0.3), :math:`t_1` is the normalised projection
    :math:`(1, 1, 0)/\sqrt 2`, :math:`t_2 = n \times t_1 = (-1, 1, 0)/\sqrt 2`, and the first edge is
    :math:`F(n + \mu t_1)`."""
    c = Contact(P0, [0, 0, 5], 0.5, 2.0, tangent=[1.0, 1.0, 0.3])
    t1, t2 = c.frame()
    np.testing.assert_allclose(t1, np.array([1, 1, 0]) / np.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(t2, np.array([-1, 1, 0]) / np.sqrt(2), atol=1e-15)
    np.testing.assert_allclose(c.pyramid_edges(8)[0], 2.0 * (np.array([0, 0, 1]) + 0.5 * t1), atol=1e-15)
    np.testing.assert_array_equal(c.tangent, [1.0, 1.0, 0.3])
    assert not c.tangent.flags.writeable


@pytest.mark.parametrize("seed", range(4))
def test_wrench_map_gives_force_and_moment(seed: int) -> None:
    r""":math:`G(p, r) f = [f;\ (p - r) \times f]`."""
    rng = np.random.default_rng(seed)
    p, r, f = rng.normal(size=(3, 3))
    c = Contact(p, random_unit(rng), 0.7, 1.0)
    G = c.wrench_map(r)
    assert G.shape == (6, 3)
    np.testing.assert_allclose(G @ f, np.concatenate([f, np.cross(p - r, f)]), atol=1e-14)
    stacked = contact_wrench_maps([c, c], r)
    assert stacked.shape == (2, 6, 3)
    np.testing.assert_array_equal(stacked[1], G)


# --- dictionaries ---------------------------------------------------------------------------------------------


def test_from_dict_builds_the_contact() -> None:
    c = Contact.from_dict(
        {"position": P0, "normal": [0, 0, 2], "friction": 0.4, "max_force": 3, "link": "tip", "tangent": [1, 0, 0]}
    )
    np.testing.assert_array_equal(c.position, P0)
    np.testing.assert_array_equal(c.normal, [0, 0, 1])
    assert (c.friction, c.max_force, c.link) == (0.4, 3.0, "tip")
    np.testing.assert_array_equal(c.tangent, [1, 0, 0])


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"position": P0, "normal": N0},
            "contact is missing friction, max_force: got keys ['normal', 'position']",
        ),
        (
            {"position": P0, "normal": N0, "friction": 0.5, "max_force": 1.0, "colour": "red"},
            "contact has unknown keys ['colour']",
        ),
        ([1, 2], "a contact must be an object with position, normal, friction, max_force, got [1, 2]"),
        ("contact", "a contact must be an object with position, normal, friction, max_force, got 'contact'"),
        (
            {"position": P0, "normal": N0, "friction": "high", "max_force": 1.0},
            "friction must be a number, got 'high'",
        ),
    ],
)
def test_from_dict_errors(data: object, message: str) -> None:
    with pytest.raises(InvalidContact, match=exactly(message)):
        Contact.from_dict(data)


def test_to_dict_round_trip_without_tangent() -> None:
    c = Contact(P0, [0, 3, 4], 0.5, 2.0, link="tip")
    again = Contact.from_dict(c.to_dict())
    np.testing.assert_array_equal(again.position, c.position)
    np.testing.assert_array_equal(again.normal, c.normal)
    assert (again.friction, again.max_force, again.link) == (c.friction, c.max_force, c.link)


def test_a_closed_grasps_contact_keeps_its_finger_facet_and_weight() -> None:
    """finger, facet and engagement round-trip, count in equality, and are checked like the other fields."""
    c = Contact(P0, N0, 0.5, 2.0, link="bh_link3", finger="f3", facet=np.int64(7), engagement=0.25)
    assert (c.finger, c.facet, c.engagement) == ("f3", 7, 0.25) and type(c.facet) is int
    again = Contact.from_dict(c.to_dict())
    assert again == c and hash(again) == hash(c)
    assert Contact(P0, N0, 0.5, 2.0, link="bh_link3", finger="f2", facet=7, engagement=0.25) != c
    assert set(Contact(P0, N0, 0.5, 2.0).to_dict()) == {"position", "normal", "friction", "max_force"}
    for kwargs, message in [
        ({"facet": -1}, "facet must be a non-negative integer or None, got -1"),
        ({"facet": 1.5}, "facet must be a non-negative integer or None, got 1.5"),
        ({"facet": True}, "facet must be a non-negative integer or None, got True"),
        ({"finger": 3}, "finger must be a string or None, got 3"),
        ({"engagement": 0.0}, "engagement must be finite and > 0, got 0.0"),
        ({"engagement": 1.5}, "engagement must be at most 1, got 1.5"),
    ]:
        with pytest.raises(InvalidContact, match=exactly(message)):
            Contact(P0, N0, 0.5, 2.0, **kwargs)


def test_a_pickled_contact_is_equal_and_read_only() -> None:
    """Results with their contacts cross process pools: the arrays (and the cached frame) stay read-only."""
    import pickle

    c = Contact(P0, [0, 3, 4], 0.5, 2.0, link="tip", finger="f1", facet=2)
    c.frame()
    back = pickle.loads(pickle.dumps(c))
    assert back == c and back is not c
    assert not any(a.flags.writeable for a in (back.position, back.normal, *back.frame()))


def test_edge_directions_are_the_pyramids_edges_made_unit() -> None:
    r"""mu = 0.75 along +z: each edge is (0.75 cos, 0.75 sin, 1) / 1.25, whatever the force bound."""
    for bound in (0.3, 2.0, 40.0):
        c = Contact(P0, N0, 0.75, bound)
        directions = c.edge_directions(4)
        np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0, atol=1e-15)
        np.testing.assert_allclose(directions[:, 2], 0.8, atol=1e-15)  # cos of the cone's half-angle, 1 / 1.25
        np.testing.assert_allclose(directions * 1.25 * bound, c.pyramid_edges(4), atol=1e-14)


def test_to_dict_round_trip_keeps_the_pyramid() -> None:
    c = Contact(P0, N0, 0.5, 2.0, tangent=[1.0, 1.0, 0.0])
    np.testing.assert_allclose(Contact.from_dict(c.to_dict()).pyramid_edges(4), c.pyramid_edges(4), atol=1e-15)


@pytest.mark.parametrize(("field", "value"), [("friction", 1e4), ("max_force", 1e10)])
def test_unphysically_large_values_are_rejected(field: str, value: float) -> None:
    values = {"position": [0, 0, 0], "normal": [0, 0, 1], "friction": 0.5, "max_force": 1.0, field: value}
    with pytest.raises(InvalidContact, match=f"{field} must be at most"):
        Contact(**values)


def test_validation_helpers_say_what_was_expected_and_what_came() -> None:
    import math

    from egws.exceptions import InvalidHand, InvalidInput
    from egws.validation import check_choice, check_count, check_length, finite_scalar, positive_scalar

    assert finite_scalar(np.float32(1.5), "roll", unit="rad") == 1.5
    with pytest.raises(InvalidInput, match=exactly("roll must be finite [rad], got nan")):
        finite_scalar(math.nan, "roll", unit="rad")
    with pytest.raises(InvalidHand, match=exactly("torque must be a number [N*m], got 'x'")):
        finite_scalar("x", "torque", InvalidHand, unit="N*m")
    assert positive_scalar(0, "mu", allow_zero=True) == 0.0
    with pytest.raises(InvalidInput, match=exactly("mass must be finite and > 0 [kg], got 0.0")):
        positive_scalar(0.0, "mass", unit="kg")
    with pytest.raises(InvalidInput, match=exactly("mass must be a number [kg], got True")):
        positive_scalar(True, "mass", unit="kg")
    with pytest.raises(InvalidInput, match=exactly("scale must be at most 10, got 11.0")):
        positive_scalar(11.0, "scale", largest=10.0)
    assert check_length(2, "offset") == 2.0
    with pytest.raises(InvalidInput, match=exactly("offset must be a finite length > 0 [m], got inf")):
        check_length(math.inf, "offset")
    assert check_count(np.int64(4), "contacts") == 4
    with pytest.raises(InvalidInput, match=exactly("contacts must be at most 3, got 4")):
        check_count(4, "contacts", largest=3)
    assert check_choice("l1", "gws", ("l1", "linf")) == "l1"
    with pytest.raises(InvalidInput, match=exactly("gws must be one of l1, linf, got 3")):
        check_choice(3, "gws", ("l1", "linf"))
