"""Results of a physics check: one row per load, the grasp's settling, and a table and plot of them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..arrays import FloatArray
from .loads import FORCE_MODELS, Load, load_dict, ratios
from .servo import Bisection
from .settings import SimSettings
from .squeezing import Squeeze

#: What ``SimulationReport.status`` can be: status -> what happened. ``egws simulate`` exits with
#: :data:`EXIT_CODES` of it.
STATUSES: dict[str, str] = {
    "settled": "the object settled under the squeeze within the break distance and angle; every load was bisected",
    "did not settle": "the object moved more than the break distance or turned more than the break angle while "
    "settling under the squeeze; no load was simulated",
    "no squeeze": "no contact forces press every contact within the cones and the torques' signs; nothing was "
    "simulated",
}

#: Exit code of ``egws simulate`` per status: 0 when the loads were measured, 3 when nothing was measured.
EXIT_CODES: dict[str, int] = {"settled": 0, "did not settle": 3, "no squeeze": 3}


def _number(value: float | None) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


@dataclass(frozen=True)
class LoadResult:
    r"""One load: what each force model predicts and what MuJoCo holds.

    Attributes
    ----------
    load
        The load (label, kind, facet, point, direction, predictions [N]).
    simulated
        The breaking force under the squeeze (servos hold their targets) [N], bracketed; ``None`` when the grasp
        was not simulated (its report's status is not ``"settled"``).
    feed_forward
        The breaking force with the coupled joint torques of ``fed_statics`` fed forward as the load ramps [N], or
        ``None``.
    statics
        The coupled statics' largest force :math:`s^\star` [N] (egws's coupled :math:`s_f`, solved again here).
    simulated_statics
        :math:`s^\star` [N] of the same statics with the contacts as MuJoCo simulates them: the full friction on
        every contact (where egws's crease margin narrows it, :mod:`egws.creases`) and every contact fully engaged
        (where egws discounts a contact in its engagement band, :mod:`egws.closing.engagement`). Equal to
        ``statics`` when no contact is narrowed or fading, above it where the margin or the engagement binds.
    fed_statics
        :math:`s^\star` [N] of egws's statics with every contact fully engaged (a probe touches whatever its
        contact's engagement), whose torques are fed forward: ``statics`` when no contact fades.
    fed_schedule, fed_schedule_slack
        What rigid statics says the contacts of the feed-forward trials hold under the fed torque schedule [N]
        (:func:`egws.simulate.check.fed_schedule`): exactly (``fed_statics`` itself when the probes have the fed
        statics' friction, ``SimSettings.feed_forward_friction == "model"``; more where they have more friction),
        and with the impedance's torque at a joint deflected by the break angle. A feed-forward force between
        ``fed_statics`` and ``fed_schedule_slack`` is rigid statics with the controller's slack; one below
        ``fed_statics`` where ``fed_schedule`` holds it is not rigid statics. ``nan`` without feed-forward.
    observed_limit
        What rigid statics says MuJoCo's own contacts hold at the feed-forward's largest held load [N]
        (:func:`egws.simulate.observed.observed_limit`: their points and normals, the servos' torques, the fed
        schedule's slope). Near the feed-forward force the contacts moved (rolled, slid, lifted off); near
        ``fed_statics`` or above, MuJoCo chose another force distribution than egws's. ``nan`` without it
        (no feed-forward, geometry contacts, or nothing held).
    observed_turn
        The largest angle [rad] between a MuJoCo contact's normal there and its egws contact's.
    observed_lost
        The egws contacts (indices) whose probe does not touch the object there.
    """

    load: Load
    simulated: Bisection | None
    feed_forward: Bisection | None = None
    statics: float = float("nan")
    simulated_statics: float = float("nan")
    fed_statics: float = float("nan")
    fed_schedule: float = float("nan")
    fed_schedule_slack: float = float("nan")
    observed_limit: float = float("nan")
    observed_turn: float = float("nan")
    observed_lost: tuple[int, ...] = ()

    @property
    def force(self) -> float:
        """The simulated breaking force [N] (``inf`` when every force tried held, ``nan`` when not simulated)."""
        return float("nan") if self.simulated is None else self.simulated.force

    @property
    def ratio(self) -> dict[str, float]:
        """Simulated / predicted force per force model (``nan`` when not simulated)."""
        return ratios(self.load.predicted, self.force)

    def cells(self, models: Sequence[str], feed_forward: bool) -> list[str]:
        """The row of :meth:`SimulationReport.table`: label, predictions, simulated force, ratios, feed-forward."""
        cells = [self.load.label, *[_fmt(self.load.predicted[m]) for m in models], _fmt(self.force)]
        cells += [_fmt(self.ratio[m], 2) for m in models]
        return cells + ([_fmt(self.feed_forward_ratio, 3)] if feed_forward else [])

    @property
    def feed_forward_ratio(self) -> float:
        r"""Feed-forward breaking force / ``fed_statics`` (``nan`` without feed-forward).

        The :math:`s^\star` of the torques fed: the check of the rigid statics against MuJoCo.
        """
        if self.feed_forward is None:
            return float("nan")
        return ratios({"fed": self.fed_statics}, self.feed_forward.force)["fed"]

    @property
    def feed_forward_q_ratio(self) -> float:
        """Feed-forward breaking force / the coupled prediction Q (``nan`` without feed-forward)."""
        if self.feed_forward is None:
            return float("nan")
        return ratios({"coupled": self.load.predicted["coupled"]}, self.feed_forward.force)["coupled"]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {
            **load_dict(self.load),
            "simulated": None if self.simulated is None else self.simulated.to_dict(),
            "ratio": {k: _number(v) for k, v in self.ratio.items()},
            "feed_forward": None if self.feed_forward is None else self.feed_forward.to_dict(),
            "feed_forward_ratio": _number(self.feed_forward_ratio),
            "feed_forward_q_ratio": _number(self.feed_forward_q_ratio),
            "statics": _number(self.statics),
            "simulated_statics": _number(self.simulated_statics),
            "fed_statics": _number(self.fed_statics),
            "fed_schedule": _number(self.fed_schedule),
            "fed_schedule_slack": _number(self.fed_schedule_slack),
            "observed_limit": _number(self.observed_limit),
            "observed_turn": _number(self.observed_turn),
            "observed_lost": list(self.observed_lost),
        }


@dataclass(frozen=True)
class SimulationReport:
    """Outcome of :func:`egws.simulate.simulate` for one grasp.

    Attributes
    ----------
    label
        What was simulated (object and preshape).
    settings
        The simulation settings.
    squeeze
        The squeeze the servos held (balanced, or the least violation), or ``None`` when there is none.
    drift, turn
        How far the object moved [m] and turned [rad] while settling under the squeeze (NaN without one).
    servo_torques
        The servos' torques at rest [N*m], in the hand's joint order.
    contacts
        egws's contacts: link and position [m].
    unexpected
        Links that are not egws contacts but that MuJoCo found touching the object at rest, or whose collision
        geometry comes within ``break_distance`` of it (in probe mode they cannot touch), with the distance [m].
    loads
        One result per load.
    timings
        Seconds: ``model``, ``predict``, ``settle``, ``loads``, ``total``.
    status
        A key of :data:`STATUSES`: whether the loads were measured.
    reason
        Why they were not (empty when settled).
    """

    label: str
    settings: SimSettings
    squeeze: Squeeze | None
    drift: float
    turn: float
    servo_torques: FloatArray
    contacts: tuple[tuple[str, tuple[float, float, float]], ...]
    unexpected: tuple[tuple[str, float], ...]
    loads: tuple[LoadResult, ...]
    timings: Mapping[str, float] = field(default_factory=dict)
    status: str = "settled"
    reason: str = ""

    @classmethod
    def unmeasured(
        cls,
        label: str,
        settings: SimSettings,
        contacts: tuple[tuple[str, tuple[float, float, float]], ...],
        loads: tuple[LoadResult, ...],
        reason: str,
    ) -> SimulationReport:
        """The report of a grasp with no squeeze: the loads' predictions, nothing simulated."""
        return cls(
            label=label,
            settings=settings,
            squeeze=None,
            drift=float("nan"),
            turn=float("nan"),
            servo_torques=np.zeros(0),
            contacts=contacts,
            unexpected=(),
            loads=loads,
            status="no squeeze",
            reason=reason,
        )

    @property
    def measured(self) -> bool:
        """Whether the loads were simulated (status ``"settled"``)."""
        return self.status == "settled"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (``inf`` and ``nan`` as ``None``)."""
        return {
            "label": self.label,
            "status": self.status,
            "reason": self.reason,
            "settings": self.settings.to_dict(),
            "squeeze": None if self.squeeze is None else self.squeeze.to_dict(),
            "drift_m": _number(self.drift),
            "turn_rad": _number(self.turn),
            "servo_torques": self.servo_torques.tolist(),
            "contacts": [{"link": link, "position": list(p)} for link, p in self.contacts],
            "unexpected_contacts": [{"link": link, "distance": d} for link, d in self.unexpected],
            "loads": [row.to_dict() for row in self.loads],
            "models": dict(FORCE_MODELS),
            "timings": dict(self.timings),
        }

    def table(self) -> str:
        """A text table: one line per load, predicted forces, simulated force and ratios."""
        models = list(FORCE_MODELS)
        ff = any(row.feed_forward is not None for row in self.loads)
        head = ["load", *[f"{m} [N]" for m in models], "simulated [N]", *[f"/{m}" for m in models]]
        head += ["feed-forward /fed s*"] if ff else []
        rows = [row.cells(models, ff) for row in self.loads]
        widths = [max(len(str(c)) for c in col) for col in zip(head, *rows, strict=True)]
        lines = [self._headline(), "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
        lines += ["  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) for cells in rows]
        if self.unexpected:
            lines.append(
                "links touching or within the break distance that egws did not count: "
                + ", ".join(f"{link} ({1e3 * d:.2f} mm)" for link, d in self.unexpected)
            )
        return "\n".join(lines)

    def _headline(self) -> str:
        """The first line of :meth:`table`: what happened while settling, and the squeeze."""
        if self.squeeze is None:
            return f"{self.label}: no squeeze, nothing simulated ({self.reason})"
        squeeze = f"squeeze ({self.squeeze.kind}) min normal force {self.squeeze.min_normal_force:.3g} N"
        if self.squeeze.kind != "balanced":
            residual = np.asarray(self.squeeze.net_wrench)
            squeeze += (
                f", net force {np.linalg.norm(residual[:3]):.3g} N, net moment {np.linalg.norm(residual[3:]):.3g} N*m"
            )
        if not self.measured:
            return f"{self.label}: did not settle, no load simulated: {self.reason}; {squeeze}"
        return (
            f"{self.label}: settled with drift {1e3 * self.drift:.3f} mm, turn {math.degrees(self.turn):.3f} deg; "
            + squeeze
        )


def _fmt(value: float, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "inf" if value == math.inf else "-"
    return f"{value:.{digits}g}" if digits > 2 else f"{value:.2f}"


def plot_reports(reports: Sequence[SimulationReport], path: str | Path) -> Path:
    """Scatter of simulated against predicted force [N] per force model, with the line of agreement, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5.5, 5.0))
    top = 0.0
    for marker, model in zip("os^", FORCE_MODELS, strict=False):
        x = np.array([row.load.predicted[model] for rep in reports for row in rep.loads])
        y = np.array([row.force for rep in reports for row in rep.loads])
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.any():
            axes.scatter(x[ok], y[ok], marker=marker, label=model, alpha=0.8)
            top = max(top, float(x[ok].max()), float(y[ok].max()))
    axes.plot([0, top * 1.05], [0, top * 1.05], "k--", lw=1, label="simulated = predicted")
    axes.set_xlabel("predicted force [N]")
    axes.set_ylabel("simulated breaking force [N]")
    axes.set_title("egws simulate: MuJoCo against egws")
    axes.legend()
    figure.tight_layout()
    out = Path(path)
    figure.savefig(out, dpi=120)
    plt.close(figure)
    return out
