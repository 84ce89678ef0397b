"""Plain OBJ files read without trimesh give trimesh's arrays; any other file is left to trimesh."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from egws.mesh import load_object
from egws.objects import PAPER_OBJECTS, object_path
from egws.plain_obj import read_plain_obj


def trimesh_arrays(path: Path) -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.load(str(path), force="mesh", process=False)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


@pytest.mark.parametrize("name", list(PAPER_OBJECTS))
def test_shipped_objects_read_as_trimesh_reads_them(name: str) -> None:
    plain = read_plain_obj(object_path(name))
    assert plain is not None  # the shipped files are plain: no trimesh needed
    vertices, faces = trimesh_arrays(object_path(name))
    assert np.array_equal(plain[0], vertices) and np.array_equal(plain[1], faces)
    assert plain[0].dtype == np.float64 and plain[1].dtype == np.int64


def test_unused_vertices_are_dropped_and_faces_renumbered(tmp_path: Path) -> None:
    """Five vertices, the second unused: the faces (1,3,4) and (1,4,5) become (0,1,2) and (0,2,3) on the other four,
    as trimesh's reader gives them; comments, blank lines, CRLF, tabs and exponents are read."""
    text = (
        "# a comment\r\n\r\nv 0\t0  0\r\nv 9 9 9\r\nv 1.5e-1 0 0\r\n"
        "v +0.15 .2 -0\r\nv 0 2E-1 0\r\n# faces\r\nf 1 3 4\r\nf 1 4 5\r\n"
    )
    path = tmp_path / "quad.obj"
    path.write_bytes(text.encode("ascii"))
    vertices, faces = read_plain_obj(path)
    assert np.array_equal(faces, [[0, 1, 2], [0, 2, 3]])
    assert np.array_equal(vertices, [[0.0, 0.0, 0.0], [0.15, 0.0, 0.0], [0.15, 0.2, 0.0], [0.0, 0.2, 0.0]])
    expected = trimesh_arrays(path)
    assert np.array_equal(vertices, expected[0]) and np.array_equal(faces, expected[1])


@pytest.mark.parametrize(
    "records",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",  # normals
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n",  # a quad
        "o part\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # an object name
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # relative indices
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # out of range
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",  # zero index
        "# mtllib box.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # trimesh acts on this word even in a comment
        "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nf 1 2 3\n",  # vertex colours
        "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # not a plain number
        "v 0 0 0\nv 1 0 0\nv 0 1 0\n",  # no face
        "  v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # indented
        "v\t0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # trimesh reads a vertex record only after 'v '
    ],
)
def test_other_files_are_left_to_trimesh(tmp_path: Path, records: str) -> None:
    path = tmp_path / "other.obj"
    path.write_text(records)
    assert read_plain_obj(path) is None


def test_a_large_plain_file_is_left_to_trimesh(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A plain file over MAX_PLAIN_BYTES goes to trimesh (checking every line would cost more than its import) and
    loads as before; at the limit it is read here."""
    import egws.plain_obj as plain_obj

    path = tmp_path / "tet.obj"
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    monkeypatch.setattr(plain_obj, "MAX_PLAIN_BYTES", path.stat().st_size)
    assert read_plain_obj(path) is not None
    monkeypatch.setattr(plain_obj, "MAX_PLAIN_BYTES", path.stat().st_size - 1)
    assert read_plain_obj(path) is None
    assert np.isclose(load_object(path).volume, 0.1**3 / 6)


def test_a_file_that_is_not_plain_still_loads_through_trimesh(tmp_path: Path) -> None:
    """A closed tetrahedron written with a quad-free but normal-carrying syntax loads as before (4 facets)."""
    path = tmp_path / "tet.obj"
    path.write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nvn 0 0 1\n"
        "f 1//1 3//1 2//1\nf 1//1 2//1 4//1\nf 1//1 4//1 3//1\nf 2//1 3//1 4//1\n"
    )
    assert read_plain_obj(path) is None
    model = load_object(path)
    assert model.facet_count == 4
    assert np.isclose(model.volume, 0.1**3 / 6)


def test_a_shipped_object_loads_without_trimesh() -> None:
    """Loading a shipped object (what ``egws plan`` and ``egws evaluate`` do first) imports no trimesh."""
    code = (
        "import json, sys\n"
        "from egws.mesh import load_object\n"
        "from egws.objects import object_path\n"
        "model = load_object(object_path('box'))\n"
        "print(json.dumps([model.facet_count, 'trimesh' in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [1200, False]
