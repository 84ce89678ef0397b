"""Contacts against the surface (egws.surface): closed-form distances and pseudo-normals on a box, flipped
normals refused or flipped, off-surface contacts and unit mix-ups refused with a message that says where."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from egws import Contact, load_object
from egws.exceptions import EgwsWarning, InvalidContact, InvalidInput
from egws.objects import object_path
from egws.surface import RELATIVE_TOLERANCE, check_contacts, closest_points, object_size

#: Half-extents [m] of the test box (12 facets, centred on the origin).
HALF = np.array([0.04, 0.03, 0.025])
#: Its size L, the bounding-box diagonal [m]: 2 * sqrt(0.04^2 + 0.03^2 + 0.025^2) = 0.111803...
SIZE = 2.0 * math.sqrt(0.04**2 + 0.03**2 + 0.025**2)


@pytest.fixture(scope="module")
def box():
    return load_object(trimesh.creation.box(extents=2.0 * HALF))


def contact(position, normal, **kw) -> Contact:
    return Contact(position, normal, kw.pop("friction", 0.5), kw.pop("max_force", 2.0), **kw)


def test_size_is_the_bounding_box_diagonal(box):
    assert object_size(box) == pytest.approx(SIZE, rel=1e-12)


def test_on_face_point_is_at_distance_zero_with_the_face_normal(box):
    """(0.04, 0.01, 0.005) lies on the +x face: d = 0, q* = p, pseudo-normal (1, 0, 0)."""
    p = np.array([0.04, 0.01, 0.005])
    found = closest_points(box, [p])
    assert found.distances[0] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(found.points[0], p, atol=1e-15)
    np.testing.assert_allclose(found.pseudo_normals[0], [1.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("h", [1e-4, 0.01, 1.0])
def test_distance_above_a_face_is_the_height(box, h):
    """p = (0.04 + h, -0.02, 0.01) projects onto the +x face: d = h, q* = (0.04, -0.02, 0.01), outside."""
    found = closest_points(box, [[0.04 + h, -0.02, 0.01]])
    assert found.distances[0] == pytest.approx(h, rel=1e-12)
    np.testing.assert_allclose(found.points[0], [0.04, -0.02, 0.01], atol=1e-15)
    assert found.outside[0]


def test_distance_below_a_face_is_the_depth(box):
    """p = (0.035, 0, 0) is 5 mm under the +x face and farther from every other face: d = 0.005, inside."""
    found = closest_points(box, [[0.035, 0.0, 0.0]])
    assert found.distances[0] == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_allclose(found.pseudo_normals[0], [1.0, 0.0, 0.0], atol=1e-12)
    assert not found.outside[0]


@pytest.mark.parametrize(("s", "t"), [(0.0, 0.0), (0.003, 0.004), (1e-3, 1e-3)])
def test_beside_an_edge_the_distance_is_to_the_edge(box, s, t):
    """p = (0.04 + s, 0.03 + t, 0.01) is nearest the edge x = 0.04, y = 0.03: d = sqrt(s^2 + t^2), the
    pseudo-normal (each face spans pi around the edge) is (1, 1, 0) / sqrt(2)."""
    found = closest_points(box, [[0.04 + s, 0.03 + t, 0.01]])
    assert found.distances[0] == pytest.approx(math.hypot(s, t), abs=1e-15)
    np.testing.assert_allclose(found.points[0], [0.04, 0.03, 0.01], atol=1e-15)
    np.testing.assert_allclose(found.pseudo_normals[0], [math.sqrt(0.5), math.sqrt(0.5), 0.0], atol=1e-12)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.002, 0.003, 0.006)])
def test_beside_a_vertex_the_distance_is_to_the_vertex(box, offset):
    """p = corner + offset, offset >= 0: d = |offset|; the three faces span pi / 2 each at the corner (one or two
    triangles each), so the angle-weighted pseudo-normal is (1, 1, 1) / sqrt(3)."""
    found = closest_points(box, [HALF + np.array(offset)])
    assert found.distances[0] == pytest.approx(float(np.linalg.norm(offset)), abs=1e-15)
    np.testing.assert_allclose(found.points[0], HALF, atol=1e-15)
    np.testing.assert_allclose(found.pseudo_normals[0], np.full(3, 1.0 / math.sqrt(3.0)), atol=1e-12)


@pytest.mark.parametrize("name", ["box", "cylinder", "cup", "arbitrary"])
def test_closest_points_agree_with_brute_force(name):
    """Against trimesh's point-triangle closest points over every facet, for points near and far."""
    obj = load_object(object_path(name))
    rng = np.random.default_rng(3)
    points = np.vstack([rng.normal(scale=0.05, size=(20, 3)), rng.normal(scale=1.0, size=(5, 3))])
    triangles = obj.vertices[obj.faces]
    F = triangles.shape[0]
    brute = np.array(
        [
            np.linalg.norm(trimesh.triangles.closest_point(triangles, np.repeat(p[None], F, 0)) - p, axis=1).min()
            for p in points
        ]
    )
    np.testing.assert_allclose(closest_points(obj, points).distances, brute, rtol=1e-9, atol=1e-15)


# ----------------------------------------------------------------------------------------------- normals


@pytest.mark.parametrize(
    ("position", "normal"),
    [
        ((0.04, 0.01, 0.005), (-1.0, 0.0, 0.0)),  # face: the face's inward normal
        ((0.04, 0.01, 0.005), (-1.0, 0.5, 0.2)),  # face: any direction with an inward component
        ((0.04, 0.03, 0.01), (-1.0, 0.0, 0.0)),  # edge: either face's inward normal ...
        ((0.04, 0.03, 0.01), (0.0, -1.0, 0.0)),
        ((0.04, 0.03, 0.01), (-1.0, -1.0, 0.0)),  # ... or between them
        ((0.04, 0.03, 0.025), (-1.0, -1.0, -1.0)),  # vertex
        ((0.04, 0.03, 0.025), (0.0, 0.0, -1.0)),
    ],
)
def test_inward_normals_are_accepted_unchanged(box, position, normal):
    c = contact(position, normal)
    checked, notes = check_contacts(box, (c,))
    assert checked == (c,) and notes == ()


@pytest.mark.parametrize(
    ("position", "normal"),
    [
        ((0.04, 0.01, 0.005), (1.0, 0.0, 0.0)),
        ((0.04, 0.03, 0.01), (1.0, 0.0, 0.0)),
        ((0.04, 0.03, 0.01), (1.0, 1.0, 0.0)),
        ((0.04, 0.03, 0.025), (1.0, 1.0, 1.0)),
        ((0.04, 0.03, 0.025), (0.0, 0.0, 1.0)),
        ((-0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),
    ],
)
def test_outward_normals_are_refused_naming_the_contact(box, position, normal):
    good = contact((0.0, 0.0, -0.025), (0.0, 0.0, 1.0))
    with pytest.raises(InvalidContact, match=r"^contact 1: normal .* points out of the object") as info:
        check_contacts(box, (good, contact(position, normal)))
    assert "\n" not in str(info.value) and "flip_normals=True" in str(info.value)


def test_every_flipped_normal_is_listed(box):
    contacts = (
        contact((0.04, 0.0, 0.0), (1.0, 0.0, 0.0)),
        contact((-0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),
        contact((0.0, 0.03, 0.0), (0.0, 1.0, 0.0)),
    )
    with pytest.raises(InvalidContact, match=r"^contact 0: .*; contacts 1, 2 point out too$"):
        check_contacts(box, contacts)


def test_a_normal_tangent_to_the_surface_is_refused_even_when_flipping(box):
    with pytest.raises(InvalidContact, match=r"^contact 0: normal \(0, 1, 0\) is tangent to the surface"):
        check_contacts(box, (contact((0.04, 0.0, 0.0), (0.0, 1.0, 0.0)),), flip_normals=True)


def test_flip_normals_reverses_only_the_outward_ones_with_a_note_and_a_warning(box):
    inward = contact((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0), link="f1")
    outward = contact((-0.04, 0.01, 0.0), (-1.0, 0.2, 0.0), friction=0.3, max_force=4.0, link="f3", tangent=(0, 0, 1))
    with pytest.warns(EgwsWarning, match=r"^contact 1: normal flipped to point into the object$"):
        checked, notes = check_contacts(box, (inward, outward), flip_normals=True)
    assert notes == ("contact 1: normal flipped to point into the object",)
    assert checked[0] is inward
    assert checked[1] == replace(outward, normal=-outward.normal)
    np.testing.assert_allclose(checked[1].normal, -np.array([-1.0, 0.2, 0.0]) / math.hypot(1.0, 0.2))
    assert (checked[1].friction, checked[1].max_force, checked[1].link) == (0.3, 4.0, "f3")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_contacts(box, checked) == (checked, ())  # the flipped grasp passes as it is


def test_the_cup_wall_has_two_sides():
    """On the inner wall of the cup (radius 0.035 m at mid height) the inward normal points away from the axis,
    into the 5 mm wall; a finger on the outer wall (radius 0.04 m) pushes towards the axis."""
    cup = load_object(object_path("cup"))
    z = 0.0
    inner, outer = np.array([0.035, 0.0, z]), np.array([0.04, 0.0, z])
    # the 29-gon's flat facets lie inside the circle: project onto the surface first
    inner, outer = closest_points(cup, [inner, outer]).points
    check_contacts(cup, (contact(inner, (1.0, 0.0, 0.0)), contact(outer, (-1.0, 0.0, 0.0))))
    with pytest.raises(InvalidContact, match="^contact 0: normal"):
        check_contacts(cup, (contact(inner, (-1.0, 0.0, 0.0)),))


# ------------------------------------------------------------------------------------------ off the surface


def test_a_contact_one_metre_away_is_refused_saying_where(box):
    """p = (1.04, 0, 0): d = 1 m = 8.944 L (L = 0.1118 m), tolerance 0.01 L = 0.001118 m."""
    contacts = (contact((-0.04, 0.0, 0.0), (1.0, 0.0, 0.0)), contact((1.04, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    with pytest.raises(InvalidContact) as info:
        check_contacts(box, contacts)
    message = str(info.value)
    assert message == (
        "contact 1 at (1.04, 0, 0) m is 1 m outside the object's surface (8.94 x its size 0.1118 m), more than "
        "the surface tolerance 0.001118 m"
    )


def test_a_contact_deep_inside_is_refused(box):
    with pytest.raises(InvalidContact, match=r"^contact 0 at \(0, 0, 0\) m is 0.025 m inside the object's surface"):
        check_contacts(box, (contact((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),))


def test_the_default_tolerance_is_relative_to_the_size(box):
    """Just inside 0.01 L is on the surface, just beyond it is not; an explicit tolerance [m] overrides it."""
    eps = RELATIVE_TOLERANCE * SIZE
    near = contact((0.04 + 0.99 * eps, 0.0, 0.0), (-1.0, 0.0, 0.0))
    far = contact((0.04 + 1.01 * eps, 0.0, 0.0), (-1.0, 0.0, 0.0))
    check_contacts(box, (near,))
    with pytest.raises(InvalidContact, match=r"^contact 0 at .* more than the surface tolerance 0.001118 m$"):
        check_contacts(box, (far,))
    check_contacts(box, (far,), tolerance=2 * eps)
    with pytest.raises(InvalidContact, match=r"more than the surface tolerance 0.0001 m$"):
        check_contacts(box, (near,), tolerance=1e-4)
    check_contacts(box, (contact((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),), tolerance=0.0)


@pytest.mark.parametrize("bad", [-1e-3, float("nan"), float("inf"), "1mm"])
def test_a_bad_tolerance_is_refused(box, bad):
    with pytest.raises(InvalidInput, match="surface tolerance"):
        check_contacts(box, (contact((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),), tolerance=bad)


# ----------------------------------------------------------------------------------------------- units


def demo_contacts() -> tuple[Contact, ...]:
    """The demo pinch on the shipped box (positions [m])."""
    return (
        contact((0.03, 0.015, 0.01), (-1.0, 0.0, 0.0)),
        contact((0.03, -0.015, 0.01), (-1.0, 0.0, 0.0)),
        contact((-0.03, 0.0, 0.0), (1.0, 0.0, 0.0)),
    )


def test_object_in_millimetres_with_contacts_in_metres_is_named():
    box_m = load_object(object_path("box"))
    box_mm = load_object(trimesh.Trimesh(box_m.vertices * 1000.0, box_m.faces, process=False))
    check_contacts(box_m, demo_contacts())
    with pytest.raises(InvalidContact) as info:
        check_contacts(box_mm, demo_contacts())
    message = str(info.value)
    assert message.startswith("contact 0 at (0.03, 0.015, 0.01) m is ")
    assert "the object looks like it is in millimetres and the contacts in metres" in message
    assert "\n" not in message


def test_contacts_in_millimetres_on_an_object_in_metres_is_named():
    box_m = load_object(object_path("box"))
    in_mm = tuple(replace(c, position=1000.0 * c.position) for c in demo_contacts())
    with pytest.raises(InvalidContact, match="the object looks like it is in metres and the contacts in millimetres"):
        check_contacts(box_m, in_mm)


def test_a_unit_mix_up_is_named_when_the_contacts_are_not_exactly_on_the_scaled_surface():
    """Contacts 'in metres' that are not on the box at all, but at the box's scale in metres, on a box in mm."""
    box_mm = load_object(trimesh.creation.box(extents=2000.0 * HALF))
    contacts = (contact((0.02, 0.01, 0.0), (-1.0, 0.0, 0.0)), contact((-0.03, 0.0, 0.01), (1.0, 0.0, 0.0)))
    with pytest.raises(InvalidContact, match="the object looks like it is in millimetres and the contacts in metres"):
        check_contacts(box_mm, contacts)


def test_one_contact_off_is_not_called_a_unit_mix_up(box):
    contacts = (contact((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)), contact((40.0, 0.0, 0.0), (-1.0, 0.0, 0.0)))
    with pytest.raises(InvalidContact) as info:
        check_contacts(box, contacts)
    assert "looks like" not in str(info.value)


def test_all_contacts_far_off_are_not_called_a_unit_mix_up(box):
    """Every contact 1 to 2 m off the 0.11 m box: far, but not 1000 times off, so no unit is blamed."""
    contacts = (contact((1.04, 0.0, 0.0), (-1.0, 0.0, 0.0)), contact((-2.0, 0.0, 0.0), (1.0, 0.0, 0.0)))
    with pytest.raises(InvalidContact, match=r"^contact 0 at .*; contact 1 is off it too$"):
        check_contacts(box, contacts)


# ----------------------------------------------------------------------------------------------- meshes


def test_zero_area_facets_are_not_part_of_the_surface(box):
    """A zero-area facet (three collinear vertices, 1 m away) is kept by load_object but is no surface."""
    tri = box.to_trimesh()
    vertices = np.vstack([tri.vertices, [[1.0, 0.0, 0.0], [1.1, 0.0, 0.0], [1.2, 0.0, 0.0]]])
    faces = np.vstack([tri.faces, [[8, 9, 10]]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EgwsWarning)
        padded = load_object(trimesh.Trimesh(vertices, faces, process=False))
    assert not padded.valid[-1]
    found = closest_points(padded, [[1.1, 0.0, 0.0]])
    assert found.distances[0] == pytest.approx(1.1 - 0.04, rel=1e-12)
    assert object_size(padded) == pytest.approx(SIZE, rel=1e-12)


def test_surface_data_is_built_once_per_object(box):
    from egws import proximity

    first = proximity.surface_data(box)
    assert proximity.surface_data(box) is first
    other = load_object(trimesh.creation.box(extents=2.0 * HALF))
    assert proximity.surface_data(other) is not first


def test_blocks_of_points_and_pairs_give_the_same_answer(monkeypatch):
    """Large meshes go through in blocks (one point, 7 pairs at a time here): nothing changes."""
    from egws import proximity

    obj = load_object(object_path("cylinder"))
    points = np.random.default_rng(5).normal(scale=0.04, size=(12, 3))
    whole = closest_points(obj, points)
    monkeypatch.setattr(proximity, "BOUND_BLOCK", 100)
    monkeypatch.setattr(proximity, "PAIR_BLOCK", 7)
    blocks = closest_points(obj, points)
    for name in ("distances", "points", "facets", "pseudo_normals", "outside"):
        np.testing.assert_array_equal(getattr(blocks, name), getattr(whole, name))


def test_no_points_give_empty_answers(box):
    found = closest_points(box, np.zeros((0, 3)))
    assert found.distances.shape == (0,) and found.points.shape == (0, 3) and found.pseudo_normals.shape == (0, 3)


@pytest.mark.parametrize("seed", range(3))
def test_distances_follow_rigid_motions_and_scaling(seed):
    """Moving the object and the points by (R, t) keeps every distance and turns every pseudo-normal by R;
    scaling both by s scales the distances by s."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    obj = load_object(object_path("arbitrary"))
    points = rng.normal(scale=0.06, size=(15, 3))
    R, t, s = Rotation.random(random_state=rng).as_matrix(), rng.uniform(-1.0, 1.0, size=3), rng.uniform(0.1, 10.0)
    moved = load_object(trimesh.Trimesh(obj.vertices @ R.T + t, obj.faces, process=False))
    scaled = load_object(trimesh.Trimesh(s * obj.vertices, obj.faces, process=False))
    here, there, bigger = (
        closest_points(obj, points),
        closest_points(moved, points @ R.T + t),
        closest_points(scaled, s * points),
    )
    np.testing.assert_allclose(there.distances, here.distances, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(there.pseudo_normals, here.pseudo_normals @ R.T, atol=1e-9)
    np.testing.assert_array_equal(there.outside, here.outside)
    np.testing.assert_allclose(bigger.distances, s * here.distances, rtol=1e-9, atol=1e-14)


def _facet_on_plus_x(box, point) -> int:
    """The +x facet of ``box`` holding ``point`` (the search's own answer)."""
    return int(closest_points(box, [point]).facets[0])


def test_named_facets_pass_without_a_search_only_when_they_hold_the_contact(box, monkeypatch):
    """A contact naming its facet, on it and with its inward normal, is accepted on that facet alone; a wrong
    facet, a wrong normal or an off-surface point falls back to the search, which decides as without facets."""
    import egws.surface as surface

    on = [0.04, 0.01, 0.005]
    facet = _facet_on_plus_x(box, on)
    good = contact(on, [-1.0, 0.0, 0.0])
    searched = []
    search = surface.closest_points
    monkeypatch.setattr(surface, "closest_points", lambda *a: searched.append(1) or search(*a))
    items, notes = check_contacts(box, [good], facets=[facet])
    assert items == (good,) and notes == () and not searched  # no search
    other = next(f for f in range(box.facet_count) if box.normals[f][0] < 0.5)  # not a +x facet
    assert check_contacts(box, [good], facets=[other]) == ((good,), ())  # searched, and on the surface
    assert check_contacts(box, [good], facets=[None]) == ((good,), ())
    assert len(searched) == 2
    off = contact([0.06, 0.01, 0.005], [-1.0, 0.0, 0.0])  # 2 cm out: the facet does not hold it
    with pytest.raises(InvalidContact, match="contact 0 at"):
        check_contacts(box, [off], facets=[facet])
    outward = contact(on, [1.0, 0.0, 0.0])
    with pytest.raises(InvalidContact, match="points out of the object"):
        check_contacts(box, [outward], facets=[facet])
    with pytest.raises(InvalidContact, match="points out of the object"):
        check_contacts(box, [outward, good], facets=[facet, 10**6])  # a facet out of range: searched


def test_a_closings_contacts_pass_on_their_facets(barrett, monkeypatch) -> None:
    """The contacts a closing finds lie on the facets they name with those facets' inward normals: no search."""
    import egws.surface as surface
    from egws.closing import ClosingScene

    scene = ClosingScene(barrett, object_path("cup"))
    grasp = scene.close("spherical", scene.approach_pose("spherical", (0.0, 0.0, -1.0)))
    contacts = [Contact(c.position, c.normal, 0.5, 1.0) for c in grasp.patches]
    assert len(contacts) >= 3

    def no_search(*args: object) -> None:
        raise AssertionError("searched")

    monkeypatch.setattr(surface, "closest_points", no_search)
    items, _ = check_contacts(scene.obj, contacts, tolerance=1e-9, facets=[c.facet for c in grasp.patches])
    assert items == tuple(contacts)
