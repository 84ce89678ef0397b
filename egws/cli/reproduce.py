"""``egws reproduce``: the paper's Tables 1 and 2 on our Barrett hand and objects, the paper's values beside."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TextIO

HELP = "the paper's Tables 1 and 2 with our values beside"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--json`` and ``--out DIR``."""
    parser.add_argument("--json", action="store_true", help='print {"rows": [...]}')
    parser.add_argument("--out", default=None, metavar="DIR", help="write a picture per case and a bar chart")


def run(args: argparse.Namespace, out: TextIO) -> int:
    """Run the seven cases (a progress bar on a terminal), then print the table or one JSON object."""
    from tqdm import tqdm

    from ..reproduce import CASES, UNPUBLISHED, reproduce_table, run_cases, write_pictures

    interactive = sys.stderr.isatty() and not args.json
    results = []
    with tqdm(total=len(CASES), disable=not interactive, file=sys.stderr, unit="grasp", leave=False) as bar:
        for result in run_cases(progress=lambda case: bar.set_description(case.label)):
            results.append(result)
            bar.update()
    if args.out is not None:
        write_pictures(results, Path(args.out), out if not args.json else None)
    if args.json:
        json.dump({"rows": [r.to_dict() for r in results], "note": UNPUBLISHED}, out)
        out.write("\n")
        return 0
    out.write(
        "Barrett BH8, +-1 N*m on every joint, friction 0.5; Q by the paper's model (eq. (4) per contact, hull, l1, "
        "8 cone edges); coupled Q: egws's default (shared finger torques, exact cones, patch contacts)\n"
    )
    out.write(reproduce_table(results) + "\n")
    out.write(UNPUBLISHED + "\n")
    return 0
