"""What ``egws plan`` does with its ranked rows: ``--verify`` (MuJoCo), ``--view`` (3-D viewer) and ``--out`` files.

Every row is closed again at the pose the table holds: the sampled palm pose, or the refined one of a row that
``--refine`` improved, so the simulation, the viewer and the pictures show the grasp that was ranked.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from .common import CliError

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..planning import AnalyzerSpec, GraspTable


def closed_rows(analyzer: GraspAnalyzer, top: GraspTable) -> Iterator[tuple[int, Any]]:
    """(rank, GraspQuality) of the ranked rows that closed, evaluated again at the table's (refined) palm poses."""
    for row, status in enumerate(top["status"]):
        if status not in ("failed", "error"):
            yield row + 1, analyzer.grasp(str(top["preshape"][row]), top.palm_pose(row))


def view_top(spec: AnalyzerSpec, top: GraspTable, args: Any, log: TextIO) -> None:
    """Serve the top rows that closed in the 3-D viewer (every facet's force for the colours) until Ctrl-C."""
    from ..planning.evaluate import analyzer_for
    from ..viewer import show

    analyzer = analyzer_for(spec)
    ranked = list(closed_rows(analyzer, top))
    if not ranked:
        raise CliError("--view: none of the top candidates closed on the object; nothing to show")
    evaluations = [analyzer.evaluate(result.grasp, all_facets=True) for _, result in ranked]
    labels = [f"#{rank} {e.grasp.preshape}: Q = {e.q:.4g} N" for (rank, _), e in zip(ranked, evaluations, strict=True)]
    server = show(evaluations, analyzer, labels=labels, port=args.port, host=args.host, block=False)
    log.write(f"egws plan --view: {server.url} ({len(evaluations)} candidates), serving until Ctrl-C\n")
    log.flush()
    server.serve_forever()


def verify_top(spec: AnalyzerSpec, top: GraspTable, count: int) -> list[dict[str, Any]]:
    """MuJoCo's breaking force of the weakest push for the ``count`` best force-closure rows (:func:`simulate`)."""
    from ..planning.evaluate import analyzer_for
    from ..simulate import simulate

    analyzer = analyzer_for(spec)
    out: list[dict[str, Any]] = []
    for rank, result in closed_rows(analyzer, top):
        if len(out) == count:
            break
        if not result.force_closure:
            continue
        report = simulate(analyzer, result.grasp, loads="weakest").to_dict()
        load = report["loads"][0]
        out.append(
            {
                "rank": rank,
                "id": str(top.candidate_id[rank - 1]),
                "q": result.q,
                "status": report["status"],
                "reason": report["reason"],
                "load": load["label"],
                "predicted": load["predicted"],
                "simulated": None if load["simulated"] is None else load["simulated"]["force"],
            }
        )
    return out


def prepare_out(directory: Path) -> Path:
    """Check ``--out`` before any candidate runs: pyarrow importable, the directory made (not an existing file).

    Raises
    ------
    CliError
        ``directory`` is an existing file, or cannot be created.
    PyarrowMissing
        pyarrow is not installed (needed for the Parquet table).
    """
    from ..planning.table import import_pyarrow

    import_pyarrow()
    if directory.exists() and not directory.is_dir():
        raise CliError(f"--out {directory}: an existing file, not a directory; choose a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exn:
        raise CliError(f"--out {directory}: cannot create the directory ({exn.strerror or exn})") from exn
    return directory


def write_outputs(
    directory: Path, spec: AnalyzerSpec, table: GraspTable, top: GraspTable
) -> tuple[list[Path], list[str]]:
    """DIR/grasps.parquet with every row, and DIR/top-<rank>-<id>.png for the top rows that closed.

    The table is written first. A picture that cannot be drawn (its closing or every-facet evaluation fails, or the
    mesh is too large for it) is skipped: the second list says which and why, and the plan is kept.
    """
    import pyarrow.parquet as pq

    from ..exceptions import EgwsError
    from ..planning.evaluate import analyzer_for
    from ..plotting import render_grasp

    parquet = directory / "grasps.parquet"
    pq.write_table(table.to_arrow(), parquet)
    files, problems = [parquet], list[str]()
    analyzer = analyzer_for(spec)
    for row, status in enumerate(top["status"]):
        if status in ("failed", "error"):
            continue
        path = directory / f"top-{row + 1:02d}-{top.candidate_id[row]}.png"
        try:
            grasp = analyzer.close(str(top["preshape"][row]), top.palm_pose(row))
            result = analyzer.evaluate(grasp, all_facets=True)  # the heat map needs every facet's force
            title = f"#{row + 1} {result.grasp.preshape} on {Path(spec.object).stem}: Q = {result.q:.4g} N"
            files.append(
                render_grasp(analyzer.hand, analyzer.object, result, path, friction=analyzer.friction, title=title)
            )
        except EgwsError as exn:  # one picture lost, never the plan
            problems.append(f"{path.name} not drawn: {type(exn).__name__}: {exn}")
    return files, problems
