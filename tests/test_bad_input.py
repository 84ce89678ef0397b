"""Fuzz-style tests of issue 9: random grasps sampled on the surface are accepted; the same grasps with one normal
flipped, one contact moved off the surface, or the mesh in other units are refused, each saying which contact."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from egws import Contact, load_object
from egws.exceptions import InvalidContact, InvalidInput
from egws.mesh import MeshLike, ObjectModel
from egws.objects import object_path
from egws.surface import RELATIVE_TOLERANCE, check_contacts, object_size

SEEDS = range(6)


def random_box(rng: np.random.Generator) -> trimesh.Trimesh:
    """A box of edges 2 to 20 cm, rotated and moved up to 0.5 m away from the origin."""
    mesh = trimesh.creation.box(extents=rng.uniform(0.02, 0.2, size=3))
    mesh.apply_transform(_pose(rng))
    return mesh


def random_sphere(rng: np.random.Generator) -> trimesh.Trimesh:
    """An icosphere (80 or 320 facets) of radius 1 to 10 cm, moved up to 0.5 m away from the origin."""
    mesh = trimesh.creation.icosphere(subdivisions=int(rng.integers(1, 3)), radius=float(rng.uniform(0.01, 0.1)))
    mesh.apply_transform(_pose(rng))
    return mesh


def _pose(rng: np.random.Generator) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    pose[:3, 3] = rng.uniform(-0.5, 0.5, size=3)
    return pose


def objects() -> list[tuple[str, ObjectModel, bool]]:
    """(label, object, convex) for the four shipped objects and random boxes and icospheres."""
    found = [(name, load_object(object_path(name)), name != "cup") for name in ("box", "cylinder", "cup", "arbitrary")]
    rng = np.random.default_rng(2026)
    found += [(f"random box {k}", load_object(random_box(rng)), True) for k in range(3)]
    found += [(f"random icosphere {k}", load_object(random_sphere(rng)), True) for k in range(3)]
    return found


OBJECTS = objects()
IDS = [label for label, _, _ in OBJECTS]
CONVEX = [case for case in OBJECTS if case[2]]


def random_grasp(obj: ObjectModel, rng: np.random.Generator) -> tuple[tuple[Contact, ...], np.ndarray]:
    """2 to 6 contacts at area-uniform random points of the surface, inward normals tilted by up to 60 degrees.

    Returns the contacts and the outward normal of each contact's facet, shape (k, 3).
    """
    count = int(rng.integers(2, 7))
    weights = np.where(obj.valid, obj.areas, 0.0)
    facets = rng.choice(obj.facet_count, size=count, p=weights / weights.sum())
    bary = rng.dirichlet(np.ones(3), size=count)
    positions = np.einsum("kj,kjd->kd", bary, obj.vertices[obj.faces[facets]])
    outward = obj.normals[facets]
    contacts = []
    for p, n in zip(positions, outward, strict=True):
        tilt = rng.normal(size=3)
        tilt -= (tilt @ n) * n
        tilt *= math.tan(math.radians(rng.uniform(0.0, 60.0))) / max(float(np.linalg.norm(tilt)), 1e-12)
        contacts.append(Contact(p, -n + tilt, float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.5, 10.0))))
    return tuple(contacts), outward


def brute_force_distance(obj: ObjectModel, point: np.ndarray) -> float:
    """Distance [m] from ``point`` to the nearest facet, by trimesh's point-triangle routine over every facet."""
    triangles = obj.vertices[obj.faces[obj.valid]]
    closest = trimesh.triangles.closest_point(triangles, np.repeat(point[None], len(triangles), axis=0))
    return float(np.linalg.norm(closest - point, axis=1).min())


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), OBJECTS, ids=IDS)
def test_grasps_on_the_surface_are_accepted_unchanged(label, obj, convex, seed):
    contacts, _ = random_grasp(obj, np.random.default_rng(seed))
    assert check_contacts(obj, contacts) == (contacts, ())


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), OBJECTS, ids=IDS)
def test_one_flipped_normal_is_refused_or_flipped_back(label, obj, convex, seed):
    rng = np.random.default_rng(100 + seed)
    contacts, _ = random_grasp(obj, rng)
    k = int(rng.integers(len(contacts)))
    bad = list(contacts)
    bad[k] = replace(contacts[k], normal=-contacts[k].normal)
    with pytest.raises(InvalidContact, match=rf"^contact {k}: normal .* points out of the object"):
        check_contacts(obj, tuple(bad))
    with pytest.warns(UserWarning, match=rf"^contact {k}: normal flipped"):
        fixed, notes = check_contacts(obj, tuple(bad), flip_normals=True)
    assert notes == (f"contact {k}: normal flipped to point into the object",)
    np.testing.assert_allclose([c.normal for c in fixed], [c.normal for c in contacts], atol=1e-15)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), OBJECTS, ids=IDS)
def test_all_normals_flipped_is_refused(label, obj, convex, seed):
    """The demo's failure: every normal negated gave the same Q as the correct grasp."""
    contacts, _ = random_grasp(obj, np.random.default_rng(200 + seed))
    flipped = tuple(replace(c, normal=-c.normal) for c in contacts)
    rest = ", ".join(str(k) for k in range(1, len(contacts)))
    others = f"contact {rest} points" if len(contacts) == 2 else f"contacts {rest} point"
    with pytest.raises(InvalidContact, match=rf"^contact 0: normal .*; {others} out too$"):
        check_contacts(obj, flipped)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), OBJECTS, ids=IDS)
def test_a_contact_moved_off_the_surface_is_refused_saying_which(label, obj, convex, seed):
    """Contact k moved along its facet's outward normal by h = 1.5 to 1000 tolerances. On a convex object its
    distance is h exactly; on any object it is refused exactly when the brute-force distance exceeds the tolerance."""
    rng = np.random.default_rng(300 + seed)
    contacts, outward = random_grasp(obj, rng)
    eps = RELATIVE_TOLERANCE * object_size(obj)
    k = int(rng.integers(len(contacts)))
    h = eps * 10.0 ** rng.uniform(math.log10(1.5), 3.0)
    moved = contacts[k].position + h * outward[k]
    true = brute_force_distance(obj, moved)
    if convex:
        assert true == pytest.approx(h, rel=1e-9)
    bad = list(contacts)
    bad[k] = replace(contacts[k], position=moved)
    if true <= eps:  # the cup's cavity: the move can end near another wall
        check_contacts(obj, tuple(bad))
        return
    with pytest.raises(InvalidContact) as info:
        check_contacts(obj, tuple(bad))
    message = str(info.value)
    assert message.startswith(f"contact {k} at (")
    assert f" m is {true:.4g} m " in message and f"surface tolerance {eps:.4g} m" in message
    assert "\n" not in message


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), CONVEX, ids=[case[0] for case in CONVEX])
def test_a_contact_moved_into_the_object_is_refused(label, obj, convex, seed):
    """Contact k pushed 3 tolerances into a convex object (not the cup: its 5 mm wall is thinner than that on
    both sides); refused as inside unless an edge is nearer than the tolerance (3 of the 48 cases)."""
    rng = np.random.default_rng(400 + seed)
    contacts, outward = random_grasp(obj, rng)
    eps = RELATIVE_TOLERANCE * object_size(obj)
    k = int(rng.integers(len(contacts)))
    moved = contacts[k].position - 3.0 * eps * outward[k]
    if brute_force_distance(obj, moved) <= eps:  # next to an edge the other face is closer
        return
    bad = list(contacts)
    bad[k] = replace(contacts[k], position=moved)
    with pytest.raises(InvalidContact, match=rf"^contact {k} at \(.*\) m is .* m inside the object's surface"):
        check_contacts(obj, tuple(bad))


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), OBJECTS, ids=IDS)
def test_the_mesh_in_millimetres_is_named(label, obj, convex, seed):
    """The object written in millimetres, the contacts in metres, and the reverse."""
    contacts, _ = random_grasp(obj, np.random.default_rng(500 + seed))
    in_mm = load_object(trimesh.Trimesh(obj.vertices * 1000.0, obj.faces, process=False))
    with pytest.raises(InvalidContact, match="the object looks like it is in millimetres and the contacts in metres"):
        check_contacts(in_mm, contacts)
    contacts_mm = tuple(replace(c, position=c.position * 1000.0) for c in contacts)
    with pytest.raises(InvalidContact, match="the object looks like it is in metres and the contacts in millimetres"):
        check_contacts(obj, contacts_mm)


def feature_grasp(obj: ObjectModel, rng: np.random.Generator) -> tuple[Contact, ...]:
    """Two contacts on random edges and two on random vertices of the mesh, each normal a random convex combination
    of the inward normals of the facets meeting there (the negated normal cone of a convex edge or vertex)."""
    tri = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    contacts = []
    for k in rng.choice(len(tri.face_adjacency), size=2, replace=False):
        i, j = tri.face_adjacency_edges[k]
        position = obj.vertices[i] + rng.uniform(0.05, 0.95) * (obj.vertices[j] - obj.vertices[i])
        facets = tri.face_adjacency[k]
        contacts.append(_cone_contact(obj, position, facets, rng))
    for v in rng.choice(len(obj.vertices), size=2, replace=False):
        facets = [f for f in tri.vertex_faces[v] if f >= 0]
        contacts.append(_cone_contact(obj, obj.vertices[v], facets, rng))
    return tuple(contacts)


def _cone_contact(obj: ObjectModel, position: np.ndarray, facets, rng: np.random.Generator) -> Contact:
    normals = obj.normals[list(facets)]
    assert np.all(normals @ normals.T >= -1e-12), "the object must be convex there, with dihedrals up to 90 degrees"
    normal = -(rng.dirichlet(np.ones(len(normals))) @ normals)
    return Contact(position, normal, 0.5, 1.0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("label", "obj", "convex"), CONVEX, ids=[case[0] for case in CONVEX])
def test_edge_and_vertex_contacts_are_accepted_and_their_flips_refused(label, obj, convex, seed):
    """On edges and vertices the normal may be anything in the negated normal cone; reversed, it points out."""
    contacts = feature_grasp(obj, np.random.default_rng(900 + seed))
    assert check_contacts(obj, contacts) == (contacts, ())
    for k, c in enumerate(contacts):
        bad = contacts[:k] + (replace(c, normal=-c.normal),) + contacts[k + 1 :]
        with pytest.raises(InvalidContact, match=rf"^contact {k}: normal .* points out of the object"):
            check_contacts(obj, bad)


# ------------------------------------------------------------------------- through grasp_quality and the CLI

#: Objects and seeds of the end-to-end cases (a Q each: kept few so that the file runs in seconds).
END_TO_END = [(label, obj, seed) for label, obj, _ in OBJECTS[::3] for seed in range(2)]
END_TO_END_IDS = [f"{label}-{seed}" for label, _, seed in END_TO_END]


def perturbed(obj: ObjectModel, seed: int) -> dict[str, tuple[ObjectModel, tuple[Contact, ...], str]]:
    """A random grasp on ``obj`` and its three perturbations: (object, contacts, expected message pattern)."""
    rng = np.random.default_rng(600 + seed)
    contacts, outward = random_grasp(obj, rng)
    k = int(rng.integers(len(contacts)))
    flipped = list(contacts)
    flipped[k] = replace(contacts[k], normal=-contacts[k].normal)
    off = list(contacts)
    off[k] = replace(
        contacts[k], position=contacts[k].position + 5.0 * RELATIVE_TOLERANCE * object_size(obj) * outward[k]
    )
    in_mm = load_object(trimesh.Trimesh(obj.vertices * 1000.0, obj.faces, process=False))
    return {
        "good": (obj, contacts, ""),
        "flipped": (obj, tuple(flipped), rf"^contact {k}: normal .* points out of the object"),
        "off": (obj, tuple(off), rf"^contact {k} at \(.*\) m is .* m outside the object's surface"),
        "millimetres": (in_mm, contacts, "the object looks like it is in millimetres and the contacts in metres"),
    }


@pytest.mark.parametrize(("label", "obj", "seed"), END_TO_END, ids=END_TO_END_IDS)
def test_grasp_quality_refuses_each_perturbation(label, obj, seed):
    from egws import grasp_quality

    cases = perturbed(obj, seed)
    good_obj, good, _ = cases.pop("good")
    reference = grasp_quality(good_obj, good, metrics=False)
    for case, (mesh, contacts, pattern) in cases.items():
        with pytest.raises(InvalidContact, match=pattern):
            grasp_quality(mesh, contacts, metrics=False)
        if case == "flipped":
            with pytest.warns(UserWarning, match="normal flipped to point into the object"):
                fixed = grasp_quality(mesh, contacts, metrics=False, flip_normals=True)
            assert fixed.q == reference.q
            assert any(note.endswith("normal flipped to point into the object") for note in fixed.notes)
        if case == "off":  # a tolerance above the distance accepts it
            grasp_quality(mesh, contacts, metrics=False, surface_tolerance=6.0 * RELATIVE_TOLERANCE * object_size(obj))


def _run_cli(tmp_path, capsys, mesh: ObjectModel, contacts: tuple[Contact, ...]) -> tuple[int, str]:
    from egws.cli import main
    from egws.io import write_contacts

    mesh_path = tmp_path / "object.obj"
    mesh.to_trimesh().export(mesh_path)
    contacts_path = write_contacts(tmp_path / "contacts.json", contacts)
    status = main(["quality", "--mesh", str(mesh_path), "--contacts", str(contacts_path)])
    return status, capsys.readouterr().err


@pytest.mark.parametrize("seed", range(2))
def test_egws_quality_refuses_each_perturbation_with_one_line(tmp_path, capsys, seed):
    """``egws quality`` on the perturbed grasps of the shipped box: exit status 2, one line on stderr."""
    for case, (mesh, contacts, pattern) in perturbed(load_object(object_path("box")), seed).items():
        status, err = _run_cli(tmp_path, capsys, mesh, contacts)
        if case == "good":
            assert status == 0, err
            continue
        assert status == 2, (case, err)
        assert err.count("\n") == 1 and err.startswith("egws: error: "), err
        assert re.search(pattern, err.removeprefix("egws: error: ")), (case, err)


def test_python_m_egws_quality_with_every_normal_flipped_exits_2_without_traceback(tmp_path):
    """The issue's demo: every normal of the shipped pinch negated gave the correct grasp's Q (0.09886 N)."""
    from egws.io import DEMO_CONTACTS

    demo = json.loads(DEMO_CONTACTS.read_text())
    for item in demo["contacts"]:
        item["normal"] = [-x for x in item["normal"]]
    contacts_path = tmp_path / "flipped.json"
    contacts_path.write_text(json.dumps(demo))
    run = subprocess.run(
        [sys.executable, "-m", "egws", "quality", "--mesh", str(object_path("box")), "--contacts", str(contacts_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2, run.stderr
    assert run.stdout == ""
    assert run.stderr.startswith("egws: error: contact 0: normal (1, 0, 0) points out of the object")
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr


def demo_pinch() -> tuple[Contact, ...]:
    """The shipped pinch on the paper's box (egws demo): Q = 0.09886 N."""
    from egws.io import DEMO_CONTACTS, read_contacts

    return tuple(read_contacts(DEMO_CONTACTS))


def test_the_issues_demo_cases_through_grasp_quality():
    """As tried in the issue: every normal negated (gave the same Q), one contact 1 m away (gave 0.154 N)."""
    from egws import grasp_quality

    box, demo = load_object(object_path("box")), demo_pinch()
    assert grasp_quality(box, demo).q == pytest.approx(0.09886, abs=1e-5)
    with pytest.raises(InvalidContact, match=r"^contact 0: normal \(1, 0, 0\) points out .* contacts 1, 2 point out"):
        grasp_quality(box, [replace(c, normal=-c.normal) for c in demo])
    far = (replace(demo[0], position=demo[0].position + [1.0, 0.0, 0.0]),) + demo[1:]
    with pytest.raises(InvalidContact, match=r"^contact 0 at \(1.03, 0.015, 0.01\) m is 1 m outside"):
        grasp_quality(box, far)


def test_the_issues_box_in_millimetres_through_egws_quality(tmp_path, capsys):
    """As tried in the issue: the box written in millimetres, the demo's contacts in metres (gave Q = 0.0003 N)."""
    box = load_object(object_path("box"))
    in_mm = load_object(trimesh.Trimesh(box.vertices * 1000.0, box.faces, process=False))
    status, err = _run_cli(tmp_path, capsys, in_mm, demo_pinch())
    assert status == 2 and err.count("\n") == 1
    assert "the object looks like it is in millimetres and the contacts in metres" in err


# --------------------------------------------------------------------- Q = 0 has no weakest spot; friction


@pytest.mark.parametrize(("label", "obj", "seed"), END_TO_END, ids=END_TO_END_IDS)
def test_a_grasp_that_is_not_force_closure_names_no_weakest_facet(label, obj, seed):
    """One contact, or two frictionless ones, never hold an object: Q = 0 and no facet is the weakest."""
    from egws import grasp_quality

    contacts, _ = random_grasp(obj, np.random.default_rng(700 + seed))
    for grasp in (contacts[:1], tuple(replace(c, friction=0.0) for c in contacts[:2])):
        result = grasp_quality(obj, grasp, metrics=False)
        assert result.q == 0.0 and not result.force_closure and result.reason
        assert (result.weakest_facet, result.weakest_point, result.direction) == (None, None, None)
        assert not result.weakest_facets
        data = json.loads(json.dumps(result.to_dict()))
        assert data["weakest_facet"] is None and data["weakest_point"] is None


@pytest.mark.parametrize("seed", range(4))
def test_an_implausible_friction_coefficient_warns(seed):
    """mu drawn log-uniformly in (2, 1000): accepted with a warning (Q grows with mu without bound)."""
    from egws.exceptions import EgwsWarning

    rng = np.random.default_rng(800 + seed)
    mu = float(2.0 * 10.0 ** rng.uniform(0.01, math.log10(500.0)))
    with pytest.warns(EgwsWarning, match=rf"^friction {mu:g} is above any plausible Coulomb coefficient"):
        Contact(np.array([0.03, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), mu, 1.0)


# ------------------------------------------------------------------------------------------ mismatched grasps


@pytest.fixture(scope="module")
def analyzers(barrett, tmp_path_factory):
    """A Barrett analyzer for each shipped object, a random box and a copy of box.obj moved by 1 mm."""
    from egws import GraspAnalyzer

    box = load_object(object_path("box"))
    moved = tmp_path_factory.mktemp("moved") / "box.obj"
    trimesh.Trimesh(box.vertices + [0.001, 0.0, 0.0], box.faces, process=False).export(moved)
    meshes: dict[str, MeshLike] = {name: object_path(name) for name in ("box", "cylinder", "cup", "arbitrary")}
    meshes["random box"] = random_box(np.random.default_rng(7))
    meshes["box moved 1 mm"] = moved
    return {name: GraspAnalyzer(barrett, mesh) for name, mesh in meshes.items()}


def test_the_issues_cup_grasp_on_the_box_analyzer_is_refused(analyzers):
    """The issue's case: a grasp closed by the cup's analyzer and evaluated by the box's gave Q = 2.69 N."""
    cup = analyzers["cup"]
    grasp = cup.close("spherical", cup.scene.approach_pose("spherical", [0, 0, -1]))
    with pytest.raises(InvalidInput, match=r"^grasp was closed on 'cup' \(1740 facets\) but this analyzer evaluates"):
        analyzers["box"].evaluate(grasp)
    assert cup.evaluate(grasp).quality.q > 0.0


@pytest.mark.parametrize("seed", range(8))
def test_a_random_grasp_evaluated_on_another_object_is_refused(analyzers, seed):
    """Random object pair, preshape, approach and roll; the grasp also survives pickling with its key."""
    import pickle

    rng = np.random.default_rng(1000 + seed)
    names = list(analyzers)
    ours, theirs = (names[int(i)] for i in rng.choice(len(names), size=2, replace=False))
    closer = analyzers[ours]
    preshape = str(rng.choice(closer.hand.preshape_names))
    approach = rng.normal(size=3)
    pose = closer.scene.approach_pose(
        preshape, approach / np.linalg.norm(approach), float(rng.uniform(-math.pi, math.pi))
    )
    grasp = pickle.loads(pickle.dumps(closer.close(preshape, pose)))
    assert grasp.object_key == closer.scene.object_key
    closer.evaluate(grasp)  # its own analyzer takes it
    with pytest.raises(InvalidInput, match=r"^grasp was closed on .* but this analyzer evaluates "):
        analyzers[theirs].evaluate(grasp)


def test_a_grasp_on_the_box_evaluated_on_the_box_moved_by_1_mm_is_refused(analyzers):
    """Same file name and facet count: the message shows the digests that differ."""
    box = analyzers["box"]
    grasp = box.close("pinch", box.scene.approach_pose("pinch", [-1, 0, 0]))
    with pytest.raises(InvalidInput, match=r"closed on .* \[[0-9a-f]+\] but this analyzer evaluates .* \[[0-9a-f]+\]"):
        analyzers["box moved 1 mm"].evaluate(grasp)


def test_messages_in_the_users_words(tmp_path) -> None:
    """Issue 9: an empty OBJ, a mistyped frame and an absurd torque limit each get a sentence about what came."""
    import egws
    from egws.hand import allegro_urdf_path

    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(egws.InvalidMesh, match=r"empty\.obj has no vertices \(empty or not an OBJ file\)$"):
        egws.load_object(empty)
    with pytest.raises(egws.LinkNotFound, match=r"frame 'palm' is not in the model; available: palm_link, "):
        egws.Hand.from_urdf(allegro_urdf_path(), palm_frame="palm")
    analyzer = egws.GraspAnalyzer(egws.barrett_hand(torque_limits=1e9), egws.objects.object_path("box"))
    with pytest.raises(egws.InvalidHand, match=r"^the torque limits of .* give a contact force bound of .* N at "):
        analyzer.grasp("pinch", approach=[0, 0, -1])
