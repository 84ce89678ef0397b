"""The viewer's web server: viser (an optional extra) serving the views of evaluated grasps on a local port."""

from __future__ import annotations

import contextlib
import html
import importlib
import io
import logging
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np
import trimesh

from ..exceptions import EgwsError, InvalidInput
from .scene import CMAP, CONTACT_RGB, WEAK_RGB, ColorScale, GraspView

__all__ = ["ViewerServer", "ViewerUnavailable", "check_port", "import_viser"]

#: RGB [0, 255] and opacity of the hand's links; RGB and opacity of the friction cones.
HAND_RGB = (150, 155, 165)
HAND_OPACITY = 0.35
CONE_OPACITY = 0.35
#: Stops of the colour bar's CSS gradient [-].
BAR_STOPS = 11


class _NoHandshakeNoise(logging.Filter):
    """Drop websockets' "opening handshake failed" tracebacks: browsers open spare sockets and close them unused."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.getMessage() != "opening handshake failed"


_HANDSHAKE_FILTER = _NoHandshakeNoise()


class ViewerUnavailable(EgwsError):
    """The viewer's optional dependency (viser) is not installed."""


def import_viser() -> ModuleType:
    """Import viser, or raise :class:`ViewerUnavailable` with the one line that says how to get it."""
    try:
        return importlib.import_module("viser")
    except ImportError as exn:
        raise ViewerUnavailable("the 3D viewer needs viser: pip install viser") from exn


def check_port(port: int) -> int:
    """``port`` if it is one a server can listen on, [0, 65535] (0: any free port), with viser importable.

    Raises
    ------
    InvalidInput
        A port outside [0, 65535].
    ViewerUnavailable
        viser is not installed.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InvalidInput(f"--port must be in [0, 65535], got {port!r}")
    import_viser()
    return port


def _rgb255(rgb: Sequence[float]) -> tuple[int, int, int]:
    """An RGB in [0, 1] as integers in [0, 255]."""
    r, g, b = (int(round(255 * float(c))) for c in rgb[:3])
    return r, g, b


class ViewerServer:
    """A local web page showing evaluated grasps in 3D, one candidate at a time.

    Parameters
    ----------
    views
        The candidates (:func:`egws.viewer.scene.build_view`), at least one; the selector steps through them.
    host
        Interface to listen on (default the loopback interface only).
    port
        Port; 0 lets the system choose a free one. viser takes the next free port when this one is taken: read
        :attr:`port` or :attr:`url`.
    title
        Label at the top of the panel.

    Raises
    ------
    ViewerUnavailable
        viser is not installed.
    InvalidInput
        No view.
    """

    def __init__(
        self, views: Sequence[GraspView], *, host: str = "127.0.0.1", port: int = 8080, title: str = "egws"
    ) -> None:
        self._views = tuple(views)
        if not self._views:
            raise InvalidInput("the viewer needs at least one evaluated grasp, got none")
        viser = import_viser()
        logging.getLogger("websockets.server").addFilter(_HANDSHAKE_FILTER)
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner; egws prints the URL itself
            self._server = viser.ViserServer(host=host, port=int(port), label=title, verbose=False)
        self._host = host
        self._nodes: list[Any] = []
        self._index = -1
        server = self._server
        server.scene.set_up_direction("+z")
        labels = [f"{k + 1}. {v.label}" for k, v in enumerate(self._views)]
        self._selector = server.gui.add_dropdown("candidate", labels, initial_value=labels[0])
        self._step = server.gui.add_button_group("step", ("previous", "next"), visible=len(labels) > 1)
        self._show_hand = server.gui.add_checkbox("show hand", initial_value=True)
        self._numbers = server.gui.add_markdown("")
        self._bar = server.gui.add_html("")
        self._labels = labels

        @self._selector.on_update
        def _(_: Any) -> None:
            self.select(self._labels.index(self._selector.value))

        @self._step.on_click
        def _(event: Any) -> None:
            self.step(1 if event.target.value == "next" else -1)

        @self._show_hand.on_update
        def _(_: Any) -> None:
            for node in self._nodes:
                if node.name.startswith("/hand/"):
                    node.visible = self._show_hand.value

        self.select(0)

    # ------------------------------------------------------------------------------------ public

    @property
    def url(self) -> str:
        """The page's address, ``http://HOST:PORT/``."""
        return f"http://{self._host}:{self.port}/"

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.get_port())

    @property
    def views(self) -> tuple[GraspView, ...]:
        """The candidates."""
        return self._views

    @property
    def index(self) -> int:
        """The candidate shown (0-based)."""
        return self._index

    def select(self, index: int) -> None:
        """Show candidate ``index`` (0-based): replace the scene's nodes and the panel's numbers."""
        if not 0 <= index < len(self._views):
            raise InvalidInput(f"candidate index must be in [0, {len(self._views) - 1}], got {index}")
        view = self._views[index]
        with self._server.atomic():
            for node in self._nodes:
                node.remove()
            self._nodes = self._draw(view)
            self._numbers.content = _numbers_markdown(view)
            self._bar.content = _color_bar_html(view.scale)
        self._index = index
        self._server.initial_camera.position = tuple(view.camera)
        self._server.initial_camera.look_at = tuple(view.center)
        for client in self._server.get_clients().values():
            client.camera.position = tuple(view.camera)
            client.camera.look_at = tuple(view.center)
        if self._selector.value != self._labels[index]:
            self._selector.value = self._labels[index]

    def step(self, by: int) -> None:
        """Show the candidate ``by`` places after the current one (negative: before), wrapping around."""
        self.select((self._index + int(by)) % len(self._views))

    def serve_forever(self) -> None:
        """Block until Ctrl-C, then stop the server."""
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()

    def stop(self) -> None:
        """Stop the server and release its port."""
        with contextlib.redirect_stdout(io.StringIO()):  # viser's "Server stopped" line
            self._server.stop()

    # ------------------------------------------------------------------------------------ drawing

    def _draw(self, view: GraspView) -> list[Any]:
        """Add one view's nodes to the scene; return their handles."""
        scene = self._server.scene
        size = max(view.size, 1e-3)
        colors = np.column_stack([np.round(255 * view.colors), np.full(len(view.colors), 255)]).astype(np.uint8)
        mesh = trimesh.Trimesh(view.vertices, view.faces, vertex_colors=colors, process=False)
        nodes = [scene.add_mesh_trimesh("/object", mesh)]
        for part in view.hand:
            nodes.append(
                scene.add_mesh_simple(
                    f"/hand/{part.name}",
                    part.vertices,
                    part.faces,
                    color=HAND_RGB,
                    opacity=HAND_OPACITY,
                    visible=self._show_hand.value,
                    side="double",
                )
            )
        contact = _rgb255(CONTACT_RGB)
        for k, cone in enumerate(view.cones):
            nodes.append(
                scene.add_mesh_simple(
                    f"/contacts/{k}/cone", cone.vertices, cone.faces, color=contact, opacity=CONE_OPACITY, side="double"
                )
            )
            nodes.append(
                scene.add_arrows(
                    f"/contacts/{k}/force",
                    np.array([[cone.tail, cone.position]]),
                    contact,
                    shaft_radius=0.012 * size,
                    head_radius=0.03 * size,
                    head_length=0.08 * size,
                )
            )
            nodes.append(scene.add_label(f"/contacts/{k}/label", cone.label, position=tuple(cone.tail)))
        if view.weakest is not None:
            weak = _rgb255(WEAK_RGB)
            w = view.weakest
            nodes.append(scene.add_line_segments("/weakest/outline", w.outline, weak, thickness=0.01 * size))
            nodes.append(
                scene.add_arrows(
                    "/weakest/push",
                    np.array([[w.tail, w.tip]]),
                    weak,
                    shaft_radius=0.018 * size,
                    head_radius=0.045 * size,
                    head_length=0.1 * size,
                )
            )
            nodes.append(scene.add_label("/weakest/label", f"weakest push {w.force:.3g} N", position=tuple(w.tail)))
        return nodes


def _numbers_markdown(view: GraspView) -> str:
    """The panel's numbers as a Markdown table."""
    rows = "\n".join(f"| {name} | {value} |" for name, value in view.numbers)
    return f"**{view.label}**\n\n| | |\n|---|---|\n{rows}\n\nhand drawn from its {view.hand_geometry} geometry"


def _color_bar_html(scale: ColorScale | None) -> str:
    """A horizontal colour bar of :math:`s_f` [N] with five ticks (HTML with a CSS gradient)."""
    from matplotlib import colormaps

    if scale is None:
        return "<p>no facet has a resistible push (no force closure)</p>"
    t = np.linspace(0.0, 1.0, BAR_STOPS)
    rgb = colormaps[CMAP](t)[:, :3]
    stops = ", ".join(
        f"rgb({r},{g},{b}) {100 * x:.0f}%" for x, (r, g, b) in zip(t, (_rgb255(c) for c in rgb), strict=True)
    )
    ticks = "".join(f"<span>{v:.3g}</span>" for v in scale.ticks(5))
    kind = "log scale" if scale.log else "linear"
    return (
        f"<div style='font-size:0.8em'>resistible push s<sub>f</sub> [N] ({html.escape(kind)}; grey: none)</div>"
        f"<div style='height:14px;border-radius:3px;background:linear-gradient(to right, {stops})'></div>"
        f"<div style='display:flex;justify-content:space-between;font-size:0.75em'>{ticks}</div>"
    )
