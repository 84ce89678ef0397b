"""Pictures: valid PNGs of the expected size, the weakest facet in red, degenerate results, the Q bar chart."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from PIL import Image

from egws import Contact, InvalidInput, grasp_quality
from egws.analyzer import GraspAnalyzer, GraspQuality
from egws.hand import Hand, barrett_hand
from egws.mesh import ObjectModel, load_object
from egws.objects import object_path
from egws.plotting import (
    DEFAULT_DPI,
    FIGSIZE,
    hand_polygons,
    needs_log_scale,
    plot_q_comparison,
    render_grasp,
    render_quality,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Pixel size of a grasp picture: 8 x 6 in at 110 dpi.
GRASP_SIZE = (round(FIGSIZE[0] * DEFAULT_DPI), round(FIGSIZE[1] * DEFAULT_DPI))


@pytest.fixture(scope="module")
def cup_grasp() -> tuple[Hand, ObjectModel, GraspQuality]:
    """The Barrett spherical grasp of the cup from above (force closure, Q about 2.2 N)."""
    analyzer = GraspAnalyzer(barrett_hand(torque_limits=1.0), object_path("cup"), friction=0.5)
    grasp = analyzer.close("spherical", analyzer.scene.approach_pose("spherical", [0, 0, -1]))
    result = analyzer.evaluate(grasp)
    assert result.force_closure
    return analyzer.hand, analyzer.object, result


@pytest.fixture(scope="module")
def box() -> ObjectModel:
    return load_object(object_path("box"))


def contact(position: list[float], normal: list[float], friction: float, max_force: float) -> Contact:
    return Contact(np.array(position, dtype=float), np.array(normal, dtype=float), friction, max_force)


def read_png(path: Path) -> np.ndarray:
    """The picture as an (H, W, 3) uint8 array, after checking the PNG signature."""
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(path) as image:
        assert image.format == "PNG"
        return np.asarray(image.convert("RGB"))


SVG = "{http://www.w3.org/2000/svg}"


def svg_colours(root: ElementTree.Element) -> set[str]:
    """The fill and stroke colours (``#rrggbb``) of an SVG's elements."""
    return {colour for element in root.iter() for colour in re.findall(r"#[0-9a-f]{6}", element.get("style", ""))}


def cone_faces(root: ElementTree.Element) -> int:
    """Paths filled in CONTACT_COLOR (0.85, 0.15, 0.75) = #d926bf: the faces of the friction cones (the contact
    dots are markers, not paths)."""
    return sum("fill: #d926bf" in element.get("style", "") for element in root.iter(f"{SVG}path"))


def svg_paths(root: ElementTree.Element) -> list[str]:
    """The path data of an SVG's paths, in order."""
    return [element.get("d", "") for element in root.iter(f"{SVG}path")]


def bar_heights(svg: str, fill: str) -> list[float]:
    """Heights [pt] of the clipped (plotted, not legend) rectangles of one fill colour, left to right."""
    bars = []
    for element in ElementTree.fromstring(svg).iter(f"{SVG}path"):
        if element.get("clip-path") and f"fill: {fill}" in element.get("style", ""):
            xy = np.array([float(v) for v in re.findall(r"-?\d+\.?\d*", element.get("d", ""))]).reshape(-1, 2)
            bars.append((xy[:, 0].min(), xy[:, 1].max() - xy[:, 1].min()))
    return [height for _, height in sorted(bars)]


def red_pixels(pixels: np.ndarray) -> int:
    """Loud red pixels left of the colour bar (whose red tick marks Q)."""
    left = pixels[:, : int(0.8 * pixels.shape[1])].astype(int)
    return int(np.count_nonzero((left[..., 0] > 190) & (left[..., 1] < 60) & (left[..., 2] < 60)))


def test_render_grasp_writes_a_png_with_the_weakest_facet_in_red(tmp_path: Path, cup_grasp) -> None:
    hand, obj, result = cup_grasp
    out = render_grasp(hand, obj, result, tmp_path / "cup.png", friction=0.5)
    assert out == tmp_path / "cup.png"
    pixels = read_png(out)
    assert pixels.shape == (GRASP_SIZE[1], GRASP_SIZE[0], 3)
    assert red_pixels(pixels) > 100
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200  # a heat map, not a blank canvas
    assert out.stat().st_size < 300_000


def test_render_grasp_without_friction_and_as_svg(tmp_path: Path, cup_grasp) -> None:
    """An 8 x 6 in SVG (576 x 432 pt) that names the grasp's Q and weakest facet, paints a facet in WEAK_COLOR
    (0.9, 0, 0) = #e60000 (its outline and push arrow), draws no friction cone without a friction, and whose drawing
    follows the camera ``view``."""
    hand, obj, result = cup_grasp
    out = render_grasp(hand, obj, result, tmp_path / "cup.svg", title="cup", view=(30.0, 45.0))
    root = ElementTree.parse(out).getroot()
    assert root.tag == f"{SVG}svg" and (root.get("width"), root.get("height")) == ("576pt", "432pt")
    texts = [" ".join(text.split()) for text in re.findall(r"<!-- (.*?) -->", out.read_text(encoding="utf-8"))]
    assert "cup" in texts and f"Q {result.q:.4g} N" in texts  # the caption's format (drawing.py)
    assert f"weakest facet {result.quality.weakest_facet}" in texts
    assert "#e60000" in svg_colours(root) and cone_faces(root) == 0
    with_cones = render_grasp(hand, obj, result, tmp_path / "cones.svg", view=(30.0, 45.0), friction=0.5)
    assert cone_faces(ElementTree.parse(with_cones).getroot()) > 6 * 8  # at least one face per cone edge
    default_view = render_grasp(hand, obj, result, tmp_path / "default.svg", title="cup")
    assert svg_paths(ElementTree.parse(default_view).getroot()) != svg_paths(root)


def test_hand_polygons_are_in_the_object_frame(cup_grasp) -> None:
    """Every contact lies within a few millimetres of a vertex of the drawn hand geometry."""
    hand, _, result = cup_grasp
    polygons = hand_polygons(hand, result.grasp.q, result.grasp.base_pose)
    vertices = np.vstack(polygons)
    assert len(polygons) > 50 and np.all(np.isfinite(vertices))
    for c in result.contacts:
        assert np.min(np.linalg.norm(vertices - c.position, axis=1)) < 0.015
    with pytest.raises(InvalidInput, match=r"q must have shape \(8,\), got \(3,\)"):
        hand_polygons(hand, np.zeros(3), result.grasp.base_pose)


def test_render_quality_of_a_pinch_marks_the_weakest_facet(tmp_path: Path, box: ObjectModel) -> None:
    contacts = [
        contact([0.03, 0.015, 0.01], [-1, 0, 0], 0.5, 1.5),
        contact([0.03, -0.015, 0.01], [-1, 0, 0], 0.5, 1.5),
        contact([-0.03, 0.0, 0.0], [1, 0, 0], 0.5, 2.5),
    ]
    quality = grasp_quality(box, contacts)
    assert quality.force_closure
    pixels = read_png(render_quality(box, quality, contacts, tmp_path / "pinch.png", name="pinch"))
    assert red_pixels(pixels) > 100


def test_not_force_closure_still_renders_without_a_weakest_facet(tmp_path: Path, box: ObjectModel) -> None:
    """One contact: every facet's s_f is 0, so no facet is weaker than another and nothing is red."""
    contacts = [contact([0.03, 0.0, 0.0], [-1, 0, 0], 0.5, 2.0)]
    quality = grasp_quality(box, contacts, metrics=False)
    assert not quality.force_closure and quality.q == 0.0
    pixels = read_png(render_quality(box, quality, contacts, tmp_path / "one.png"))
    assert pixels.shape == (GRASP_SIZE[1], GRASP_SIZE[0], 3)
    assert red_pixels(pixels) == 0


def test_all_nan_facet_forces_render_grey(tmp_path: Path, box: ObjectModel) -> None:
    contacts = [contact([0.03, 0.0, 0.0], [-1, 0, 0], 0.5, 2.0)]
    quality = dataclasses.replace(
        grasp_quality(box, contacts, metrics=False),
        facet_forces=np.full(box.facet_count, np.nan),
        weakest_facet=None,
        weakest_facets=(),
        weakest_point=None,
        direction=None,
    )
    pixels = read_png(render_quality(box, quality, contacts, tmp_path / "nan.png"))
    assert red_pixels(pixels) == 0


def test_bad_inputs_raise_invalid_input(tmp_path: Path, cup_grasp, box: ObjectModel) -> None:
    hand, obj, result = cup_grasp
    with pytest.raises(InvalidInput, match="use render_quality"):
        render_grasp(hand, obj, result.quality, tmp_path / "x.png")
    with pytest.raises(InvalidInput, match=r"one value per facet, shape \(1200,\), got \(1740,\)"):
        render_quality(box, result.quality, [], tmp_path / "x.png")
    with pytest.raises(InvalidInput, match="suffix must name a picture format"):
        render_grasp(hand, obj, result, tmp_path / "x.txt")


def test_an_unwritable_path_raises_invalid_input(tmp_path: Path, cup_grasp) -> None:
    hand, obj, result = cup_grasp
    target = tmp_path / "missing" / "cup.png"
    with pytest.raises(InvalidInput, match="cannot write the picture to .*missing/cup.png"):
        render_grasp(hand, obj, result, target)
    with pytest.raises(InvalidInput, match="cannot write the picture to"):
        plot_q_comparison([{"label": "a", "q": 1.0, "paper_q": 1.0}], target)


def test_q_comparison_linear_with_a_missing_paper_value(tmp_path: Path) -> None:
    rows = [{"label": "box pinch", "q": 0.36, "paper_q": 1.8}, {"label": "cup spherical", "q": 2.2, "paper_q": None}]
    assert not needs_log_scale([0.36, 1.8, 2.2, None])
    pixels = read_png(plot_q_comparison(rows, tmp_path / "bars.png"))
    assert pixels.shape[0] > 300 and pixels.shape[1] > 500


def test_q_comparison_log_scale_over_three_decades(tmp_path: Path) -> None:
    """The paper's marginal pinch (Q = 0.0016 N) next to 1.8 N: a ratio of 1125, more than two decades."""
    rows = [
        {"label": "pinch", "q": 0.4, "paper_q": 1.8},
        {"label": "marginal pinch", "q": 0.002, "paper_q": 0.0016},
        {"label": "not closed", "q": 0.0, "paper_q": None},
    ]
    assert needs_log_scale([0.4, 1.8, 0.002, 0.0016, 0.0, None])
    read_png(plot_q_comparison(rows, tmp_path / "bars.png", title="log"))
    # The same chart as SVG: on a log axis from floor = 0.0016 / 3 N a bar's height is log(Q / floor), so the
    # heights' ratios are log ratios (a linear axis would give 1.8 / 0.4 = 4.5 for the first pair, not 1.23).
    svg = plot_q_comparison(rows, tmp_path / "bars.svg", title="log").read_text(encoding="utf-8")
    ours, paper = bar_heights(svg, "#1f77b4"), bar_heights(svg, "#ff7f0e")  # tab:blue (egws), tab:orange
    floor = 0.0016 / 3.0
    assert len(ours) == 3 and len(paper) == 2 and ours[2] == pytest.approx(0.0, abs=1e-6)  # Q = 0 sits on the floor
    assert ours[0] / paper[0] == pytest.approx(math.log(0.4 / floor) / math.log(1.8 / floor), rel=1e-4)
    assert ours[1] / paper[0] == pytest.approx(math.log(0.002 / floor) / math.log(1.8 / floor), rel=1e-4)
    assert paper[1] / paper[0] == pytest.approx(math.log(3.0) / math.log(1.8 / floor), rel=1e-4)
    assert "10^{-3}" in svg and "(log scale)" in svg  # decade ticks and the axis label say so


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([], "at least one case"),
        ([{"q": 1.0}], "row 0 must be a mapping with keys label, q, paper_q"),
        ([{"label": "a", "q": -1.0}], r"row 0 \(a\): q must be finite and >= 0"),
        ([{"label": "a", "q": 1.0, "paper_q": "big"}], r"row 0 \(a\): paper_q must be a number"),
    ],
)
def test_q_comparison_rejects_bad_rows(tmp_path: Path, rows: list, message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        plot_q_comparison(rows, tmp_path / "bars.png")


def test_pictures_need_neither_pyplot_nor_a_display(tmp_path: Path) -> None:
    """With a bogus default backend and no display, drawing works and pyplot is never imported."""
    script = (
        "import sys; from egws.plotting import plot_q_comparison; "
        f"plot_q_comparison([{{'label': 'a', 'q': 1.0, 'paper_q': None}}], {str(tmp_path / 'b.png')!r}); "
        "assert 'matplotlib.pyplot' not in sys.modules"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "module://no_such_backend"
    subprocess.run([sys.executable, "-c", script], env=env, check=True, capture_output=True, timeout=60)
    read_png(tmp_path / "b.png")


def test_q_zero_has_no_weakest_facet_and_says_why(tmp_path: Path, box: ObjectModel) -> None:
    """Two opposed contacts on the box: Q = 0 (no torque about their line), 800 facets tie at s_f = 0 and 400 have
    s_f > 0. The picture has no red facet (not 'facet 400, tied with 799 more' painted red) and says why."""
    from egws.plotting.drawing import GraspPicture, open_grasp_line, summary

    contacts = [contact([0.03, 0.0, 0.0], [-1, 0, 0], 0.5, 2.0), contact([-0.03, 0.0, 0.0], [1, 0, 0], 0.5, 2.0)]
    quality = grasp_quality(box, contacts, all_facets=True)  # a heat map asks for every facet
    assert quality.q == 0.0 and np.count_nonzero(quality.facet_forces > 0.0) == 400
    pixels = read_png(render_quality(box, quality, contacts, tmp_path / "open.png", name="two fingers"))
    assert red_pixels(pixels) == 0
    line = open_grasp_line(quality, quality.reason)
    assert line is not None and line.startswith("not force closure: ") and line.count("not force closure") == 1
    picture = GraspPicture(box, quality, (), (), cones=True, reason=quality.reason)
    assert "no weakest facet (Q = 0)" in summary(picture, ())
    assert open_grasp_line(dataclasses.replace(quality, q=1.0), None) is None
