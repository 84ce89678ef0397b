"""Shared fixtures: the public test vector, a small box and a maker of contacts on the box's faces."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

from egws import Contact, load_object
from egws.hand import Hand, allegro_right_hand, barrett_hand
from egws.io import read_contacts

#: The public test vector (a copy of shared/reference/vectors, README.md there); EGWS_VECTORS points elsewhere.
VECTORS = Path(os.environ.get("EGWS_VECTORS", Path(__file__).parent / "data" / "vectors"))

#: Half-extents [m] of the box used by the random grasps (12 facets, centred on its centre of mass).
BOX_HALF = np.array([0.04, 0.03, 0.025])

BoxContact = Callable[..., Contact]


@pytest.fixture(scope="session")
def vector() -> dict[str, Any]:
    """The asymmetric pinch of the public test vector: mesh path, model, contacts and expected values."""
    if not (VECTORS / "asym_pinch_expected.json").is_file():
        pytest.skip(f"public test vector not found in {VECTORS} (set EGWS_VECTORS)")
    expected = json.loads((VECTORS / "asym_pinch_expected.json").read_text())
    mesh = VECTORS / expected["mesh"]
    return {
        "mesh": mesh,
        "contacts_path": VECTORS / expected["contacts"],
        "object": load_object(mesh),
        "contacts": read_contacts(VECTORS / expected["contacts"]),
        "expected": expected,
        "reference": np.asarray(expected["reference_point"], dtype=float),
    }


@pytest.fixture(scope="session")
def box() -> trimesh.Trimesh:
    """A 12-facet box of half-extents :data:`BOX_HALF`, centred at the origin."""
    return trimesh.creation.box(extents=2.0 * BOX_HALF)


def box_contact(
    axis: int, sign: int, u: float, v: float, friction: float, max_force: float, phi: float = 0.0
) -> Contact:
    """A contact on the face ``sign * e_axis`` of the box, at fractions (u, v) in (-1, 1) of the other half-extents.

    The normal is inward (``-sign * e_axis``) and the explicit tangent makes the angle ``phi`` [rad] with the first
    other axis, so that the pyramid follows the contact under rigid motions.
    """
    others = [i for i in range(3) if i != axis]
    position = np.zeros(3)
    position[axis] = sign * BOX_HALF[axis]
    position[others[0]] = u * BOX_HALF[others[0]]
    position[others[1]] = v * BOX_HALF[others[1]]
    normal = np.zeros(3)
    normal[axis] = -sign
    tangent = np.zeros(3)
    tangent[others[0]] = np.cos(phi)
    tangent[others[1]] = np.sin(phi)
    return Contact(position, normal, friction, max_force, tangent=tangent)


@pytest.fixture(scope="session")
def make_box_contact() -> BoxContact:
    """:func:`box_contact`, as a fixture (test modules do not import conftest)."""
    return box_contact


@pytest.fixture(scope="session")
def random_grasps() -> list[list[Contact]]:
    """Five seeded force-closure grasps on the box: 3 or 4 contacts, the first two on opposite faces."""
    from egws.gws import GraspWrenchSpace

    rng = np.random.default_rng(20240611)
    grasps: list[list[Contact]] = []
    while len(grasps) < 5:
        count = 3 if len(grasps) < 3 else 4
        axis = int(rng.integers(3))
        contacts = []
        for k in range(count):
            ax, sign = (axis, 1 - 2 * k) if k < 2 else (int(rng.integers(3)), int(rng.choice([-1, 1])))
            u, v = rng.uniform(-0.8, 0.8, 2)
            contacts.append(
                box_contact(ax, sign, u, v, rng.uniform(0.3, 1.0), rng.uniform(0.5, 5.0), rng.uniform(0, 2 * np.pi))
            )
        space = GraspWrenchSpace.build(tuple(contacts), np.zeros(3), "l1", 8, 0.03)
        if space.closure_polytope.contains_origin_strictly():
            grasps.append(contacts)
    return grasps


@pytest.fixture(scope="session")
def barrett() -> Hand:
    """The Barrett BH8 with its URDF efforts (shared by the hand and closing tests)."""
    return barrett_hand()


@pytest.fixture(scope="session")
def allegro() -> Hand:
    """The right Allegro hand of example-robot-data."""
    return allegro_right_hand()
