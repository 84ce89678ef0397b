"""Object meshes: loading from every source, validation errors, open and inward meshes, zero-area facets."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from egws import EgwsWarning, InvalidInput, InvalidMesh, ObjectModel, grasp_quality, load_object


def exactly(message: str) -> str:
    return "^" + re.escape(message) + "$"


def cube(half: float = 1.0) -> trimesh.Trimesh:
    """The 12-facet cube [-half, half]^3, outward winding."""
    return trimesh.creation.box(extents=[2.0 * half] * 3)


def raw(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """A trimesh that keeps the given arrays as they are (no merging, no reordering)."""
    return trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces), process=False, validate=False)


# --- sources --------------------------------------------------------------------------------------------------


def test_load_from_path(vector: dict) -> None:
    path: Path = vector["mesh"]
    for source in (path, str(path)):
        obj = load_object(source)
        assert obj.source == path
        assert obj.facet_count == 48
        assert obj.watertight
        assert obj.volume == pytest.approx(0.06**3, rel=1e-12)
        np.testing.assert_allclose(obj.center_of_mass, 0.0, atol=1e-15)
        np.testing.assert_allclose(obj.areas.sum(), 6 * 0.06**2, rtol=1e-12)
        assert obj.skipped_facets == ()
    # facet order is the file's: same faces as trimesh reads without processing
    np.testing.assert_array_equal(obj.faces, trimesh.load(str(path), force="mesh", process=False).faces)


def test_load_from_trimesh_and_object_model() -> None:
    mesh = cube(0.5)
    obj = load_object(mesh)
    assert isinstance(obj, ObjectModel)
    assert obj.source is None and obj.facet_count == 12
    np.testing.assert_allclose(obj.normals, mesh.face_normals, atol=1e-15)
    np.testing.assert_allclose(obj.centroids, mesh.triangles_center, atol=1e-15)
    np.testing.assert_allclose(obj.areas, mesh.area_faces, atol=1e-15)
    assert obj.volume == pytest.approx(1.0, rel=1e-12)
    assert load_object(obj) is obj
    for arr in (obj.vertices, obj.faces, obj.normals, obj.centroids, obj.areas, obj.valid, obj.center_of_mass):
        assert not arr.flags.writeable
    back = obj.to_trimesh()
    np.testing.assert_array_equal(back.faces, obj.faces)
    np.testing.assert_array_equal(back.vertices, obj.vertices)


# --- errors ---------------------------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nothing.obj"
    with pytest.raises(InvalidMesh, match=exactly(f"mesh file not found: {missing}")) as info:
        load_object(missing)
    assert isinstance(info.value, InvalidInput) and isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("broken.ply", "ply\nbroken", "cannot read mesh {path}: "),
        ("garbage.obj", "this is not a mesh\n", "{path} has no vertices (empty or not an OBJ file)"),  # issue 9
        ("empty.obj", "", "{path} has no vertices (empty or not an OBJ file)"),
        ("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "cannot read mesh {path}: "),
    ],
)
def test_unreadable_file(tmp_path: Path, name: str, content: str, message: str) -> None:
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(InvalidMesh, match="^" + re.escape(message.format(path=path))):
        load_object(path)


@pytest.mark.parametrize(
    ("mesh", "message"),
    [
        (trimesh.Trimesh(), "mesh: vertices must have shape (V, 3) with V >= 3, got (0, 3)"),
        (raw(np.eye(3), np.zeros((0, 3), int)), "mesh: faces must have shape (F, 3) with F >= 1 triangles, got (0, 3)"),
        (raw([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], [[0, 1, 2]]), "mesh: vertices must be finite, found NaN or inf"),
        (raw([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], [[0, 1, 2]]), "mesh: vertices must be finite, found NaN or inf"),
        (raw(np.eye(3), [[0, 1, 5]]), "mesh: face indices must lie in [0, 3), got 0..5"),
        (raw(np.eye(3), [[-1, 1, 2]]), "mesh: face indices must lie in [0, 3), got -1..2"),
        (raw([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]]), "mesh: no facet has positive area (degenerate mesh)"),
        (
            raw([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1], [2, 2, 2]]),
            "mesh: no facet has positive area (degenerate mesh)",
        ),
    ],
    ids=["empty", "no-faces", "nan-vertex", "inf-vertex", "index-too-big", "negative-index", "collinear", "repeated"],
)
def test_invalid_meshes(mesh: trimesh.Trimesh, message: str) -> None:
    with pytest.raises(InvalidMesh, match=exactly(message)):
        load_object(mesh)


@pytest.mark.filterwarnings("ignore:invalid value encountered in divide:RuntimeWarning")  # trimesh's centre of mass
def test_closed_flat_mesh_encloses_no_volume() -> None:
    """A tetrahedron whose four vertices are coplanar: closed and consistently wound, every facet of positive area,
    yet the enclosed volume is 0."""
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    f = [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]
    with pytest.raises(InvalidMesh, match=exactly("mesh: the closed mesh encloses no volume (flat or degenerate)")):
        load_object(raw(v, f))


def test_not_a_mesh() -> None:
    with pytest.raises(InvalidMesh, match=exactly("mesh must be a path, a trimesh.Trimesh or an ObjectModel, got int")):
        load_object(3)  # type: ignore[arg-type]


# --- open, inward and degenerate meshes -----------------------------------------------------------------------


def test_open_mesh_warns_and_uses_the_area_weighted_centroid() -> None:
    r"""Cube :math:`[-1, 1]^3` without one triangle :math:`r`.

    The full surface is centrally symmetric, so :math:`\sum_i A_i c_i = 0`; without :math:`r` the sum is
    :math:`-A_r c_r` over the remaining area :math:`24 - A_r = 22` (:math:`A_r = 2`), hence the centre of mass
    :math:`-2 c_r / 22 = -c_r / 11`.
    """
    full = cube()
    removed = 3
    keep = np.delete(np.arange(12), removed)
    c_r = full.triangles_center[removed]
    with pytest.warns(EgwsWarning, match="mesh: mesh is not watertight; using the area-weighted surface centroid"):
        obj = load_object(raw(full.vertices, full.faces[keep]))
    assert not obj.watertight
    assert np.isnan(obj.volume)
    assert obj.facet_count == 11
    np.testing.assert_allclose(obj.center_of_mass, -c_r / 11.0, atol=1e-15)
    assert np.abs(obj.center_of_mass).max() > 0.01  # not the cube's centre
    np.testing.assert_allclose(obj.normals, full.face_normals[keep], atol=1e-15)


def test_inward_wound_mesh_is_flipped_with_a_warning() -> None:
    full = cube(0.5)
    with pytest.warns(EgwsWarning, match="facets are wound inward; flipping them so normals point outward"):
        obj = load_object(raw(full.vertices, full.faces[:, ::-1]))
    np.testing.assert_allclose(obj.normals, full.face_normals, atol=1e-15)
    # outward: each normal points away from the centre
    assert np.all(np.einsum("ij,ij->i", obj.normals, obj.centroids - obj.center_of_mass) > 0)
    np.testing.assert_array_equal(obj.faces, full.faces)
    assert obj.volume == pytest.approx(1.0, rel=1e-12)


def test_closed_outward_mesh_loads_without_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        obj = load_object(cube())
    assert obj.watertight


def test_zero_area_facet_is_kept_flagged_and_skipped(box: trimesh.Trimesh, make_box_contact) -> None:
    """Insert a degenerate triangle (0, 0, 1) at index 5: the other facets keep their indices in the file order."""
    bad = 5
    faces = np.insert(np.asarray(box.faces), bad, [0, 0, 1], axis=0)
    obj = load_object(raw(box.vertices, faces))
    assert obj.facet_count == 13
    assert obj.skipped_facets == (bad,)
    assert obj.valid.tolist() == [k != bad for k in range(13)]
    assert obj.watertight
    np.testing.assert_array_equal(obj.faces, faces)
    np.testing.assert_array_equal(obj.normals[bad], 0.0)
    assert obj.areas[bad] == 0.0
    np.testing.assert_allclose(np.delete(obj.normals, bad, axis=0), box.face_normals, atol=1e-15)

    contacts = [
        make_box_contact(0, 1, 0.0, 0.0, 0.5, 1.0),
        make_box_contact(0, -1, 0.3, 0.2, 0.5, 2.0),
        make_box_contact(0, -1, -0.3, -0.2, 0.5, 2.0),
    ]
    result = grasp_quality(obj, contacts)
    reference = grasp_quality(box, contacts)
    assert result.skipped_facets == (bad,)
    assert np.isnan(result.facet_forces[bad])
    assert np.all(np.isfinite(np.delete(result.facet_forces, bad)))
    np.testing.assert_allclose(np.delete(result.facet_forces, bad), reference.facet_forces, rtol=1e-12)
    assert result.q == pytest.approx(reference.q, rel=1e-12)
    shift = int(reference.weakest_facet >= bad)
    assert result.weakest_facet == reference.weakest_facet + shift


# --- torque length --------------------------------------------------------------------------------------------


def test_default_torque_length_of_a_centred_cube() -> None:
    """6 cm cube centred on its centre of mass: the bounding box's max corner is (0.03, 0.03, 0.03), median 0.03."""
    mesh = cube(0.03)
    assert load_object(mesh).default_torque_length() == pytest.approx(0.03, rel=1e-12)
    moved = mesh.copy()
    moved.apply_translation([1.0, -2.0, 0.5])
    obj = load_object(moved)
    np.testing.assert_allclose(obj.center_of_mass, [1.0, -2.0, 0.5], atol=1e-12)
    assert obj.default_torque_length() == pytest.approx(0.03, rel=1e-9)


def test_default_torque_length_of_a_box_and_its_fallback() -> None:
    """Box of extents (0.1, 0.08, 0.06): max corner (0.05, 0.04, 0.03), median 0.04.

    Measured from that corner the median is 0, so the length falls back to the farthest vertex's distance,
    :math:`\\sqrt{0.1^2 + 0.08^2 + 0.06^2} = \\sqrt{0.02}`.
    """
    obj = load_object(trimesh.creation.box(extents=[0.1, 0.08, 0.06]))
    assert obj.default_torque_length() == pytest.approx(0.04, rel=1e-12)
    assert obj.default_torque_length(np.array([0.05, 0.04, 0.03])) == pytest.approx(np.sqrt(0.02), rel=1e-12)
