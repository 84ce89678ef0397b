"""``egws dataset``: many objects x many sampled candidates into one resumable Parquet dataset."""

from __future__ import annotations

import argparse
import json
from typing import TextIO

from .common import CliError
from .options import add_contact_model_options, add_hand_options, add_object_options, add_wrench_options, object_path
from .plan import add_planning_options, analyzer_settings, progress_bar

HELP = "evaluate sampled grasps on many objects into one resumable Parquet dataset"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Objects, output, hand, contacts, Q's options and sampling."""
    parser.add_argument(
        "objects", nargs="+", metavar="OBJECT", help="box, cylinder, cup, arbitrary, mesh or URDF/SDF/MJCF files"
    )
    parser.add_argument("--out", required=True, metavar="PATH", help="dataset directory (e.g. grasps.parquet)")
    parser.add_argument(
        "--samples-per-object", type=int, default=100, metavar="N", help="candidates per preshape and object"
    )
    parser.add_argument("--chunk-size", type=int, default=256, metavar="C", help="candidates per Parquet file")
    parser.add_argument(
        "--redo-corrupt",
        action="store_true",
        help="delete a Parquet file of the dataset that cannot be read (truncated, garbage) and evaluate its "
        "chunk again (default: stop and name the file)",
    )
    add_object_options(parser, positional=True)
    add_hand_options(parser)
    add_contact_model_options(parser)
    add_wrench_options(parser, method=None)
    add_planning_options(parser)
    parser.set_defaults(object=None)


def run(args: argparse.Namespace, out: TextIO) -> int:
    """Write (or resume) the dataset; print what was written and skipped."""
    from ..planning import DatasetSettings, write_dataset
    from ..planning.candidates import DEFAULT_STANDOFF

    if args.samples_per_object < 1:
        raise CliError(f"--samples-per-object must be >= 1, got {args.samples_per_object}")
    if args.chunk_size < 1:
        raise CliError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    for name in args.objects:
        object_path(name)
    args.object = args.objects[0]
    settings = analyzer_settings(args)
    dataset = DatasetSettings.from_settings(
        settings["settings"],
        preshapes=settings["preshapes"],
        samples_per_object=args.samples_per_object,
        seed=args.seed,
        standoff=settings["standoff"] or (DEFAULT_STANDOFF, DEFAULT_STANDOFF),
        max_offset=args.max_offset,
        chunk_size=args.chunk_size,
    )
    total = len(dict.fromkeys(args.objects)) * dataset.per_object
    with progress_bar(total) as tick:
        summary = write_dataset(
            args.objects,
            args.out,
            dataset,
            engine=args.engine,
            workers=args.workers,
            address=args.address,
            timeout=args.timeout,
            progress=tick,
            redo_corrupt=args.redo_corrupt,
        )
    if args.json:
        json.dump(summary.to_dict(), out)
        out.write("\n")
    else:
        out.write(
            f"wrote {summary.written} rows to {summary.path} ({summary.skipped} already there, skipped) "
            f"in {summary.seconds:.1f} s\n"
        )
    return 0
