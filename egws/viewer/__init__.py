"""Look at evaluated grasps in 3D in the browser (viser, an optional extra imported only when a viewer starts).

:func:`show` serves a local page: the object coloured by each facet's resistible push :math:`s_f` [N] with a
colour bar, the hand's links at the grasp's configuration, the contacts' friction cones, the weakest facet and
its push, the numbers (Q, force model, allowable mass), and a selector over the candidates.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer, GraspQuality
    from .server import ViewerServer

__all__ = ["show"]


def show(
    evaluations: GraspQuality | Sequence[GraspQuality],
    analyzer: GraspAnalyzer,
    *,
    labels: Sequence[str] | None = None,
    port: int = 8080,
    host: str = "127.0.0.1",
    block: bool = True,
) -> ViewerServer:
    """Serve a page showing evaluated grasps in 3D, and return the server.

    Parameters
    ----------
    evaluations
        One evaluated grasp or several (for example a plan's best grasps), all from ``analyzer``'s hand and
        object; the page's selector steps through them in this order.
    analyzer
        The :class:`~egws.analyzer.GraspAnalyzer` that evaluated them (hand, object, friction, force model,
        gravity).
    labels
        A name per evaluation for the selector; default its preshape and Q.
    port
        Port to listen on; 0 picks a free one (viser moves on to the next free port if this one is taken).
    host
        Interface to listen on; the default serves the loopback interface only.
    block
        Serve until Ctrl-C, then stop (the returned server is stopped); with ``False`` return at once and
        call :meth:`~egws.viewer.server.ViewerServer.stop` later.

    Returns
    -------
    ViewerServer
        The server: its :attr:`~egws.viewer.server.ViewerServer.url`, ``select(k)`` and ``stop()``.

    Raises
    ------
    ViewerUnavailable
        viser is not installed (one line: how to install it).
    InvalidInput
        No evaluation, one that is not a :class:`~egws.analyzer.GraspQuality`, or labels of another length.
    """
    from ..analyzer import GraspQuality
    from ..exceptions import InvalidInput
    from .scene import build_view
    from .server import ViewerServer, import_viser

    import_viser()  # fail in one line before any work
    items = [evaluations] if isinstance(evaluations, GraspQuality) else list(evaluations)
    if labels is not None and len(labels) != len(items):
        raise InvalidInput(f"labels must have one name per evaluation ({len(items)}), got {len(labels)}")
    from .geometry import visual_geometry

    geometry = visual_geometry(analyzer.hand)
    views = [build_view(e, analyzer, None if labels is None else labels[k], geometry) for k, e in enumerate(items)]
    server = ViewerServer(views, host=host, port=port, title=f"egws: {analyzer.hand.name}")
    if block:
        server.serve_forever()
    return server
