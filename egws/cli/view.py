"""``egws view``: close a hand on an object and look at the grasp in 3D in the browser (viser)."""

from __future__ import annotations

import argparse
import copy
from typing import TextIO

from .common import CliError
from .evaluate import add_closing_options, run_grasp

HELP = "close a hand on an object and show the grasp in 3D in the browser (needs viser)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The closing options of ``egws evaluate`` and where to serve the page."""
    add_closing_options(parser)
    group = parser.add_argument_group("viewer options")
    group.add_argument("--port", type=int, default=8080, help="port to serve on (default 8080; 0: any free port)")
    group.add_argument(
        "--host", default="127.0.0.1", help="interface to serve on (default 127.0.0.1: this machine only)"
    )
    group.add_argument(
        "--screenshot",
        default=None,
        metavar="PNG",
        help="save a headless-Chromium picture of the page to this file and stop, instead of serving until Ctrl-C",
    )


def run(args: argparse.Namespace, out: TextIO) -> int:
    """Evaluate each grasp of ``--grasp`` (comma-separated names are candidates), serve them, print the URL."""
    from ..viewer import show
    from ..viewer.browser import check_screenshot
    from ..viewer.server import check_port

    check_port(args.port)  # a bad port or a missing viser: one line before the closing work
    if args.screenshot is not None:
        check_screenshot(args.screenshot)  # a folder that does not exist, before 30 s of work
    names = [name for name in args.grasp.split(",") if name]
    if not names:
        raise CliError(f"--grasp must name at least one preshape, got {args.grasp!r}")
    runs = []
    for name in names:
        one = copy.copy(args)
        one.grasp = name
        runs.append(run_grasp(one, picture=True))
    evaluations = [r.evaluation for r in runs]
    # every candidate has the same hand, object and settings: the first analyzer draws them all
    server = show(evaluations, runs[0].analyzer, port=args.port, host=args.host, block=False)
    out.write(f"egws view: {server.url} ({len(evaluations)} candidate{'s' if len(evaluations) > 1 else ''})\n")
    out.flush()
    if args.screenshot is None:
        out.write("serving until Ctrl-C\n")
        out.flush()
        server.serve_forever()
        return 0
    from ..viewer.browser import screenshot

    try:
        path = screenshot(server.url, args.screenshot, close_notices=True)
    finally:
        server.stop()
    out.write(f"wrote {path}\n")
    return 0
