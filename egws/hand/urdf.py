"""URDF files: where they are, the example-robot-data package directory, and loading them quietly into Pinocchio."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TypeVar

import pinocchio as pin

from ..exceptions import InvalidHand
from .files import NotXml, prepared_urdf

__all__ = [
    "example_robot_data_dir",
    "load_geometry",
    "load_urdf",
    "package_dirs",
    "packaged_urdf",
    "urdf_file",
]

T = TypeVar("T")


def packaged_urdf(filename: str) -> Path:
    """Return the path of a URDF shipped with egws.

    The file is looked up first in the package data (``egws/data/urdf/<filename>``, for a wheel that bundles
    it) and then in the repository's ``urdf/`` directory (source checkout or editable install).

    Parameters
    ----------
    filename
        The file name, for example ``"barrett_bh8.urdf"``.

    Returns
    -------
    pathlib.Path
        Absolute path of the file.

    Raises
    ------
    FileNotFoundError
        When neither location holds the file (an installation that ships no URDF).
    """
    package = Path(__file__).resolve().parents[1]
    candidates = (package / "data" / "urdf" / filename, package.parent / "urdf" / filename)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{filename} not found; looked in: {', '.join(map(str, candidates))}")


def example_robot_data_dir() -> Path:
    """Return the package directory of the installed ``example-robot-data`` distribution.

    This is ``<site-packages>/cmeel.prefix/share``, the directory to pass as ``package_dirs`` so that
    ``package://example-robot-data/...`` URIs resolve.

    Returns
    -------
    pathlib.Path
        The ``cmeel.prefix/share`` directory of the distribution.

    Raises
    ------
    FileNotFoundError
        When example-robot-data is not installed or holds no ``example-robot-data`` data directory.
    """
    import importlib.metadata  # here: it loads the email package, which only the Allegro and Panda hands need

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exn:
        raise FileNotFoundError("the example-robot-data distribution is not installed") from exn
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data").is_dir():
        raise FileNotFoundError(f"example-robot-data is installed but {share / 'example-robot-data'} is missing")
    return share


def example_robot_data_file(relative: str, what: str) -> Path:
    """A file of example-robot-data's package directory (:func:`example_robot_data_dir`), ``relative`` to it.

    Raises
    ------
    FileNotFoundError
        example-robot-data is not installed or the file is missing (``what`` names it in the message).
    """
    path = example_robot_data_dir() / relative
    if not path.is_file():
        raise FileNotFoundError(f"{what} not found at {path}")
    return path


def package_dirs(dirs: str | Path | Iterable[str | Path] | None) -> list[str]:
    """Normalise package directories (where ``package://`` URIs resolve) to strings.

    Parameters
    ----------
    dirs
        One directory, several, or None for the default: example-robot-data's (:func:`example_robot_data_dir`)
        when that distribution is installed, else none.

    Returns
    -------
    list of str
        The directories.
    """
    if dirs is None:
        try:
            return [str(example_robot_data_dir())]
        except FileNotFoundError:
            return []
    if isinstance(dirs, str | Path):
        return [str(dirs)]
    return [str(d) for d in dirs]


def urdf_file(path: str | Path) -> Path:
    """Return ``path`` as a Path after checking that it is an existing file.

    Raises
    ------
    InvalidHand
        ``URDF file not found: PATH`` (or ``... is a directory``).
    """
    p = Path(path)
    if p.is_dir():
        raise InvalidHand(f"URDF file not found: {p} is a directory")
    if not p.is_file():
        raise InvalidHand(f"URDF file not found: {p}")
    return p


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 (where urdfdom's C++ parser prints) into a list of lines.

    The list is filled when the context exits, so that a caller can quote the parser's own words in one
    line.  When fd 2 cannot be redirected (no real descriptor), nothing is captured.
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode(errors="replace").splitlines())


def _parser_error(lines: list[str]) -> str:
    """The first message of urdfdom's ``Error:`` lines, or ''."""
    for line in lines:
        text = line.strip()
        if text.startswith("Error:"):
            return text.removeprefix("Error:").strip()
    return ""


def _quietly(what: str, build: Callable[[], T]) -> T:
    """Run ``build()`` with fd 2 captured; on failure InvalidHand ``"cannot <what>: <parser's first error>"``."""
    with _captured_stderr() as lines:
        try:
            return build()
        except (RuntimeError, ValueError, OSError, IndexError) as exn:
            failure = exn
    detail = _parser_error(lines) or _one_line(str(failure))
    raise InvalidHand(f"cannot {what}: {detail}") from failure


def _one_line(message: str) -> str:
    """A C++ library's message on one line: from its ``message:`` line on (Pinocchio's and coal's traces), or joined."""
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    for k, line in enumerate(lines):
        if line.startswith("message:"):
            return " ".join([line.removeprefix("message:").strip(), *lines[k + 1 :]])
    return " ".join(lines)


def load_geometry(
    model: pin.Model,
    path: str | Path,
    kind: pin.GeometryType = pin.GeometryType.COLLISION,
    dirs: str | Path | Iterable[str | Path] | None = None,
    hand_root: str | None = None,
) -> pin.GeometryModel:
    """Load the collision (or visual) geometry of a URDF for its model, keeping urdfdom's output off stderr.

    Mesh paths are resolved by :func:`~egws.hand.files.prepared_urdf`: ``package://`` URIs in ``dirs``, then in the
    URDF's folder and its parents; other names relative to the URDF.

    Parameters
    ----------
    model
        The model built from the same file (and the same ``hand_root``).
    path
        The URDF file.
    kind
        ``pin.GeometryType.COLLISION`` or ``pin.GeometryType.VISUAL``.
    dirs
        Package directories for ``package://`` URIs (see :func:`package_dirs`).
    hand_root
        The link the hand hangs from, as for the model (:func:`load_urdf`).

    Raises
    ------
    InvalidHand
        The file is missing or a mesh cannot be found or loaded (one line).
    """
    path = urdf_file(path)
    resolved = package_dirs(dirs)
    name = str(kind).rsplit(".", 1)[-1].lower()
    text = prepared_urdf(path, resolved, hand_root, visual=kind == pin.GeometryType.VISUAL)
    return _quietly(
        f"load the {name} geometry of {path} (package_dirs={resolved})",
        lambda: pin.buildGeomFromUrdfString(model, text, kind, package_dirs=resolved),
    )


def load_urdf(
    path: str | Path, dirs: str | Path | Iterable[str | Path] | None = None, hand_root: str | None = None
) -> tuple[pin.Model, pin.GeometryModel]:
    """Load the kinematic model and collision geometry of a URDF, keeping urdfdom's output off stderr.

    Parameters
    ----------
    path
        The URDF file.
    dirs
        Package directories for ``package://`` URIs (see :func:`package_dirs`); the URDF's folder and its
        parents are searched after them.
    hand_root
        The link the hand hangs from: only that link and the links below it are loaded
        (:func:`~egws.hand.files.cut_subtree`), the arm or body above it is dropped; None loads the whole file.

    Returns
    -------
    tuple
        ``(model, geometry)``: the fixed-base ``pin.Model`` and its collision ``pin.GeometryModel``.

    Raises
    ------
    InvalidHand
        The file is missing, cannot be parsed (the message quotes the parser's first error on one line),
        or its collision geometry cannot be found or loaded.
    LinkNotFound
        ``hand_root`` is not a link of the file.
    """
    path = urdf_file(path)
    resolved = package_dirs(dirs)
    try:
        text = prepared_urdf(path, resolved, hand_root)
    except NotXml:
        _quietly(f"parse URDF {path}", lambda: pin.buildModelFromUrdf(str(path)))  # urdfdom's own words
        raise
    model = _quietly(f"parse URDF {path}", lambda: pin.buildModelFromXML(text))
    geometry = _quietly(
        f"load the collision geometry of {path} (package_dirs={resolved})",
        lambda: pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION, package_dirs=resolved),
    )
    return model, geometry
