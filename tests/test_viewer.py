"""The 3D viewer: the view of a grasp (colours, weakest push, numbers) and the page as headless Chromium renders it."""

from __future__ import annotations

import dataclasses
import io
import socket
import subprocess
import sys

import coal
import numpy as np
import pinocchio as pin
import pytest

from egws import GraspAnalyzer
from egws.analyzer import GraspQuality
from egws.hand import Hand
from egws.objects import object_path
from egws.viewer.browser import find_chromium
from egws.viewer.geometry import hand_meshes, shape_mesh, visual_geometry
from egws.viewer.scene import NAN_RGB, WEAK_RGB, ColorScale, build_view, facet_colors


@pytest.fixture(scope="module")
def pinch(barrett: Hand) -> tuple[GraspAnalyzer, GraspQuality]:
    """The Barrett pinch of the box from above (force closure; each fingertip touches along a line: 6 contacts)."""
    analyzer = GraspAnalyzer(barrett.with_torque_limits(1.0), object_path("box"), friction=0.5)
    pose = analyzer.scene.approach_pose("pinch", (0.0, 0.0, -1.0), np.pi / 2)
    evaluation = analyzer.evaluate(analyzer.close("pinch", pose), all_facets=True)  # the heat map: every facet
    assert evaluation.force_closure and len(evaluation.contacts) == 6
    return analyzer, evaluation


def _port_is_free(port: int) -> bool:
    """Nothing listens on the port: a connection is refused and a new server can bind it (closed connections of
    the old one may linger in TIME_WAIT, which SO_REUSEADDR allows, as every server sets it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as client:
        if client.connect_ex(("127.0.0.1", port)) == 0:
            return False
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_facet_colors_nan_grey_inf_on_top_weak_red() -> None:
    """nan -> grey, inf -> the top of the scale (which only finite values set), weak facets red."""
    forces = np.array([1.0, 2.0, 3.0, np.nan, np.inf])
    colors, scale = facet_colors(forces, weak=(0,))
    assert scale == ColorScale(1.0, 3.0, False)
    np.testing.assert_allclose(colors[3], NAN_RGB)
    np.testing.assert_allclose(colors[4], colors[2])  # inf shown as the largest finite value
    np.testing.assert_allclose(colors[0], WEAK_RGB)
    assert not np.allclose(colors[1], colors[2])


def test_color_scale_is_logarithmic_beyond_two_decades() -> None:
    """Forces from 0.01 to 10 N (three decades): log scale, 1 N two thirds of the way up; ticks geometric."""
    _, scale = facet_colors(np.array([0.01, 1.0, 10.0]))
    assert scale is not None and scale.log
    assert scale.position(np.array([1.0]))[0] == pytest.approx(2.0 / 3.0)
    assert scale.ticks(3) == pytest.approx((0.01, np.sqrt(0.1), 10.0))
    assert facet_colors(np.full(4, np.nan))[1] is None
    _, linear = facet_colors(np.array([1.0, 50.0]))
    assert linear == ColorScale(1.0, 50.0, False)


@pytest.mark.parametrize(
    ("shape", "low", "high"),
    [
        (coal.Box(0.02, 0.04, 0.06), (-0.01, -0.02, -0.03), (0.01, 0.02, 0.03)),
        (coal.Sphere(0.01), (-0.01, -0.01, -0.01), (0.01, 0.01, 0.01)),
        (coal.Cylinder(0.01, 0.04), (-0.01, -0.01, -0.02), (0.01, 0.01, 0.02)),
        (coal.Capsule(0.01, 0.04), (-0.01, -0.01, -0.03), (0.01, 0.01, 0.03)),
        (coal.Cone(0.01, 0.04), (-0.01, -0.01, -0.02), (0.01, 0.01, 0.02)),
    ],
)
def test_primitive_meshes_fill_coal_shapes(shape: object, low: tuple[float, ...], high: tuple[float, ...]) -> None:
    """coal's primitives are centred on their frame, along z (a capsule's length excludes its caps, a cone's apex
    is at +h/2): the meshes' bounds say the same."""
    obj = pin.GeometryObject("g", 0, pin.SE3.Identity(), shape)
    mesh = shape_mesh(obj)
    assert mesh is not None
    vertices, faces = mesh
    np.testing.assert_allclose(vertices.min(axis=0), low, atol=1e-6)  # 24 segments and icospheres reach the axes
    np.testing.assert_allclose(vertices.max(axis=0), high, atol=1e-6)
    assert faces.shape[1] == 3 and faces.max() < len(vertices)


def test_hand_without_urdf_is_drawn_from_its_collision_shapes(barrett: Hand) -> None:
    bare = Hand(barrett.model, barrett.geometry, tip_frames=[f.tip_frame for f in barrett.fingers], palm_frame="palm")
    geometry, kind = visual_geometry(bare)
    assert kind == "collision" and geometry is bare.geometry
    meshes = hand_meshes(bare, geometry, bare.neutral(), np.eye(4))
    assert len(meshes) == len(bare.geometry.geometryObjects)


def test_view_of_force_closure_grasp(pinch: tuple[GraspAnalyzer, GraspQuality]) -> None:
    analyzer, evaluation = pinch
    view = build_view(evaluation, analyzer)
    facets = analyzer.object.facet_count
    assert view.vertices.shape == (3 * facets, 3) and view.colors.shape == (3 * facets, 3)
    assert view.weakest is not None and view.weakest.facet == evaluation.quality.weakest_facet
    assert view.weakest.force == pytest.approx(evaluation.q)
    point, direction = evaluation.quality.weakest_point, evaluation.quality.direction
    assert point is not None and direction is not None
    np.testing.assert_allclose(view.weakest.tip, point)
    push = view.weakest.tip - view.weakest.tail
    np.testing.assert_allclose(push / np.linalg.norm(push), direction[:3] / np.linalg.norm(direction[:3]), atol=1e-12)
    assert len(view.cones) == 6 and all(c.faces.shape == (24, 3) for c in view.cones)  # one cone per contact
    for cone, contact in zip(view.cones, evaluation.contacts, strict=True):
        np.testing.assert_allclose(cone.vertices[0], contact.position)  # apex on the contact
        assert np.all((cone.vertices[1:] - contact.position) @ contact.normal < 0.0)  # opening outward
    assert view.hand_geometry == "visual" and len(view.hand) == len(analyzer.hand.geometry.geometryObjects)
    numbers = dict(view.numbers)
    assert numbers["Q"] == f"{evaluation.q:.4g} N"
    assert numbers["allowable mass"].endswith("kg (gravity -z)")
    assert numbers["force model"].startswith("coupled (torque limits of the joints, conic")  # the default model


def test_view_without_force_closure_has_no_weakest_push(pinch: tuple[GraspAnalyzer, GraspQuality]) -> None:
    """Q = 0 (not force closure): no weakest facet drawn, no red facet, and the panel says why."""
    analyzer, evaluation = pinch
    quality = dataclasses.replace(
        evaluation.quality, q=0.0, force_closure=False, reason="not force closure: the origin is on the hull"
    )
    view = build_view(dataclasses.replace(evaluation, quality=quality), analyzer)
    assert view.weakest is None
    assert not np.any(np.all(np.isclose(view.colors, WEAK_RGB), axis=1))
    assert dict(view.numbers)["force closure"] == "no: not force closure: the origin is on the hull"


def test_import_does_not_load_viser() -> None:
    code = "import egws.viewer, egws.cli.view, sys; assert 'viser' not in sys.modules, 'viser imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_missing_viser_is_one_line(pinch: tuple[GraspAnalyzer, GraspQuality], monkeypatch: pytest.MonkeyPatch) -> None:
    from egws.cli import main
    from egws.viewer import show
    from egws.viewer.server import ViewerUnavailable

    monkeypatch.setitem(sys.modules, "viser", None)  # import viser raises ImportError
    with pytest.raises(ViewerUnavailable, match=r"^the 3D viewer needs viser: pip install viser$"):
        show(pinch[1], pinch[0], block=False)
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["view", "--object", "box", "--grasp", "pinch"]) == 1  # an EgwsError that is not bad input
    assert err.getvalue().count("\n") == 1 and "pip install viser" in err.getvalue()


def test_bad_viewer_input_is_refused(
    pinch: tuple[GraspAnalyzer, GraspQuality], monkeypatch: pytest.MonkeyPatch
) -> None:
    from egws import InvalidInput
    from egws.cli import main
    from egws.viewer import show

    with pytest.raises(InvalidInput, match="labels must have one name per evaluation"):
        show([pinch[1]], pinch[0], labels=["a", "b"], block=False)
    with pytest.raises(InvalidInput, match="at least one evaluated grasp"):
        show([], pinch[0], block=False)
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["view", "--object", "box", "--grasp", "pinch", "--port", "70000"]) == 2
    assert err.getvalue() == "egws: error: --port must be in [0, 65535], got 70000\n"


@pytest.mark.slow
def test_page_renders_the_scene_and_server_stops(
    pinch: tuple[GraspAnalyzer, GraspQuality], tmp_path: pytest.TempPathFactory
) -> None:
    """Headless Chromium loads the page; the picture shows the object in the colour map's hues and the red weakest
    push, and after stop() nothing listens on the port."""
    if find_chromium() is None:
        pytest.skip("headless Chromium is not installed (apt-get install chromium); the page cannot be rendered")
    pytest.importorskip("PIL")
    from matplotlib import colormaps
    from matplotlib.colors import rgb_to_hsv
    from PIL import Image

    from egws.viewer import show
    from egws.viewer.browser import distinct_colors, screenshot
    from egws.viewer.scene import CMAP

    analyzer, evaluation = pinch
    other = dataclasses.replace(evaluation, quality=dataclasses.replace(evaluation.quality, q=0.0, force_closure=False))
    server = show([evaluation, other], analyzer, labels=["pinch", "pinch, Q = 0"], port=0, block=False)
    port = server.port
    try:
        assert server.url == f"http://127.0.0.1:{port}/"
        with pytest.raises(Exception, match="candidate index"):
            server.select(2)
        server.select(1)
        server.step(1)  # wraps around to the first
        assert server.index == 0
        server.step(-1)
        assert server.index == 1
        server.select(0)
        png = screenshot(server.url, tmp_path / "viewer.png", size=(720, 480)).read_bytes()  # type: ignore[operator]
    finally:
        server.stop()
    assert _port_is_free(port), f"port {port} still bound after stop()"
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    assert image.shape == (480, 720, 3)
    assert distinct_colors(png) >= 200, "the page looks like a blank canvas"
    hsv = rgb_to_hsv(image / 255.0).reshape(-1, 3)
    colormap_hues = rgb_to_hsv(colormaps[CMAP](np.linspace(0.0, 1.0, 64))[:, :3])[:, 0]
    colored = hsv[hsv[:, 1] > 0.3, 0]  # saturated pixels (the grey hand and the white page are not)
    facets = int(np.count_nonzero(np.abs(colored[:, None] - colormap_hues[None, :]).min(axis=1) < 0.02))
    red = (image[..., 0] > 170) & (image[..., 1] < 70) & (image[..., 2] < 70)  # the weakest push
    assert facets > 2000, f"only {facets} pixels of the colour map's hues: the object was not drawn"
    assert red.sum() > 30, f"only {red.sum()} red pixels: the weakest push was not drawn"
