"""Tests of the paper's four objects: facet counts, solidity, centring, dimensions and the shipped files."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from egws import objects
from egws.exceptions import InvalidInput
from egws.objects import FACET_COUNTS, PAPER_OBJECTS, object_path

NAMES = list(PAPER_OBJECTS)


@pytest.fixture(scope="module")
def meshes() -> dict[str, trimesh.Trimesh]:
    return {name: make() for name, make in PAPER_OBJECTS.items()}


def winding_number(mesh: trimesh.Trimesh, point: np.ndarray) -> float:
    """Generalised winding number of ``point`` (Van Oosterom-Strackee solid angles / 4 pi): 1 in, 0 out."""
    a, b, c = (mesh.vertices[mesh.faces[:, k]] - point for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
    den += np.einsum("ij,ij->i", c, a) * lb
    return float(np.sum(np.arctan2(num, den)) / (2.0 * np.pi))


def test_facet_counts_are_the_papers_and_the_shipped_files(meshes):
    """FACET_COUNTS, the paper's Table 1 rows of the reproduce cases (1200, 1044, 1740, 306 "meshes"), the
    generated meshes and the shipped OBJ files (their ``f`` lines counted here, without a mesh loader) agree."""
    from egws.reproduce import CASES

    assert NAMES == ["box", "cylinder", "cup", "arbitrary"] and set(FACET_COUNTS) == set(NAMES)
    table1 = {case.object: case.paper.meshes for case in CASES if case.table == 1}
    assert table1 == FACET_COUNTS
    for name in NAMES:
        lines = object_path(name).read_text(encoding="utf-8").splitlines()
        assert sum(line.startswith("f ") for line in lines) == FACET_COUNTS[name] == len(meshes[name].faces), name


@pytest.mark.parametrize("name", NAMES)
def test_mesh_is_a_clean_centred_solid(meshes, name):
    mesh = meshes[name]
    assert mesh.faces.shape == (FACET_COUNTS[name], 3)
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0.0  # outward normals
    np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-9)
    assert mesh.area_faces.min() > 1e-7  # [m^2]; no zero-area facet
    assert len(np.unique(mesh.vertices, axis=0)) == len(mesh.vertices)
    assert np.array_equal(np.unique(mesh.faces), np.arange(len(mesh.vertices)))  # every vertex used
    # outward winding: +1 at the centre of mass (in the cup's cavity: 0), 0 far away
    inside = 0.0 if name == "cup" else 1.0
    assert winding_number(mesh, np.zeros(3)) == pytest.approx(inside, abs=1e-9)
    assert winding_number(mesh, np.array([1.0, 1.0, 1.0])) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_generation_is_deterministic(meshes, name):
    again = PAPER_OBJECTS[name]()
    assert np.array_equal(again.faces, meshes[name].faces)
    assert np.array_equal(again.vertices, meshes[name].vertices)


@pytest.mark.parametrize("name", NAMES)
def test_shipped_file_equals_regeneration(meshes, name):
    """A generator changed without running ``python -m egws.objects`` fails here."""
    path = object_path(name)
    assert path.is_file(), f"{path} missing: run python -m egws.objects"
    shipped = trimesh.load(path, force="mesh", process=False)
    assert isinstance(shipped, trimesh.Trimesh)
    assert np.array_equal(shipped.faces, meshes[name].faces)  # same facets, same order
    np.testing.assert_allclose(shipped.vertices, meshes[name].vertices, rtol=0.0, atol=1e-9)


def test_write_objects_round_trips_exactly(tmp_path, meshes):
    paths = objects.write_objects(tmp_path / "out")
    again = objects.write_objects(tmp_path / "again")
    assert [p.read_bytes() for p in paths] == [p.read_bytes() for p in again]  # stable text
    assert [p.name for p in paths] == [f"{name}.obj" for name in NAMES]
    for path in paths:
        loaded = trimesh.load(path, force="mesh", process=False)
        assert isinstance(loaded, trimesh.Trimesh)
        assert np.array_equal(loaded.faces, meshes[path.stem].faces)
        np.testing.assert_allclose(loaded.vertices, meshes[path.stem].vertices, rtol=0.0, atol=1e-12)


def test_main_writes_to_out(tmp_path, capsys):
    objects.main(["--out", str(tmp_path)])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{n}.obj" for n in NAMES)
    assert str(tmp_path / "cup.obj") in capsys.readouterr().out


def test_box_dimensions(meshes):
    mesh = meshes["box"]
    np.testing.assert_allclose(mesh.extents, objects.BOX_SIZE, atol=1e-12)
    np.testing.assert_allclose(mesh.bounds.sum(axis=0), 0.0, atol=1e-12)  # centred box
    assert mesh.volume == pytest.approx(np.prod(objects.BOX_SIZE), rel=1e-12)
    # 10 x 10 grid: each face has 11 distinct coordinates along each of its edges
    for axis in range(3):
        assert len(np.unique(np.round(mesh.vertices[:, axis], 12))) == objects.BOX_DIVISIONS + 1


def test_cylinder_dimensions(meshes):
    mesh = meshes["cylinder"]
    radius = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    assert radius.max() == pytest.approx(objects.CYLINDER_RADIUS, abs=1e-12)
    assert mesh.extents[2] == pytest.approx(objects.CYLINDER_HEIGHT, abs=1e-12)
    np.testing.assert_allclose(mesh.bounds[:, 2], [-0.06, 0.06], atol=1e-12)
    # volume of the prism on a regular 29-gon inscribed in the circle
    n = objects.SECTIONS
    polygon = 0.5 * n * objects.CYLINDER_RADIUS**2 * np.sin(2.0 * np.pi / n)
    assert mesh.volume == pytest.approx(polygon * objects.CYLINDER_HEIGHT, rel=1e-9)


def test_cup_dimensions_and_cavity(meshes):
    mesh = meshes["cup"]
    r_out, r_in = objects.CUP_RADIUS, objects.CUP_RADIUS - objects.CUP_WALL
    h, b = objects.CUP_HEIGHT, objects.CUP_BOTTOM
    radius = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    assert radius.max() == pytest.approx(r_out, abs=1e-12)
    assert mesh.extents[2] == pytest.approx(h, abs=1e-12)
    z_c = (r_out**2 * h**2 / 2 - r_in**2 * (h - b) * (h + b) / 2) / (r_out**2 * h - r_in**2 * (h - b))
    assert z_c == pytest.approx(0.04333, abs=1e-5)  # the value in the docstring
    bottom = mesh.bounds[0, 2]
    assert bottom == pytest.approx(-z_c, abs=1e-12)
    # the inner wall is at r_in and the inner bottom at height b
    inner = np.isclose(radius, r_in, atol=1e-12)
    assert inner.sum() == 11 * objects.SECTIONS  # rim edge + 10 rings down the inner wall
    assert mesh.vertices[inner, 2].min() == pytest.approx(bottom + b, abs=1e-12)
    # cavity: the axis just above the inner bottom is outside; the wall and the base are solid
    axis = np.array([0.0, 0.0, bottom + b + 0.002])
    wall = np.array([r_in + objects.CUP_WALL / 2, 0.0, bottom + h / 2])
    base = np.array([0.0, 0.0, bottom + b / 2])
    assert winding_number(mesh, axis) == pytest.approx(0.0, abs=1e-9)
    assert winding_number(mesh, wall) == pytest.approx(1.0, abs=1e-9)
    assert winding_number(mesh, base) == pytest.approx(1.0, abs=1e-9)
    assert list(mesh.contains([axis, wall, base])) == [False, True, True]
    solid = np.pi * (r_out**2 * h - r_in**2 * (h - b))
    assert mesh.volume == pytest.approx(solid, rel=0.01)  # 29-gon vs circle: -0.8 %


def test_arbitrary_is_an_irregular_convex_blob(meshes):
    mesh = meshes["arbitrary"]
    assert len(mesh.vertices) == objects.ARBITRARY_POINTS  # every point is a hull vertex: 2 * 155 - 4 facets
    assert mesh.is_convex
    np.testing.assert_allclose(mesh.extents, (0.133, 0.106, 0.086), atol=1e-3)  # as documented
    assert np.ptp(mesh.extents) > 0.02  # not a sphere
    # not mirror-symmetric about x = 0: the egg term moves the bounds off centre
    assert abs(mesh.bounds.sum(axis=0)[0]) > 1e-4


@pytest.mark.parametrize("name", NAMES)
def test_object_path(name):
    path = object_path(name)
    assert path.name == f"{name}.obj"
    assert path.parent == objects.DATA_DIR
    assert path.parent.parts[-3:] == ("egws", "data", "objects")


def test_unknown_name_lists_valid_names():
    with pytest.raises(InvalidInput, match="unknown object 'sphere'; valid names: box, cylinder, cup, arbitrary"):
        object_path("sphere")
    with pytest.raises(ValueError):
        object_path("Box")
