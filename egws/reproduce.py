r"""The paper's Tables 1 and 2 re-run on our Barrett hand, objects and closing, with the paper's values beside ours.

Every case closes the Barrett BH8 (:func:`egws.hand.barrett_hand`, every joint limited to :math:`\pm 1` N*m as
in the paper) on one of the paper's objects from a preshape and a palm pose, bounds each contact's normal force
by eq. (4), and evaluates Q. The poses are inputs, chosen once and fixed here: the paper does not publish its
geometry, friction or poses, so our numbers are not expected to match its numbers, only its findings (which
grasp is weaker, and that a pinch on marginal contact points has a Q orders of magnitude below a stable one).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .analyzer import GraspAnalyzer, GraspQuality
from .closing import Grasp
from .exceptions import InvalidInput
from .hand import Hand, barrett_hand
from .objects import object_path

#: Friction coefficient of every contact in the reproduction (the paper does not give one).
FRICTION = 0.5

#: Joint torque limit of every joint [N*m], the paper's value.
TORQUE_LIMIT = 1.0

#: The last line of ``egws reproduce``: why our values are not the paper's.
UNPUBLISHED = (
    "The paper does not publish its object geometry, hand poses or friction: ours are chosen here, "
    "so our values differ from the paper's; compare which grasp is weaker, not the numbers."
)


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's tables: grasp measure, facet count, calculation time [s] and weakest direction."""

    q: float
    meshes: int
    time_s: float
    direction: tuple[float, float, float, float, float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {"q": self.q, "facet_count": self.meshes, "time_s": self.time_s, "direction": list(self.direction)}


@dataclass(frozen=True)
class Case:
    """A grasp of the reproduction: which object, preshape and palm pose, and the paper's row it stands for.

    Attributes
    ----------
    table
        The paper's table (1 or 2).
    object
        Paper object name (:data:`egws.objects.PAPER_OBJECTS`).
    grasp
        Preshape name (``"pinch"``, ``"spherical"``).
    contacts
        ``"stable"`` or ``"marginal"``.
    approach
        Approach direction of the palm in the object frame.
    roll
        Roll of the palm about the approach direction [rad].
    offset
        Shift of the palm from the approach pose [m], shape (3,), in the object frame.
    paper
        The paper's values for the row.
    note
        How the pose was chosen.
    """

    table: int
    object: str
    grasp: str
    contacts: str
    approach: tuple[float, float, float]
    roll: float
    offset: tuple[float, float, float]
    paper: PaperRow
    note: str = ""

    @property
    def label(self) -> str:
        """Short name, e.g. ``"T2 box pinch (marginal)"``."""
        return f"T{self.table} {self.object} {self.grasp} ({self.contacts})"


_DOWN = (0.0, 0.0, -1.0)
_NO_OFFSET = (0.0, 0.0, 0.0)
_BOX_PINCH = PaperRow(1.821307, 1200, 0.215650, (0.999158, 0.0, 0.0, 0.0, 0.036716, -0.018295))

#: The cases of Tables 1 and 2, in the paper's order.
CASES: tuple[Case, ...] = (
    Case(
        1,
        "box",
        "pinch",
        "stable",
        _DOWN,
        np.pi / 2,
        _NO_OFFSET,
        PaperRow(1.782, 1200, 0.198, (0.999, 0.0, 0.0, 0.0, 0.0367, -0.018)),
        "palm above the centre, F1 and F2 on the +-y faces, F3 on the -x face",
    ),
    Case(
        1,
        "cylinder",
        "spherical",
        "stable",
        _DOWN,
        0.0,
        _NO_OFFSET,
        PaperRow(1.598, 1044, 2.122, (0.0, 0.0, 0.999, -0.033, 0.016, 0.0)),
        "palm above the top cap",
    ),
    Case(
        1,
        "cup",
        "spherical",
        "stable",
        _DOWN,
        0.0,
        _NO_OFFSET,
        PaperRow(0.745, 1740, 42.692, (0.0, 0.0, 0.998, 0.053, 0.011, 0.0)),
        "palm above the open top",
    ),
    Case(
        1,
        "arbitrary",
        "spherical",
        "stable",
        (1.0, 0.0, 0.0),
        np.pi / 2,
        _NO_OFFSET,
        PaperRow(0.167, 306, 1.818, (0.961, 0.260, 0.075, 0.011, -0.043, -0.002)),
        "palm beside the blob's -x end, moving +x",
    ),
    Case(
        2,
        "box",
        "spherical",
        "stable",
        _DOWN,
        0.0,
        _NO_OFFSET,
        PaperRow(2.181745, 1200, 0.204855, (-0.999179, 0.0, 0.0, 0.0, 0.036717, -0.017109)),
        "palm above the centre",
    ),
    Case(2, "box", "pinch", "stable", _DOWN, np.pi / 2, _NO_OFFSET, _BOX_PINCH, "the Table 1 pinch"),
    Case(
        2,
        "box",
        "pinch",
        "marginal",
        _DOWN,
        np.pi / 2,
        (-0.01695, 0.0, 0.0),
        PaperRow(0.001641, 1200, 0.225968, _BOX_PINCH.direction),
        "palm moved 16.95 mm toward -x: F3's contact nearly on the line through F1's and F2's, so the grasp is "
        "about to lose force closure (at 16.8 mm it has)",
    ),
)


@dataclass(frozen=True)
class CaseResult:
    """A reproduced case: the grasp, its quality under the paper's model, the time of each stage.

    ``coupled`` is the same grasp under the coupled (physical, default) model, shown beside the paper's.
    """

    case: Case
    grasp: Grasp
    evaluation: GraspQuality
    closing_time: float
    coupled: GraspQuality | None = None

    @property
    def time_s(self) -> float:
        """Closing (with the search of the approach pose), Jacobians, force bounds and Q [s]."""
        return self.evaluation.timings["total"]

    def to_dict(self) -> dict[str, Any]:
        """The row of ``egws reproduce --json``."""
        quality = self.evaluation.quality
        return {
            "table": self.case.table,
            "object": self.case.object,
            "grasp": self.case.grasp,
            "contacts": self.case.contacts,
            "q": quality.q,
            "force_closure": quality.force_closure,
            "reason": self.evaluation.reason,
            "weakest_facet": quality.weakest_facet,
            "facet_count": quality.facet_count,
            "time_s": self.time_s,
            "timings": {"closing": self.closing_time, **self.evaluation.timings},
            "direction": None if quality.direction is None else quality.direction.tolist(),
            "n_contacts": len(self.evaluation.contacts),
            "coupled_q": None if self.coupled is None else self.coupled.q,
            "paper": self.case.paper.to_dict(),
        }


def case_pose(analyzer: GraspAnalyzer, case: Case) -> np.ndarray:
    """Palm pose of a case: slid along its approach until the hand touches, then shifted by its offset."""
    return np.array(analyzer.scene.approach_pose(case.grasp, case.approach, case.roll, case.offset))


def run_cases(
    cases: tuple[Case, ...] = CASES, hand: Hand | None = None, progress: Callable[[Case], None] | None = None
) -> Iterator[CaseResult]:
    """Close and evaluate every case, one analyzer (and collision model) per object.

    Parameters
    ----------
    cases
        The cases (default the paper's seven).
    hand
        The hand; default the Barrett with :data:`TORQUE_LIMIT` on every joint.
    progress
        Called with each case before it runs.
    """
    hand = barrett_hand(torque_limits=TORQUE_LIMIT) if hand is None else hand
    analyzers: dict[str, tuple[GraspAnalyzer, GraspAnalyzer]] = {}
    for case in cases:
        if progress is not None:
            progress(case)
        if case.object not in analyzers:
            paper = GraspAnalyzer(hand, object_path(case.object), friction=FRICTION, force_model="paper")
            analyzers[case.object] = (paper, GraspAnalyzer(hand, paper.object, friction=FRICTION))
        paper, coupled = analyzers[case.object]
        coupled_evaluation = coupled.grasp(case.grasp, approach=case.approach, roll=case.roll, offset=case.offset)
        # the paper's own closing: links within the tolerance (the coupled model's engaged closing stops elsewhere)
        evaluation = paper.grasp(case.grasp, approach=case.approach, roll=case.roll, offset=case.offset)
        yield CaseResult(case, evaluation.grasp, evaluation, evaluation.timings["closing"], coupled_evaluation)


def reproduce_table(results: Sequence[CaseResult]) -> str:
    """The paper's Tables 1 and 2 with our values (first line of a row) and the paper's (second line).

    Q, the direction and the time are the paper's model; the last column is the same grasp's Q under the coupled
    model (egws's default: the contacts of a finger share its joint torques, exact cones).
    """
    header = (
        f"{'table':5s} {'object':9s} {'grasp':9s} {'contacts':8s} {'':5s} {'Q [N]':>10s} {'meshes':>6s} "
        f"{'time [s]':>9s}   {'X':>7s} {'Y':>7s} {'Z':>7s} {'Rx':>7s} {'Ry':>7s} {'Rz':>7s}  {'coupled Q':>9s}"
    )
    lines = [header, "-" * len(header)]
    for r in results:
        row = r.to_dict()
        direction = row["direction"] or [float("nan")] * 6
        head = f"{row['table']:<5d} {row['object']:9s} {row['grasp']:9s} {row['contacts']:8s}"
        lines.append(
            f"{head} {'ours':5s} {row['q']:10.4g} {row['facet_count']:6d} {row['time_s']:9.4f}   "
            + " ".join(f"{v:7.3f}" for v in direction)
            + ("" if row["coupled_q"] is None else f"  {row['coupled_q']:9.4g}")
        )
        paper = row["paper"]
        lines.append(
            f"{'':5s} {'':9s} {'':9s} {'':8s} {'paper':5s} {paper['q']:10.4g} {paper['facet_count']:6d} "
            f"{paper['time_s']:9.4f}   " + " ".join(f"{v:7.3f}" for v in paper["direction"])
        )
    return "\n".join(lines)


def write_pictures(results: Sequence[CaseResult], directory: Path, log: TextIO | None = None) -> list[Path]:
    """One picture per reproduced case (the paper's Figures 5 and 6) and a bar chart of Q, ours vs the paper's.

    Parameters
    ----------
    results
        The reproduced cases (:func:`run_cases`).
    directory
        Where the pictures go; created if missing.
    log
        Where to write one ``wrote PATH`` line per picture (none when None).

    Raises
    ------
    InvalidInput
        The directory cannot be created or a picture cannot be written.
    """
    from .plotting import plot_q_comparison, render_grasp

    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exn:
        raise InvalidInput(f"cannot create the output directory {directory}: {exn}") from exn
    hand = barrett_hand(torque_limits=TORQUE_LIMIT)
    written = []
    for r in results:
        c = r.case
        name = f"table{c.table}_{c.object}_{c.grasp}_{c.contacts}.png"
        written.append(
            render_grasp(hand, object_path(c.object), r.evaluation, directory / name, friction=FRICTION, title=c.label)
        )
    rows = [{"label": r.case.label, "q": r.evaluation.q, "paper_q": r.case.paper.q} for r in results]
    written.append(plot_q_comparison(rows, directory / "q_ours_vs_paper.png"))
    if log is not None:
        for path in written:
            log.write(f"wrote {path}\n")
    return written
