r"""Plain Wavefront OBJ files (``v x y z`` and ``f i j k`` records only) read without trimesh.

Importing trimesh costs about 0.5 s (scipy.sparse, scipy.optimize, scipy.ndimage, networkx, Pillow...), most of
what a one-candidate ``egws plan`` on a shipped object pays before it starts. The shipped objects and many exported
meshes are plain OBJ text: vertex records of three numbers and triangle records of three 1-based vertex indices,
with comments and blank lines. :func:`read_plain_obj` reads such a file and gives exactly what
``trimesh.load(path, force="mesh", process=False)`` gives (the vertices the faces use, in file order, the faces
renumbered onto them); for any other file (normals, texture coordinates, groups, materials, polygons, negative or
out-of-range indices, another encoding) it returns None and the caller reads the file with trimesh.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .arrays import FloatArray

__all__ = ["read_plain_obj"]

#: The words a plain record takes, by its first two characters: three decimal numbers (no ``inf``, ``nan``,
#: underscores or hexadecimal, which the two readers might parse apart) or three 1-based vertex indices.
_WORDS = {"v ": re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"), "f ": re.compile(r"[0-9]+")}

#: Words that make trimesh split a file into meshes or load materials, even inside a comment.
_DIRECTIVES = ("usemtl", "mtllib")


def read_plain_obj(path: Path) -> tuple[FloatArray, np.ndarray] | None:
    """Vertices (V, 3) [file units] and faces (F, 3) of a plain OBJ file, or None when the file is not plain.

    Only the vertices that a face uses are kept, in the order of the file, and the faces are renumbered onto them
    (0-based), as trimesh's OBJ reader does.
    """
    try:
        text = path.read_bytes().decode("ascii").replace("\r\n", "\n")
    except (OSError, UnicodeDecodeError):
        return None
    rows = None if "\\" in text or "\r" in text else _records(text)
    if rows is None or not rows["v "] or not rows["f "]:
        return None
    vertices = np.array([[float(x) for x in row] for row in rows["v "]], dtype=np.float64)
    faces = np.array([[int(i) for i in row] for row in rows["f "]], dtype=np.int64) - 1
    if faces.min() < 0 or faces.max() >= len(vertices):
        return None
    used = np.zeros(len(vertices), dtype=bool)
    used[faces] = True
    renumber = np.cumsum(used) - 1
    return vertices[used], renumber[faces]


def _records(text: str) -> dict[str, list[list[str]]] | None:
    """The words of the vertex (``"v "``) and face (``"f "``) records, or None at the first line a plain file lacks."""
    rows: dict[str, list[list[str]]] = {kind: [] for kind in _WORDS}
    for line in text.split("\n"):
        if not line or line.startswith("#"):
            if any(word in line for word in _DIRECTIVES):
                return None
            continue
        pattern = _WORDS.get(line[:2])
        words = line[2:].split()
        if pattern is None or len(words) != 3 or not all(pattern.fullmatch(w) for w in words):
            return None
        rows[line[:2]].append(words)
    return rows
