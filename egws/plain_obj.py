r"""Plain Wavefront OBJ files (``v x y z`` and ``f i j k`` records only) read without trimesh.

Importing trimesh costs about 0.5 s (scipy.sparse, scipy.optimize, scipy.ndimage, networkx, Pillow...), most of
what a one-candidate ``egws plan`` on a shipped object pays before it starts. The shipped objects and many exported
meshes are plain OBJ text: vertex records of three numbers and triangle records of three 1-based vertex indices,
with comments and blank lines. :func:`read_plain_obj` reads such a file and gives exactly what
``trimesh.load(path, force="mesh", process=False)`` gives (the vertices the faces use, in file order, the faces
renumbered onto them); for any other file (normals, texture coordinates, groups, materials, polygons, negative or
out-of-range indices, another encoding) or a file over :data:`MAX_PLAIN_BYTES` it returns None and the caller
reads the file with trimesh.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .arrays import FloatArray

__all__ = ["read_plain_obj"]

#: A decimal number (no ``inf``, ``nan``, underscores or hexadecimal, which the two readers might parse apart) and a
#: 1-based vertex index.
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_INDEX = r"[0-9]+"

#: One line of a plain file: a comment, a vertex record, a triangle record or nothing (spaces and tabs between words).
_LINE = rf"(?:#[^\n]*|v [ \t]*{_NUMBER}(?:[ \t]+{_NUMBER}){{2}}[ \t]*|f [ \t]*{_INDEX}(?:[ \t]+{_INDEX}){{2}}[ \t]*|)"

#: A whole plain file.
_PLAIN = re.compile(rf"(?:{_LINE}\n)*{_LINE}")

#: Files larger than this [bytes] go to trimesh: checking a file's every line costs about 45 ms per MB here, and
#: beside reading a mesh of that size trimesh's import (about 0.5 s) no longer dominates (an 8.7 MB, 200k-facet
#: OBJ: 0.85 s plain, 0.38 s by trimesh once imported).
MAX_PLAIN_BYTES = 1_000_000

#: Words that make trimesh split a file into meshes or load materials, even inside a comment.
_DIRECTIVES = ("usemtl", "mtllib")


def read_plain_obj(path: Path) -> tuple[FloatArray, np.ndarray] | None:
    """Vertices (V, 3) [file units] and faces (F, 3) of a plain OBJ file, or None when the file is not plain.

    Only the vertices that a face uses are kept, in the order of the file, and the faces are renumbered onto them
    (0-based), as trimesh's OBJ reader does.
    """
    try:
        if path.stat().st_size > MAX_PLAIN_BYTES:
            return None
        text = path.read_bytes().decode("ascii").replace("\r\n", "\n")
    except (OSError, UnicodeDecodeError):
        return None
    if any(word in text for word in _DIRECTIVES) or _PLAIN.fullmatch(text) is None:
        return None
    lines = text.split("\n")
    vertices = np.array(_words(lines, "v "), dtype=np.float64).reshape(-1, 3)
    faces = np.array(_words(lines, "f "), dtype=np.int64).reshape(-1, 3) - 1
    if len(faces) == 0 or faces.min() < 0 or faces.max() >= len(vertices):
        return None
    used = np.zeros(len(vertices), dtype=bool)
    used[faces] = True
    renumber = np.cumsum(used) - 1
    return vertices[used], renumber[faces]


def _words(lines: list[str], head: str) -> list[float] | list[int]:
    """The numbers of the records that start with ``head`` (``"v "``: floats, ``"f "``: integers), in file order."""
    words = " ".join(line[2:] for line in lines if line.startswith(head)).split()
    return [float(w) for w in words] if head == "v " else [int(w) for w in words]
