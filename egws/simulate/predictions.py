"""egws's side of the physics check: one closed grasp evaluated under every force model, and its facet forces."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..arrays import FloatArray
from ..backends.conic import MAX_EXACT_FACETS
from ..mesh import ObjectModel

if TYPE_CHECKING:
    from ..analyzer import GraspAnalyzer
    from ..closing import Grasp
    from ..contacts import Contact
    from ..quality import QualityResult


class Predictions:
    """egws's evaluations of one grasp under every force model (analyzers built once per object).

    Parameters
    ----------
    analyzer
        A :class:`egws.GraspAnalyzer` of the hand and object. Its settings (:class:`~egws.settings.Settings`)
        give the coupled prediction (as the coupled model) and the paper's (its l1 hull and linf cones, one
        bound of eq. (4) per contact, on the joints).
    grasp
        The closed :class:`egws.Grasp`.
    """

    def __init__(self, analyzer: GraspAnalyzer, grasp: Grasp) -> None:
        from ..analyzer import GraspAnalyzer
        from ..quality import grasp_quality

        self.grasp = grasp
        self.hand = analyzer.hand
        self.object: ObjectModel = analyzer.object
        self.friction = float(analyzer.friction)
        self.palm_max_force = float(analyzer.palm_max_force)
        settings = analyzer.settings
        coupled = settings if settings.force_model == "coupled" else settings.replace(force_model="coupled")
        paper = settings.replace(force_model="paper", gws="l1", torque_model="joints")
        self.coupled = GraspAnalyzer(self.hand, self.object, coupled)
        self.paper = GraspAnalyzer(self.hand, self.object, paper)
        self.coupled_evaluation = self.coupled.evaluate(grasp)
        self.paper_evaluation = self.paper.evaluate(grasp)
        # every facet's exact force (the conic backend screens facets by default): the loads may be any facet; a
        # mesh too large for that gets the forces its load selection reads (egws.simulate.facet_forces)
        self.complete = self.object.facet_count <= MAX_EXACT_FACETS
        paper_contacts = self.paper_evaluation.contacts
        coupled_contacts = self.coupled_evaluation.contacts
        self.linf: QualityResult | None = None
        if paper_contacts and self.complete:
            self.linf = grasp_quality(
                self.object, paper_contacts, gws="linf", method="conic", metrics=False, all_facets=True
            )
        self.coupled_all: QualityResult | None = None
        if coupled_contacts and self.coupled_evaluation.limits is not None and self.complete:
            self.coupled_all = grasp_quality(
                self.object,
                coupled_contacts,
                method="conic",
                limits=self.coupled_evaluation.limits,
                metrics=False,
                all_facets=True,
            )

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """The contacts that entered the GWS (link, position, normal, finger)."""
        return tuple(self.coupled_evaluation.contacts)

    def selection_forces(self, loads: str | int) -> dict[str, FloatArray]:
        """Force model -> :math:`s_f` [N] (F,): :attr:`facet_forces`, or on a large mesh the values ``loads`` reads."""
        if self.complete:
            return self.facet_forces
        from .facet_forces import RayForces, selection_forces

        coupled, paper = self.coupled_evaluation, self.paper_evaluation
        if not coupled.contacts or coupled.limits is None:
            return self.facet_forces
        models = {"coupled": RayForces(self.object, coupled.contacts, "l1", coupled.limits)}
        if paper.contacts:
            models["paper_linf"] = RayForces(self.object, paper.contacts, "linf", None)
        forces = selection_forces(self.object, models, {"paper_l1": np.asarray(paper.quality.facet_forces)}, loads)
        return {name: forces.get(name, values) for name, values in self.facet_forces.items()}

    @property
    def facet_forces(self) -> dict[str, FloatArray]:
        """Force model -> :math:`s_f` of every facet [N], shape (F,)."""
        nan = np.full(self.object.facet_count, np.nan)
        return {
            "coupled": np.asarray(
                (self.coupled_evaluation.quality if self.coupled_all is None else self.coupled_all).facet_forces
            ),
            "paper_l1": np.asarray(self.paper_evaluation.quality.facet_forces),
            "paper_linf": nan if self.linf is None else np.asarray(self.linf.facet_forces),
        }

    def gravity(self, direction: FloatArray) -> dict[str, float]:
        r"""Force model -> :math:`g\, m_{\max}(\hat g)` [N] (``nan`` for linf: its worst-direction hull explodes)."""
        out = {}
        for name, analyzer, evaluation in (
            ("coupled", self.coupled, self.coupled_evaluation),
            ("paper_l1", self.paper, self.paper_evaluation),
        ):
            result = analyzer.gravity(evaluation, direction=np.asarray(direction, dtype=float))
            out[name] = float(result.allowable_mass * result.gravity)
        out["paper_linf"] = float("nan")
        return out
