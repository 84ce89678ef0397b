"""Screenshots of the viewer's page with headless Chromium, driven over the DevTools protocol on the loopback.

Chromium starts with a new empty profile and without network services of its own, loads the page, and the page is
captured once its WebGL canvas has drawn (polled: a capture counts when it holds at least ``min_colors`` distinct
colours), or at the timeout. The browser is always ended, by its process group.
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

from ..exceptions import EgwsError, InvalidInput

__all__ = ["BROWSER_FLAGS", "BrowserUnavailable", "check_screenshot", "distinct_colors", "find_chromium", "screenshot"]

#: Flags of every headless run: no sandbox (root in containers), software WebGL, no network of its own.
BROWSER_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)
#: JavaScript that closes the page's notification boxes (their close buttons).
_HIDE_NOTIFICATIONS = "document.querySelectorAll('.mantine-Notification-root button').forEach((b) => b.click())"
_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserUnavailable(EgwsError):
    """No headless Chromium could be started, or it gave no picture."""


def find_chromium() -> str | None:
    """The path of a Chromium (or Chrome) executable on ``PATH``, or None."""
    for name in _NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def distinct_colors(png: bytes) -> int:
    """Number of distinct RGB colours of a PNG image [-]."""
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return int(len(np.unique(image.astype(np.uint32) @ np.array([65536, 256, 1], dtype=np.uint32))))


def check_screenshot(path: str | Path) -> Path:
    """``path`` as a Path a screenshot can be written to, checked before the page is built; Chromium on PATH.

    Raises
    ------
    InvalidInput
        Not a ``.png`` name, an existing directory, or a folder that does not exist.
    BrowserUnavailable
        No Chromium on ``PATH``.
    """
    out = Path(path)
    if out.suffix.lower() != ".png":
        raise InvalidInput(f"--screenshot {out}: the file must end in .png")
    if out.is_dir():
        raise InvalidInput(f"--screenshot {out}: a directory, not a file name")
    if not out.parent.is_dir():
        raise InvalidInput(f"--screenshot {out}: the folder {out.parent} does not exist")
    if find_chromium() is None:
        raise BrowserUnavailable("no Chromium on PATH: apt-get install chromium")
    return out


def screenshot(
    url: str,
    path: str | Path,
    *,
    size: tuple[int, int] = (1280, 800),
    timeout: float = 60.0,
    settle: float = 1.0,
    min_colors: int = 200,
    close_notices: bool = False,
) -> Path:
    """Load ``url`` in headless Chromium and save a PNG of the page once it has rendered.

    Parameters
    ----------
    url
        The page (a loopback address).
    path
        The PNG to write.
    size
        Window width and height [px].
    timeout
        Longest wait for the page to render [s].
    settle
        Time between captures [s]: the page counts as drawn when two captures in a row are equal and colourful.
    min_colors
        Distinct colours a capture needs to count as drawn (a blank canvas and the bare panel have far fewer).
    close_notices
        Close the page's notices before the last capture (viser's "Software WebGL rendering detected"); with
        software WebGL this can take many seconds, the page's main thread being busy drawing.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    BrowserUnavailable
        No Chromium on ``PATH``, or it did not start or answer.
    """
    executable = find_chromium()
    if executable is None:
        raise BrowserUnavailable("no Chromium on PATH: apt-get install chromium")
    from websockets.sync.client import connect

    out = Path(path)
    with tempfile.TemporaryDirectory(prefix="egws-chromium-") as profile:
        command = [
            executable,
            *BROWSER_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            url,
        ]
        process = subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        try:
            socket_url = _page_socket(Path(profile), process, timeout)
            with connect(socket_url, max_size=None, open_timeout=timeout) as ws:
                png = _capture_when_drawn(ws, size, timeout, settle, min_colors, close_notices)
        finally:
            _end(process)
    out.write_bytes(png)
    return out


def _page_socket(profile: Path, process: subprocess.Popen[bytes], timeout: float) -> str:
    """The DevTools websocket address of the page Chromium opened."""
    deadline = time.monotonic() + timeout
    port_file = profile / "DevToolsActivePort"
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise BrowserUnavailable(f"chromium exited with status {process.returncode} before it served DevTools")
        if port_file.is_file() and port_file.read_text().strip():
            port = int(port_file.read_text().split()[0])
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as reply:
                    targets = json.loads(reply.read())
            except OSError:
                targets = []
            pages = [t for t in targets if t.get("type") == "page" and "webSocketDebuggerUrl" in t]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
        time.sleep(0.2)
    raise BrowserUnavailable(f"chromium did not open its DevTools page within {timeout:g} s")


def _capture_when_drawn(
    ws: object, size: tuple[int, int], timeout: float, settle: float, min_colors: int, close_notices: bool
) -> bytes:
    """Capture the page every ``settle`` seconds until two captures in a row are the same and show a scene.

    A capture shows a scene when it has at least ``min_colors`` distinct colours; two equal ones mean that the
    meshes have arrived and the page stopped changing. The viewport is set to ``size`` [px] first (the headless
    window's height is not the page's). With ``close_notices`` the page's notices are closed once the page has
    settled, and it is captured again after it settles anew.
    """
    counter = iter(range(1, 1 << 30))

    def call(method: str, **params: object) -> dict[str, object]:
        ident = next(counter)
        ws.send(json.dumps({"id": ident, "method": method, "params": params}))  # type: ignore[attr-defined]
        while True:
            message = json.loads(ws.recv(timeout=timeout))  # type: ignore[attr-defined]
            if message.get("id") == ident:
                if "error" in message:
                    raise BrowserUnavailable(f"chromium: {method} failed: {message['error']}")
                return dict(message.get("result", {}))

    def capture() -> bytes:
        return base64.b64decode(str(call("Page.captureScreenshot")["data"]))

    call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1], deviceScaleFactor=1, mobile=False)
    deadline = time.monotonic() + timeout
    previous, png = b"", capture()
    notices_open = close_notices
    while time.monotonic() < deadline:
        if png == previous and distinct_colors(png) >= min_colors:
            if not notices_open:
                return png
            call("Runtime.evaluate", expression=_HIDE_NOTIFICATIONS)
            notices_open = False
        time.sleep(settle)
        previous, png = png, capture()
    return png


def _end(process: subprocess.Popen[bytes]) -> None:
    """End Chromium and its helper processes (its own process group): the profile is thrown away, nothing to save."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:  # already gone
        pass
    process.wait(timeout=30)
