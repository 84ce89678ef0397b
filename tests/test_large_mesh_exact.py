"""The large-mesh shortcuts change no result (issue 19): the screening's order and caches, the k-d tree's search."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from egws import Contact, grasp_quality, load_object, proximity
from egws.backends.screening import facet_rays, median_length, smallest
from egws.gws import torque_scaling
from egws.polytope import Polytope
from egws.tws import scaled_wrenches, task_wrench_space


def noisy_sphere(subdivisions: int, noise: float = 3e-4, seed: int = 0) -> trimesh.Trimesh:
    """An icosphere of radius 5 cm with seeded radial noise [m]: scan-like normals, many facets near any minimum."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.05)
    u = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    radius = 0.05 * (1.0 + 0.2 * u[:, 0]) + np.random.default_rng(seed).normal(0.0, noise, len(u))
    return trimesh.Trimesh(u * radius[:, None], sphere.faces, process=False)


@pytest.mark.parametrize("take", [1, 3, 8, 50, 200])
def test_smallest_is_the_head_of_a_stable_argsort(take: int) -> None:
    """Many exact ties (values drawn from 0..9): the same positions in the same order as the full stable sort."""
    values = np.random.default_rng(take).integers(0, 10, 120).astype(float)
    np.testing.assert_array_equal(smallest(values, take), np.argsort(values, kind="stable")[:take])


@pytest.mark.parametrize("rows", [1, 2, 3, 4, 9, 1000])
def test_median_length_is_the_median_of_the_norms(rows: int) -> None:
    D = np.random.default_rng(rows).normal(size=(rows, 6))
    assert median_length(D) == pytest.approx(float(np.median(np.linalg.norm(D, axis=1))), rel=1e-15)


def test_the_k_d_tree_gives_the_closest_points_of_the_full_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """Points near facets, on vertices and edges, inside and far off a 5120-facet noisy sphere: equal bit for bit."""
    mesh = noisy_sphere(4)
    rng = np.random.default_rng(1)
    facets = rng.choice(len(mesh.faces), 60)
    edge = mesh.vertices[mesh.faces[facets, 0]] + mesh.vertices[mesh.faces[facets, 1]]
    points = np.vstack(
        [
            mesh.triangles_center[facets] + rng.normal(0.0, 1e-3, (60, 3)),
            mesh.vertices[rng.choice(len(mesh.vertices), 30)],
            0.5 * edge,
            rng.normal(0.0, 0.01, (10, 3)),
            rng.normal(0.0, 0.3, (10, 3)),
        ]
    )
    monkeypatch.setattr(proximity, "LOCAL_FACETS", 1000)
    local = load_object(mesh)
    assert proximity.surface_data(local).tree is not None
    monkeypatch.setattr(proximity, "LOCAL_FACETS", 10**9)
    full = load_object(mesh)
    assert proximity.surface_data(full).tree is None
    found, reference = proximity.closest_points(local, points), proximity.closest_points(full, points)
    for field in ("distances", "points", "facets", "pseudo_normals", "outside"):
        np.testing.assert_array_equal(getattr(found, field), getattr(reference, field), err_msg=field)


def random_grasp(obj, rng: np.random.Generator) -> list[Contact]:
    """Four contacts at random facet centroids with their inward normals, random friction and force bounds."""
    rows = rng.choice(obj.facet_count, 4, replace=False)
    return [
        Contact(obj.centroids[f], -obj.normals[f], float(rng.uniform(0.4, 0.9)), float(rng.uniform(1.0, 3.0)))
        for f in rows
    ]


def test_screening_on_a_noisy_scan_gives_the_full_solve_and_bounds_few_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    """Q, the weakest facet and its ties of every facet solved; after the first round the hull bounds only the
    facets the cross-polytope bound left (fewer than all of them)."""
    obj = load_object(noisy_sphere(3))
    bounded: list[int] = []
    scales = Polytope.scales

    def counting(self: Polytope, directions: np.ndarray) -> np.ndarray:
        bounded.append(len(directions))
        return scales(self, directions)

    monkeypatch.setattr(Polytope, "scales", counting)
    rng = np.random.default_rng(4)
    closed = 0
    for _ in range(4):
        contacts = random_grasp(obj, rng)
        full = grasp_quality(obj, contacts, method="conic", metrics=False, all_facets=True)
        bounded.clear()
        screened = grasp_quality(obj, contacts, method="conic", metrics=False)
        assert screened.force_closure == full.force_closure
        assert screened.q == pytest.approx(full.q, rel=1e-6, abs=1e-12)
        if full.force_closure:
            closed += 1
            assert set(screened.weakest_facets) == set(full.weakest_facets)
            assert all(rows < obj.facet_count for rows in bounded)
    assert closed >= 2


def test_facet_rays_are_derived_once_from_read_only_wrenches() -> None:
    """The same read-only wrenches give the same negated array (no copy per candidate); writeable ones a fresh one."""
    W = np.random.default_rng(2).normal(size=(50, 6))
    np.testing.assert_array_equal(facet_rays(W), -W)
    assert facet_rays(W) is not facet_rays(W)  # writeable: it may change in place, never cached
    W.setflags(write=False)
    rays = facet_rays(W)
    assert rays is facet_rays(W) and not rays.flags.writeable
    np.testing.assert_array_equal(rays, -W)


def test_the_scaled_wrenches_are_the_spaces_scaling_cached_on_the_object() -> None:
    obj = load_object(noisy_sphere(2))
    reference = np.asarray(obj.center_of_mass)
    W = scaled_wrenches(obj, reference, 0.04)
    np.testing.assert_array_equal(W, task_wrench_space(obj, reference).wrenches * torque_scaling(0.04))
    assert W is scaled_wrenches(obj, reference, 0.04) and not W.flags.writeable
