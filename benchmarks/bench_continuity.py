"""Continuity of Q in the palm pose: rounding a pose to 9 significant digits, and fine sweeps of offset and roll.

Part ``rounding``: on each shipped object, the force-closure grasps of a ``--candidates`` plan (Barrett, spherical,
:func:`egws.planning.sample_candidates`, the default coupled analyzer) are evaluated again at their palm pose
rounded to ``--digits`` significant digits (a change of at most 5e-10 of each entry at 9 digits). Prints, per
object, the force-closure count, the largest relative change of Q, how many grasps move by more than 1e-6 and by
more than 10 %, how many lose force closure, the largest absolute change [N] and how many exceed 1e-6 N, and the
``--worst`` grasps (candidate index, both Q: where to bisect) with what moved (:func:`what_moved`: the largest
relative change of an engagement weight, turn of a normal and move of a point, and the solver's own noise on the
same grasp). Target (issue 20): every relative change within 1e-6.

Part ``sweep``: from the first ``--sweeps`` force-closure candidates of each object (``--sweep-pick top``: those
of the highest Q, a planner's picks; the first ones are often marginal grasps whose Q reaches 0 within the sweep,
where a relative step is 100 %), the palm is translated along the two tangents of its approach (``--span`` [m]
each way, ``--points`` poses) and rolled about it (``--roll-span`` [deg] each way). The largest relative change
of Q between neighbours (relative to the larger of the two) is scaled to 0.25 mm and to 0.5 deg. Target (issue 20):
at most 5 %.

    python benchmarks/bench_continuity.py --part rounding --candidates 1000
    python benchmarks/bench_continuity.py --part sweep --sweeps 3

The closing of the physical model stops each finger where its first link's gap reaches half the tolerance (a
converged root-find) and weighs every link within the engagement band (docs/closing.md), the default;
``--engagement-band 0`` measures the hard rule (contacts within the 0.1 mm tolerance, of weight 1), and
``--engagement-law exponential`` the law whose logarithmic slope is bounded (its 2 mm band).

Part ``timing`` (not in ``all``): both laws on the same ``--candidates`` per object, in one run: the median time of
``GraspAnalyzer.grasp`` (closing and evaluation), the median number of evaluated contacts and the force-closure
count, and the ratio of the medians.
The default run (1000 candidates, 4 objects, sweeps) took about 4 minutes of CPU on 2026-12-23, and 16 minutes of
wall time for the rounding part on the shared 2-core machine at a load average of 5 to 9; the exponential law's
rounding part took 60, 111, 139 and 199 s per object on 2026-12-24 at a load of 2 to 4 (most of its candidates are
force closure, each evaluated twice): estimate before running more.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from egws import Contact, GraspAnalyzer
from egws.exceptions import EgwsError
from egws.hand import barrett_hand
from egws.objects import PAPER_OBJECTS, object_path
from egws.planning import sample_candidates


def rounded(pose: np.ndarray, digits: int) -> np.ndarray:
    """Each entry of ``pose`` rounded to ``digits`` significant digits (as ``f"{x:.{digits - 1}e}"`` prints it)."""
    return np.array([[float(f"{x:.{digits - 1}e}") for x in row] for row in np.asarray(pose)])


def quality(analyzer: GraspAnalyzer, preshape: str, pose: np.ndarray) -> tuple[float, bool]:
    """Q [N] and force closure of the grasp closed at ``pose`` (0 and False when the closing refuses it)."""
    try:
        result = analyzer.grasp(preshape, pose, metrics=False)
    except EgwsError:
        return 0.0, False
    return result.q, result.force_closure


def force_closure_poses(analyzer: GraspAnalyzer, count: int, seed: int) -> list[tuple[int, str, np.ndarray, float]]:
    """Candidate index, preshape, palm pose and Q of the force-closure grasps of ``count`` sampled candidates."""
    out = []
    for index, candidate in enumerate(sample_candidates(count, ("spherical",), seed=seed)):
        try:
            pose = np.asarray(candidate.palm_pose(analyzer.scene))
        except EgwsError:
            continue
        q, closure = quality(analyzer, candidate.preshape, pose)
        if closure:
            out.append((index, candidate.preshape, pose, q))
    return out


def relative_change(a: float, b: float) -> float:
    r""":math:`|b - a| / \max(|a|, |b|)`, 0 when both are 0 (a force-closure grasp can have Q = 0)."""
    top = max(abs(a), abs(b))
    return abs(b - a) / top if top > 0.0 else 0.0


def band_option(args: argparse.Namespace) -> dict[str, float | str]:
    """The analyzer's engagement law and band from ``--engagement-law`` and ``--engagement-band`` [m] (absent: the
    law's default band; 0: off)."""
    out: dict[str, float | str] = {"engagement_law": args.engagement_law}
    if args.engagement_band is not None:
        out["engagement_band"] = float(args.engagement_band)
    return out


def rounding_part(args: argparse.Namespace) -> None:
    """Q at each force-closure pose and at its rounding: the largest change per object."""
    hand = barrett_hand()
    for name in args.objects.split(","):
        analyzer = GraspAnalyzer(hand, object_path(name), **band_option(args))
        start = time.perf_counter()
        grasps = force_closure_poses(analyzer, args.candidates, args.seed)
        changes, lost, rows, moves = [], 0, [], []
        for index, preshape, pose, q in grasps:
            q_r, closure = quality(analyzer, preshape, rounded(pose, args.digits))
            lost += not closure
            changes.append(relative_change(q, q_r))
            moves.append(abs(q_r - q))
            rows.append((changes[-1], index, q, q_r))
        c = np.array(changes) if changes else np.zeros(1)
        print(
            f"{name}: {len(grasps)} force-closure grasps of {args.candidates}; rounded to {args.digits} digits: "
            f"largest |dQ|/Q {c.max():.2e}, {int(np.sum(c > 1e-6))} above 1e-6, {int(np.sum(c > 0.1))} above 10 %, "
            f"{lost} lose force closure; largest |dQ| {max(moves, default=0.0):.1e} N, "
            f"{int(np.sum(np.array(moves) > 1e-6))} above 1e-6 N ({time.perf_counter() - start:.0f} s)"
        )
        for change, index, q, q_r in sorted(rows, reverse=True)[: args.worst]:
            _, preshape, pose, _ = next(g for g in grasps if g[0] == index)
            print(f"  candidate {index}: Q {q!r} N, rounded {q_r!r} N, |dQ|/Q {change:.2e}, |dQ| {abs(q_r - q):.1e} N")
            print(f"    {what_moved(analyzer, preshape, pose, rounded(pose, args.digits))}")


def what_moved(analyzer: GraspAnalyzer, preshape: str, pose: np.ndarray, other: np.ndarray) -> str:
    r"""What differs between the grasps closed at ``pose`` and at ``other`` (4, 4), and the solver's own noise.

    Each evaluated contact is compared with the nearest of its link's at ``other`` (their links must agree; a patch's
    corners can come in another order): the largest relative change
    :math:`|\Delta w| / w` of an engagement weight (with that :math:`w`), the largest turn of a normal [rad] and
    move of a point [m]; then Q of the same grasp evaluated again with every contact point scaled by
    :math:`1 + 10^{-15}` (a change far below the rounding's), :math:`|\Delta Q| / Q`: the solver's accuracy.
    """
    a = analyzer.grasp(preshape, pose, metrics=False)
    b = analyzer.grasp(preshape, other, metrics=False)
    if [c.link for c in a.contacts] != [c.link for c in b.contacts]:
        return f"contacts differ: {len(a.contacts)} and {len(b.contacts)}"
    pairs = [(x, _nearest_of_link(x, b.contacts)) for x in a.contacts]  # corners may come in another order
    weights = [(abs(y.engagement - x.engagement) / x.engagement, x.engagement) for x, y in pairs]
    turn = max(float(np.linalg.norm(x.normal - y.normal)) for x, y in pairs)
    move = max(float(np.linalg.norm(x.position - y.position)) for x, y in pairs)
    g = a.grasp
    scaled = dataclasses.replace(
        g,
        contacts=tuple(dataclasses.replace(c, position=c.position * (1.0 + 1e-15)) for c in g.contacts),
        patches=tuple(dataclasses.replace(c, position=c.position * (1.0 + 1e-15)) for c in g.patches),
    )
    noise = relative_change(a.q, analyzer.evaluate(scaled, metrics=False).q)
    dw, w = max(weights)
    return (
        f"largest |dw|/w {dw:.1e} (w {w:.3g}), normal turn {turn:.1e} rad, point move {move:.1e} m; "
        f"solver: Q of the same grasp, points scaled by 1 + 1e-15: |dQ|/Q {noise:.1e}"
    )


def _nearest_of_link(contact: Contact, others: tuple[Contact, ...]) -> Contact:
    """The contact of ``others`` on the link of ``contact`` nearest to it."""
    same = [c for c in others if c.link == contact.link]
    return min(same, key=lambda c: float(np.linalg.norm(c.position - contact.position)))


def swept(pose: np.ndarray, axis: np.ndarray, amount: float, turn: bool) -> np.ndarray:
    """The palm pose translated by ``amount`` [m] along ``axis`` or turned by ``amount`` [rad] about its own z."""
    out = np.array(pose, dtype=float)
    if not turn:
        out[:3, 3] += amount * axis
        return out
    c, s = np.cos(amount), np.sin(amount)
    out[:3, :3] = out[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return out


def largest_step(values: np.ndarray) -> float:
    """The largest relative change between neighbours, relative to the larger of the two (0 for zeros)."""
    a, b = values[:-1], values[1:]
    top = np.maximum(np.abs(a), np.abs(b))
    return float(np.max(np.where(top > 0.0, np.abs(b - a) / np.where(top > 0.0, top, 1.0), 0.0)))


def sweep_part(args: argparse.Namespace) -> None:
    """Offset and roll sweeps around force-closure poses: the largest neighbour change, scaled."""
    hand = barrett_hand()
    span, roll = args.span, np.radians(args.roll_span)
    for name in args.objects.split(","):
        analyzer = GraspAnalyzer(hand, object_path(name), **band_option(args))
        grasps = force_closure_poses(analyzer, args.candidates, args.seed)
        if args.sweep_pick == "top":  # a planner's picks: the highest Q
            grasps = sorted(grasps, key=lambda g: -g[3])
        grasps = grasps[: args.sweeps]
        for index, preshape, pose, _ in grasps:
            x, y = pose[:3, 0], pose[:3, 1]
            line = []
            for label, axis, amount, turn, unit in (
                ("x", x, span, False, 0.25e-3),
                ("y", y, span, False, 0.25e-3),
                ("roll", x, roll, True, np.radians(0.5)),
            ):
                steps = np.linspace(-amount, amount, args.points)
                values = np.array([quality(analyzer, preshape, swept(pose, axis, s, turn))[0] for s in steps])
                per = largest_step(values) * unit / (steps[1] - steps[0])
                line.append(f"{label} Q {values.min():.3f}..{values.max():.3f} N, {100 * per:.1f} %")
            print(f"{name} sweep of candidate {index} ({args.points} poses): " + "; ".join(line))


def timing_part(args: argparse.Namespace) -> None:
    """Both engagement laws on the same candidates, in one run: median time per grasp, contacts, force closure."""
    hand = barrett_hand()
    for name in args.objects.split(","):
        line = []
        medians = []
        for law in ("smoothstep", "exponential"):
            analyzer = GraspAnalyzer(hand, object_path(name), engagement_law=law)
            times, contacts, closed = [], [], 0
            for candidate in sample_candidates(args.candidates, ("spherical",), seed=args.seed):
                try:
                    pose = np.asarray(candidate.palm_pose(analyzer.scene))
                    start = time.perf_counter()
                    result = analyzer.grasp(candidate.preshape, pose, metrics=False)
                except EgwsError:
                    continue
                times.append(time.perf_counter() - start)
                contacts.append(len(result.contacts))
                closed += result.force_closure
            medians.append(float(np.median(times)))
            line.append(
                f"{law} median {1e3 * medians[-1]:.1f} ms, {np.median(contacts):.0f} contacts, "
                f"{closed} of {len(times)} force closure"
            )
        print(f"{name}: " + "; ".join(line) + f"; time ratio {medians[1] / medians[0]:.2f}")


def main() -> None:
    """Run the parts asked for."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--part", choices=("rounding", "sweep", "timing", "all"), default="all")
    parser.add_argument("--candidates", type=int, default=1000)
    parser.add_argument("--digits", type=int, default=9)
    parser.add_argument("--objects", default=",".join(PAPER_OBJECTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sweeps", type=int, default=2)
    parser.add_argument("--sweep-pick", choices=("first", "top"), default="first", help="first or highest-Q grasps")
    parser.add_argument("--span", type=float, default=1e-3)
    parser.add_argument("--roll-span", type=float, default=2.0)
    parser.add_argument("--points", type=int, default=41)
    parser.add_argument("--worst", type=int, default=3, help="grasps listed per object, largest change first")
    parser.add_argument("--engagement-band", default=None, help="[m]; 0: off; default: the law's (0.5 mm, 2 mm)")
    parser.add_argument("--engagement-law", choices=("smoothstep", "exponential"), default="smoothstep")
    args = parser.parse_args()
    if args.part in ("rounding", "all"):
        rounding_part(args)
    if args.part in ("sweep", "all"):
        sweep_part(args)
    if args.part == "timing":
        timing_part(args)


if __name__ == "__main__":
    main()
