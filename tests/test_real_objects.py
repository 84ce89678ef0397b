"""Real objects as they come: units and scale, URDF/SDF/MJCF files, multi-body unions, slivers, open meshes, size."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from egws import Contact, EgwsWarning, InvalidInput, InvalidMesh, grasp_quality, load_object
from egws.closing import object_key
from egws.hand import Hand
from egws.mesh_union import INSTALL_HINT
from egws.object_report import hand_scale, size_warning
from egws.objects import obj_text
from egws.plotting.decimate import drawn_triangles
from egws.simulate.shapes import hull_volume, inertia, is_convex

BOX = (0.06, 0.06, 0.10)


def write(path: Path, mesh: trimesh.Trimesh) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(obj_text(mesh), encoding="ascii")
    return path


def raw(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces), process=False, validate=False)


def pinch(half_x: float, x0: float = 0.0) -> list[Contact]:
    """Three contacts on the x faces of a box centred at (x0, 0, 0) with half width ``half_x`` [m]."""
    return [
        Contact(np.array([x0 + half_x, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), 0.5, 1.0),
        Contact(np.array([x0 - half_x, 0.01, 0.01]), np.array([1.0, 0.0, 0.0]), 0.5, 2.0),
        Contact(np.array([x0 - half_x, -0.01, -0.01]), np.array([1.0, 0.0, 0.0]), 0.5, 2.0),
    ]


def egws_warnings(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, EgwsWarning)]


# --- units and scale ----------------------------------------------------------------------------------------------


def test_a_box_in_mm_loaded_with_units_mm_is_the_metre_box(tmp_path: Path) -> None:
    """The file holds the 60 x 60 x 100 mm box in mm: with ``units="mm"`` every vertex, the volume and Q are the
    metre box's; the object key (digest) differs from the same file read in metres, so no grasp crosses over."""
    metre = trimesh.creation.box(extents=BOX)
    path = write(tmp_path / "box_mm.obj", raw(metre.vertices * 1000.0, metre.faces))
    obj = load_object(path, units="mm")
    np.testing.assert_allclose(obj.vertices, metre.vertices, atol=1e-15)
    assert obj.volume == pytest.approx(0.06 * 0.06 * 0.1, rel=1e-12)
    q_mm, q_m = grasp_quality(obj, pinch(0.03)).q, grasp_quality(metre, pinch(0.03)).q
    assert q_mm > 0.0 and q_mm == pytest.approx(q_m, rel=1e-9)
    assert obj.report.units == "mm" and obj.report.scale == (1.0, 1.0, 1.0)
    in_metres = load_object(path)
    assert object_key(obj).digest != object_key(in_metres).digest
    assert object_key(obj) == object_key(load_object(path, units="mm"))


def test_scale_per_axis_and_units_combine(tmp_path: Path) -> None:
    """A unit cube in cm scaled by (6, 6, 10) is the 0.06 x 0.06 x 0.10 m box."""
    path = write(tmp_path / "cube.obj", trimesh.creation.box(extents=(1.0, 1.0, 1.0)))
    obj = load_object(path, units="cm", scale=(6.0, 6.0, 10.0))
    np.testing.assert_allclose(np.ptp(obj.vertices, axis=0), BOX, rtol=1e-12)
    assert obj.report.scale == (6.0, 6.0, 10.0)
    assert load_object(path, scale=0.5).volume == pytest.approx(0.125, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"units": "inch"}, "units must be one of m, cm, mm, got 'inch'"),
        ({"scale": -1.0}, "scale must be positive and finite, got -1.0"),
        ({"scale": (1.0, 2.0)}, "scale must be one number or three (x, y, z), got (1.0, 2.0)"),
    ],
)
def test_bad_units_and_scales_are_refused(tmp_path: Path, kwargs: dict, message: str) -> None:
    path = write(tmp_path / "cube.obj", trimesh.creation.box(extents=(1.0, 1.0, 1.0)))
    with pytest.raises(InvalidInput, match="^" + message.replace("(", r"\(").replace(")", r"\)") + "$"):
        load_object(path, **kwargs)


def test_size_warning_names_the_extents_and_the_fix() -> None:
    """An 80 m long can next to a 0.2 m hand is a can in mm; a 3 mm object under 20 mm fingertips is too small."""
    message = size_warning((0.05, 0.05, 80.0), hand_span=0.2, tip_size=0.02)
    assert message == "0.05 x 0.05 x 80 m is 400 times the hand's span 0.2 m: is the file in mm? --units mm"
    assert "--units cm" in size_warning((0.1, 0.1, 3.0), 0.2, 0.02)
    assert "far smaller than the hand's fingertip" in size_warning((0.003, 0.002, 0.001), 0.2, 0.02)
    assert size_warning(BOX, 0.2, 0.02) is None


def test_hand_scale_of_the_barrett_hand(barrett: Hand) -> None:
    """The Barrett's tips spread about 0.3 m apart with the fingers open; the distal segment is about 5 cm; the
    paper's box is within reach and the same box in mm (60 m) is not."""
    span, tip = hand_scale(barrett)
    assert 0.2 < span < 0.4 and 0.03 < tip < 0.07
    assert size_warning(BOX, span, tip) is None
    assert size_warning(np.asarray(BOX) * 1000.0, span, tip).endswith("is the file in mm? --units mm")


# --- description files ---------------------------------------------------------------------------------------------

URDF = """<robot name="duck">
  <link name="base">
    <inertial><origin xyz="0.001 0.002 0.003"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="3e-4"/></inertial>
    <visual><geometry><box size="1 1 1"/></geometry></visual>
    <collision><origin xyz="0.1 0 0"/>
      <geometry><mesh filename="package://toys/meshes/cube.obj" scale="0.03 0.03 0.05"/></geometry></collision>
  </link>
</robot>
"""

SDF = """<sdf version="1.7"><model name="duck"><link name="base"><pose>0 0 0.01 0 0 0</pose>
  <inertial><mass>0.3</mass><pose>0 0 0.02 0 0 0</pose></inertial>
  <collision name="body"><pose>0.1 0 0 0 0 0</pose>
    <geometry><mesh><uri>model://toys/meshes/cube.obj</uri><scale>0.03 0.03 0.05</scale></mesh></geometry></collision>
</link></model></sdf>
"""

MJCF = """<mujoco model="duck"><compiler meshdir="meshes"/>
  <asset><mesh name="cube" file="cube.obj" scale="0.03 0.03 0.05"/></asset>
  <worldbody><body name="duck" pos="0.1 0 0">
    <inertial pos="0 0 0" mass="0.4" diaginertia="1e-4 2e-4 3e-4"/>
    <geom type="mesh" mesh="cube"/>
    <geom type="box" size="0.5 0.5 0.5" contype="0" conaffinity="0"/>
  </body></worldbody>
</mujoco>
"""


@pytest.fixture
def toys(tmp_path: Path) -> Path:
    """A package folder ``toys`` with the 2 x 2 x 2 cube (arbitrary units) its files scale to 0.06 x 0.06 x 0.10 m."""
    write(tmp_path / "packages" / "toys" / "meshes" / "cube.obj", trimesh.creation.box(extents=(2.0, 2.0, 2.0)))
    return tmp_path / "packages"


def test_urdf_with_a_package_path_scale_origin_and_inertial(tmp_path: Path, toys: Path) -> None:
    """The cube scaled by (0.03, 0.03, 0.05) and moved 0.1 m along x; mass, centre and inertia from the file."""
    path = tmp_path / "elsewhere" / "duck.urdf"
    path.parent.mkdir()
    path.write_text(URDF)
    with pytest.raises(InvalidMesh, match="mesh 'package://toys/meshes/cube.obj' not found"):
        load_object(path)
    obj = load_object(path, package_dirs=[toys])
    np.testing.assert_allclose(np.ptp(obj.vertices, axis=0), BOX, rtol=1e-12)
    np.testing.assert_allclose(obj.vertices.mean(axis=0), [0.1, 0.0, 0.0], atol=1e-15)
    assert obj.mass == 0.2 and obj.report.kind == "urdf" and obj.report.center_of_mass == "file"
    np.testing.assert_allclose(obj.center_of_mass, [0.001, 0.002, 0.003])
    np.testing.assert_allclose(obj.inertia, np.diag([1e-4, 2e-4, 3e-4]))
    np.testing.assert_allclose(inertia(obj, 0.4), np.diag([2e-4, 4e-4, 6e-4]))  # scaled from the file's mass


def test_urdf_inside_its_package_needs_no_package_dir(toys: Path) -> None:
    path = toys / "toys" / "urdf" / "duck.urdf"
    path.parent.mkdir()
    path.write_text(URDF)
    assert load_object(path).facet_count == 12


def test_sdf_with_a_model_path_and_poses(tmp_path: Path, toys: Path) -> None:
    """Link pose (0, 0, 0.01) then collision pose (0.1, 0, 0): the box's centre at (0.1, 0, 0.01); the inertial's
    pose (0, 0, 0.02) in the link frame puts the centre of mass at (0, 0, 0.03)."""
    path = tmp_path / "duck.sdf"
    path.write_text(SDF)
    obj = load_object(path, package_dirs=[toys])
    np.testing.assert_allclose(np.ptp(obj.vertices, axis=0), BOX, rtol=1e-12)
    np.testing.assert_allclose(obj.vertices.mean(axis=0), [0.1, 0.0, 0.01], atol=1e-15)
    assert obj.mass == 0.3 and obj.inertia is None
    np.testing.assert_allclose(obj.center_of_mass, [0.0, 0.0, 0.03])


def test_mjcf_with_meshdir_scale_and_a_visual_geom_skipped(toys: Path) -> None:
    """The visual box (contype = conaffinity = 0) is not collision geometry: 12 facets of the scaled cube."""
    path = toys / "toys" / "duck.xml"
    path.write_text(MJCF)
    obj = load_object(path)
    assert obj.facet_count == 12 and obj.report.kind == "mjcf"
    np.testing.assert_allclose(np.ptp(obj.vertices, axis=0), BOX, rtol=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, [0.1, 0.0, 0.0], atol=1e-15)
    assert obj.mass == 0.4
    # units and scale apply on top of the file: the inertia's second moments scale with the squared factors
    doubled = load_object(path, scale=2.0)
    np.testing.assert_allclose(doubled.center_of_mass, [0.2, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(doubled.inertia, 4.0 * np.diag([1e-4, 2e-4, 3e-4]), rtol=1e-12)


def test_mjcf_box_primitives_are_half_sizes_and_several_geoms_unite(tmp_path: Path) -> None:
    """Two boxes of half sizes (0.03, 0.03, 0.05) at x = 0 and x = 0.06 touch: their union is 0.12 x 0.06 x 0.10."""
    path = tmp_path / "two.xml"
    path.write_text(
        '<mujoco><worldbody><body><geom type="box" size="0.03 0.03 0.05"/>'
        '<geom type="box" size="0.03 0.03 0.05" pos="0.06 0 0"/></body></worldbody></mujoco>'
    )
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        obj = load_object(path)
    assert egws_warnings(record) == [f"{path}: 2 bodies united, 4 internal facets dropped"]
    assert obj.report.parts == 2 and obj.report.united and obj.watertight
    np.testing.assert_allclose(np.ptp(obj.vertices, axis=0), (0.12, 0.06, 0.10), rtol=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, [0.03, 0.0, 0.0], atol=1e-15)


def test_a_description_that_is_not_one_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "notes.xml"
    path.write_text("<notes/>")
    with pytest.raises(InvalidMesh, match="expected a <mujoco> file, got <notes>"):
        load_object(path)


# --- multi-body meshes --------------------------------------------------------------------------------------------


def two_boxes(shift: float) -> trimesh.Trimesh:
    a = trimesh.creation.box(extents=BOX)
    b = trimesh.creation.box(extents=BOX)
    b.apply_translation([shift, 0.0, 0.0])
    return trimesh.util.concatenate([a, b])


def test_overlapping_boxes_become_their_union() -> None:
    """Boxes at x = 0 and x = 0.03 overlap: the union is the box [-0.03, 0.06] x ..., volume 0.09 * 0.06 * 0.1,
    centre (0.015, 0, 0); the +x face of one and the -x face of the other (2 triangles each) are inside it."""
    with pytest.warns(EgwsWarning, match="mesh: 2 bodies united, 4 internal facets dropped"):
        obj = load_object(two_boxes(0.03))
    assert obj.watertight and obj.report.bodies == 2 and obj.report.remaining == 1 and obj.report.internal == 4
    assert obj.volume == pytest.approx(0.09 * 0.06 * 0.1, rel=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, [0.015, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(obj.vertices.min(axis=0), [-0.03, -0.03, -0.05], atol=1e-15)
    np.testing.assert_allclose(obj.vertices.max(axis=0), [0.06, 0.03, 0.05], atol=1e-15)
    on_surface = np.isclose(np.abs(obj.centroids - [0.015, 0.0, 0.0]), [0.045, 0.03, 0.05], atol=1e-12)
    assert np.all(on_surface.any(axis=1))  # every facet lies on the outer box


def test_touching_boxes_q_is_the_outer_surfaces() -> None:
    """Two equal boxes touching at x = 0.03: the union's facets are the 20 outer ones of the raw mesh, so its Q
    equals Q over the raw mesh without the 4 interface facets; the raw mesh (union=False) also has the interface
    pushes in its task wrench space, so its Q can only be lower."""
    mesh = two_boxes(0.06)
    obj = load_object(mesh)
    assert obj.facet_count == 20 and obj.report.internal == 4
    np.testing.assert_allclose(obj.center_of_mass, [0.03, 0.0, 0.0], atol=1e-15)
    interface = np.isclose(mesh.triangles_center[:, 0], 0.03)
    outer = trimesh.Trimesh(mesh.vertices, mesh.faces[~interface], process=True)
    contacts = pinch(0.06, x0=0.03)
    q_union = grasp_quality(obj, contacts).q
    assert q_union == pytest.approx(grasp_quality(outer, contacts).q, rel=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EgwsWarning)
        kept = load_object(mesh, union=False)
    assert kept.facet_count == 24 and not kept.report.united and kept.report.bodies == 2
    assert grasp_quality(kept, contacts).q <= q_union * (1.0 + 1e-12)


def test_touching_hulls_of_different_sizes() -> None:
    """A 6 cm cube and a 4 cm cube on its +x face: volume 0.06^3 + 0.04^3, the volume-weighted centre; the small
    cube's -x face (2 triangles) is internal, the big cube's +x face is partly outside and stays (re-triangulated)."""
    big = trimesh.creation.box(extents=(0.06, 0.06, 0.06))
    small = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    small.apply_translation([0.05, 0.0, 0.0])
    obj = load_object(trimesh.util.concatenate([big, small]))
    volumes = np.array([0.06**3, 0.04**3])
    assert obj.volume == pytest.approx(volumes.sum(), rel=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, [volumes[1] * 0.05 / volumes.sum(), 0.0, 0.0], atol=1e-15)
    assert obj.report.internal == 2 and obj.watertight


def test_without_manifold3d_a_multi_body_mesh_says_how_to_unite(monkeypatch: pytest.MonkeyPatch) -> None:
    import egws.mesh_union

    monkeypatch.setattr(egws.mesh_union, "_manifold_module", lambda: None)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        obj = load_object(two_boxes(0.03))
    assert egws_warnings(record)[0] == f"mesh: 2 bodies, {INSTALL_HINT}"
    assert obj.facet_count == 24 and not obj.report.united


# --- slivers, duplicates, open meshes --------------------------------------------------------------------------------

TETRA = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]])
TETRA_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_a_closed_mesh_with_a_t_junction_sliver_stays_closed() -> None:
    r"""Split facet (0, 1, 3) of the tetrahedron at the midpoint m of edge 0-1 and stitch the T-junction on the
    neighbour (0, 2, 1) with the zero-area sliver (0, 1, m): closed, and its centre of mass is the volumetric
    :math:`(0.025, 0.025, 0.025)`, not the surface centroid (what dropping the sliver gave)."""
    vertices = np.vstack([TETRA, [[0.05, 0.0, 0.0]]])
    faces = np.array([[0, 2, 1], [0, 4, 3], [4, 1, 3], [0, 3, 2], [1, 2, 3], [0, 1, 4]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", EgwsWarning)
        obj = load_object(raw(vertices, faces))
    assert obj.watertight and obj.skipped_facets == (5,)
    assert obj.volume == pytest.approx(0.1**3 / 6.0, rel=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, [0.025] * 3, atol=1e-15)
    surface = (obj.areas[:, None] * obj.centroids).sum(axis=0) / obj.areas.sum()
    assert np.linalg.norm(surface - 0.025) > 1e-3


def test_duplicated_facets_are_counted_once() -> None:
    """A facet repeated twice: closed, the volume counted once, the repeats kept in place (same wrench)."""
    faces = np.vstack([TETRA_FACES, TETRA_FACES[[2, 2]]])
    obj = load_object(raw(TETRA, faces))
    assert obj.watertight and obj.facet_count == 6 and obj.report.merged == 2
    assert obj.volume == pytest.approx(0.1**3 / 6.0, rel=1e-12)


def test_an_open_cup_is_a_thin_shell_with_one_warning() -> None:
    """A cylinder without its top cap (one sheet): the mouth is 1/3 of the filled surface (pi r^2 of
    pi r^2 + 2 pi r h + pi r^2 with h = r), so the surface centroid is used, said in one warning."""
    cylinder = trimesh.creation.cylinder(radius=0.04, height=0.04, sections=32)
    top = np.isclose(cylinder.triangles_center[:, 2], 0.02) & np.isclose(cylinder.face_normals[:, 2], 1.0)
    cup = raw(cylinder.vertices, cylinder.faces[~top])
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        obj = load_object(cup)
    messages = egws_warnings(record)
    assert len(messages) == 1 and "area-weighted surface centroid" in messages[0] and "1 holes" in messages[0]
    assert obj.report.notes == tuple(messages)
    assert not obj.watertight and obj.report.center_of_mass == "surface"
    expected = (cup.area_faces[:, None] * cup.triangles_center).sum(axis=0) / cup.area
    np.testing.assert_allclose(obj.center_of_mass, expected, atol=1e-15)


def test_a_scan_with_a_small_hole_uses_the_filled_volume() -> None:
    """An icosphere (1280 facets) off centre at (0.01, 0, 0) missing one facet: the hole is 0.08 % of the surface,
    so the centre of mass is the filled solid's, the sphere's centre (the surface centroid is 0.04 mm off)."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    sphere.apply_translation([0.01, 0.0, 0.0])
    with pytest.warns(EgwsWarning, match=r"\(1 holes, 0\.1% of the surface\); using the centre of mass of the volume"):
        obj = load_object(raw(sphere.vertices, sphere.faces[1:]))
    assert obj.report.center_of_mass == "filled holes"
    np.testing.assert_allclose(obj.center_of_mass, [0.01, 0.0, 0.0], atol=1e-6)


# --- large meshes ---------------------------------------------------------------------------------------------------


def test_a_200k_facet_mesh_loads_and_is_checked_for_convexity_in_blocks() -> None:
    """A UV sphere of 200,000 facets (a convex scan-like mesh): closed, its volume the polyhedron's, convex."""
    unit = trimesh.creation.uv_sphere(radius=1.0, count=[227, 227])  # closed at radius 1 (trimesh merges its poles)
    sphere = raw(unit.vertices * 0.05, unit.faces)
    assert len(sphere.faces) >= 200_000
    obj = load_object(sphere)
    assert obj.watertight and obj.facet_count == len(sphere.faces)
    assert obj.volume == pytest.approx(float(unit.volume) * 0.05**3, rel=1e-9)
    assert is_convex(obj)


def test_is_convex_and_hull_volume_on_small_cases() -> None:
    from egws.objects import cup

    assert is_convex(load_object(trimesh.creation.box(extents=BOX)))
    assert not is_convex(load_object(cup()))
    assert hull_volume(TETRA) == pytest.approx(0.1**3 / 6.0, rel=1e-12)
    assert hull_volume(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])) == 0.0


def test_a_large_mesh_is_drawn_decimated_with_each_triangle_its_weakest_facet() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=0.05)  # 81,920 facets
    obj = load_object(sphere)
    forces = np.random.default_rng(0).uniform(1.0, 2.0, obj.facet_count)
    drawn = drawn_triangles(obj, forces)
    assert 5_000 < len(drawn.triangles) < 40_000
    grouped = drawn.group >= 0
    drawn_area = 0.5 * np.linalg.norm(
        np.cross(drawn.triangles[:, 1] - drawn.triangles[:, 0], drawn.triangles[:, 2] - drawn.triangles[:, 0]), axis=1
    )
    assert drawn_area.sum() == pytest.approx(obj.areas.sum(), rel=0.05)  # the same surface, coarser
    expected = np.full(len(drawn.triangles), np.inf)
    np.minimum.at(expected, drawn.group[grouped], forces[grouped])
    np.testing.assert_array_equal(drawn.forces, expected)
