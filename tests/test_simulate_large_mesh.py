"""The physics check on a mesh too large to solve every facet: the forces its load selection reads, solved alone."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import egws
from egws.objects import object_path


@pytest.fixture(scope="module")
def cases():
    """The reproduce box pinch and cup grasp (Barrett, +-1 N*m, friction 0.5): the object, and egws's predictions
    with every facet solved and with the every-facet threshold lowered below the meshes' facet counts."""
    import egws.simulate.check as check
    import egws.simulate.predictions as predictions
    from egws.reproduce import CASES, FRICTION, TORQUE_LIMIT, case_pose

    out = []
    for case in (CASES[0], next(c for c in CASES if c.object == "cup")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", egws.EgwsWarning)
            analyzer = egws.GraspAnalyzer(
                egws.barrett_hand(torque_limits=TORQUE_LIMIT), object_path(case.object), friction=FRICTION
            )
            grasp = analyzer.close(case.grasp, case_pose(analyzer, case))
        full = check.Predictions(analyzer, grasp)
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(predictions, "MAX_EXACT_FACETS", 50)
            partial = check.Predictions(analyzer, grasp)
        out.append((analyzer.object, full, partial))
    return out


@pytest.mark.parametrize("loads", ["weakest", "faces", 5, "weakest+faces+3"])
def test_partial_forces_choose_the_full_selection(cases, loads) -> None:
    """On a mesh above the every-facet threshold, the loads are those of the full route.

    Oracle: the full route solves every facet's exact cone force (the same meshes, the threshold at its default);
    the partial route must pick the same facets for the same reasons, with the same predicted forces (every value
    it fills is an exact solve, to the solver's accuracy), and leave most facets unsolved.
    """
    from egws.simulate.check import _loads

    for obj, full, partial in cases:
        assert full.complete and not partial.complete
        assert partial.linf is None and partial.coupled_all is None
        expected, got = _loads(full, loads, None), _loads(partial, loads, None)
        assert [load.label for load in got] == [load.label for load in expected]
        for a, b in zip(got, expected, strict=True):
            for name, value in b.predicted.items():
                assert a.predicted[name] == pytest.approx(value, rel=1e-6, nan_ok=True), (a.label, name)
        assert np.isfinite(partial.selection_forces(loads)["coupled"]).sum() < obj.facet_count / 2


def test_spread_picks_pass_over_facets_without_a_finite_force() -> None:
    """A stand-in force model whose even facets are infinite: every pick is odd and they are farthest-point picks.

    Oracle: farthest-point sampling written out over the odd facets only.
    """
    from egws.simulate.facet_forces import spread_picks, unit_wrenches

    obj = egws.load_object(object_path("box"))

    class Stand:
        rows = np.flatnonzero(obj.valid)
        values = np.full(obj.facet_count, np.nan)

        def solve(self, facets: np.ndarray) -> np.ndarray:
            self.values[facets] = np.where(facets % 2 == 0, np.inf, 1.0 + facets)
            return self.values[facets]

    odd = Stand.rows[Stand.rows % 2 == 1]
    picks = spread_picks(obj, Stand(), int(odd[0]), 4)
    scaled = unit_wrenches(obj, odd, obj.default_torque_length())
    expected, distance = [0], np.linalg.norm(scaled - scaled[0], axis=1)
    while len(expected) < 4:
        expected.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(scaled - scaled[expected[-1]], axis=1))
    assert picks == odd[expected].tolist()


def test_a_large_mesh_is_cut_into_a_bounded_number_of_compact_pieces(monkeypatch: pytest.MonkeyPatch) -> None:
    """The cup taken as a large mesh (threshold lowered to 100 facets, MAX_PIECES 16): at most 32 clusters covering
    every facet once, most within :data:`PATCH_SPREAD` of their mean normal (the thin wall's two sides apart);
    every piece holds its cluster's corners and the same corners moved inward (twice the corner count)."""
    import egws.simulate.shapes as shapes

    obj = egws.load_object(object_path("cup"))
    monkeypatch.setattr(shapes, "LARGE_MESH_FACETS", 100)
    monkeypatch.setattr(shapes, "MAX_PIECES", 16)
    facets = np.flatnonzero(obj.valid)
    clusters = shapes._clusters(obj, facets)
    assert 16 <= len(clusters) <= 32
    assert np.array_equal(np.sort(np.concatenate(clusters)), facets)
    normals = np.asarray(obj.normals)
    spreads = [(normals[g] @ (normals[g].sum(0) / np.linalg.norm(normals[g].sum(0)))).min() for g in clusters]
    assert np.mean(np.array(spreads) >= np.cos(shapes.PATCH_SPREAD)) > 0.8
    pieces = shapes.collision_pieces(obj, 2e-3)
    assert len(pieces) == len(clusters)
    for piece, group in zip(pieces, clusters, strict=True):
        corners = np.unique(np.asarray(obj.faces)[group])
        assert len(piece) == 2 * len(corners)
        np.testing.assert_array_equal(piece[: len(corners)], np.asarray(obj.vertices)[corners])
