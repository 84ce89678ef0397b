r"""Datasets: many objects x many candidates into one resumable Parquet dataset, streamed chunk by chunk.

A dataset is a directory (``grasps.parquet/``) that pandas and pyarrow read as one table
(``pandas.read_parquet(path)``, ``pyarrow.parquet.read_table(path)``, :func:`read_dataset`): one Parquet file per
chunk of candidates (``part-<object>-<chunk>.parquet``, rows sorted by candidate id), plus ``_egws_dataset.json``
with the egws version and the settings. A chunk is written to a hidden temporary file and renamed, so a file is
either complete or absent: an interrupted run leaves whole chunks only, and a rerun with the same settings skips
every candidate already written (keyed by object and candidate id). A dataset of another egws version or other
settings is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import EgwsWarning, Interrupted, InvalidInput
from ..settings import Settings
from ..validation import check_count
from .batch import Progress, check_preshapes
from .candidates import DEFAULT_STANDOFF, Candidate
from .engines import DEFAULT_TIMEOUT, make_engine
from .evaluate import AnalyzerSpec
from .sampling import sample_candidates
from .table import GraspTable, egws_version, import_pyarrow

#: Name of the file holding the version and settings of a dataset.
METADATA = "_egws_dataset.json"

#: Layout version of the dataset directory. 3: contact engagement is the coupled model's default, so a dataset's
#: ``engagement_band: null`` no longer means the hard rule; datasets of format 2 are refused, not resumed with mixed
#: models.
FORMAT = 3

#: Settings added since format 3 began, with the value a dataset written before them was made with: a dataset
#: whose metadata lacks one was written with that value, and resumes under it.
ADDED_SETTINGS: dict[str, Any] = {"engagement_law": "smoothstep"}


class DatasetMismatch(InvalidInput):
    """An existing dataset was written by another egws version, with other settings, or is not a dataset."""


class CorruptPart(InvalidInput):
    """A Parquet file of a dataset cannot be read (truncated, or not Parquet); the message names it."""

    def __init__(self, path: Path, detail: str) -> None:
        self.path, self.detail = path, detail
        super().__init__(
            f"{path} is not a readable Parquet file ({detail}); delete it, or rerun with --redo-corrupt "
            "(redo_corrupt=True) to drop it and evaluate its chunk again"
        )


@dataclass(frozen=True)
class DatasetSettings(Settings):
    """Everything the rows of a dataset depend on (the objects and the worker count excepted).

    The analyzer's :class:`~egws.settings.Settings`, and the sampling:

    Attributes
    ----------
    preshapes
        Preshapes sampled on every object.
    samples_per_object
        Candidates per preshape and object.
    seed
        Seed of :func:`~egws.planning.sample_candidates` (the same candidates on every object).
    standoff
        Range of the start gap [m].
    max_offset
        Radius of the lateral offsets [m].
    chunk_size
        Candidates per Parquet file.
    """

    preshapes: tuple[str, ...] = ("spherical",)
    samples_per_object: int = 100
    seed: int = 0
    standoff: tuple[float, float] = (DEFAULT_STANDOFF, DEFAULT_STANDOFF)
    max_offset: float = 0.0
    chunk_size: int = 256

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "preshapes", tuple(self.preshapes))
        object.__setattr__(self, "standoff", tuple(float(x) for x in self.standoff))
        for name in ("samples_per_object", "chunk_size"):
            check_count(getattr(self, name), name)

    def candidates(self, start: int = 0, stop: int | None = None) -> tuple[Candidate, ...]:
        """Candidates ``start:stop`` of every object's sampling."""
        return sample_candidates(
            self.samples_per_object,
            self.preshapes,
            seed=self.seed,
            standoff=self.standoff,
            max_offset=self.max_offset,
            start=start,
            stop=stop,
        )

    @property
    def per_object(self) -> int:
        """Candidates per object (all preshapes)."""
        return self.samples_per_object * len(self.preshapes)

    def for_object(self, obj: str | Path) -> AnalyzerSpec:
        """The analyzer recipe of these settings on one object."""
        return AnalyzerSpec.of(self, obj)


@dataclass(frozen=True)
class DatasetSummary:
    """What a :func:`write_dataset` run did.

    Attributes
    ----------
    path
        The dataset directory.
    written
        Rows written by this run.
    skipped
        Candidates found already written and skipped.
    seconds
        Wall time of the run [s].
    files
        Parquet files written by this run.
    """

    path: Path
    written: int
    skipped: int
    seconds: float
    files: tuple[Path, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "path": str(self.path),
            "written": self.written,
            "skipped": self.skipped,
            "seconds": self.seconds,
            "files": [str(p) for p in self.files],
        }


def write_dataset(
    objects: Sequence[str | Path],
    out: str | Path,
    settings: DatasetSettings | None = None,
    *,
    engine: str = "local",
    workers: int | None = None,
    address: str | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    progress: Progress | None = None,
    redo_corrupt: bool = False,
) -> DatasetSummary:
    """Evaluate ``settings.per_object`` candidates on every object and append the rows to the dataset at ``out``.

    Parameters
    ----------
    objects
        Shipped object names or mesh paths (the ``object`` column holds them as given).
    out
        Dataset directory; created if missing, resumed if it holds a dataset of the same version and settings.
    settings
        Hand, analyzer and sampling settings (default :class:`DatasetSettings`).
    engine, workers, address, timeout
        As in :func:`~egws.planning.evaluate_batch`.
    progress
        Called after each chunk with (candidates done or skipped, total).
    redo_corrupt
        Delete a Parquet file of the dataset that cannot be read (with a warning) and evaluate its candidates
        again; by default such a file stops the run with :class:`CorruptPart`, before anything is evaluated.

    Returns
    -------
    DatasetSummary
        Rows written and skipped.

    Raises
    ------
    Interrupted
        Ctrl-C or SIGTERM: the workers are stopped; the message says how many chunks were written (every file
        complete, a rerun resumes).
    CorruptPart
        A file of the dataset cannot be read (without ``redo_corrupt``).
    DatasetMismatch
        ``out`` is a file, a directory that is not an egws dataset, or a dataset of another version or settings.
    InvalidInput
        No object, an unknown object, hand or preshape, or bad settings.
    """
    pq = _parquet()
    settings = settings or DatasetSettings()
    names = list(dict.fromkeys(str(o) for o in objects))
    if not names:
        raise InvalidInput("a dataset needs at least one object")
    for name in names:  # every object, hand and preshape checked before the first chunk runs
        check_preshapes(settings.for_object(name), settings.preshapes)
    start = time.perf_counter()
    total = len(names) * settings.per_object
    counts = {"done": 0, "skipped": 0, "written": 0}
    files: list[Path] = []

    def tasks() -> Iterator[tuple[AnalyzerSpec, Sequence[Candidate]]]:
        for name, ids in done.items():
            for first in range(0, settings.per_object, settings.chunk_size):
                chunk = settings.candidates(first, first + settings.chunk_size)
                todo = [c for c in chunk if c.id not in ids]
                if len(todo) < len(chunk):
                    counts["skipped"] += len(chunk) - len(todo)
                    _tick(progress, counts, len(chunk) - len(todo), total)
                if todo:
                    yield settings.for_object(name), todo

    try:
        with make_engine(engine, workers, address, timeout) as runner:  # a cluster that does not answer: nothing made
            root = _open(Path(out), settings.to_dict())
            done = {name: written_ids(root, name, redo_corrupt) for name in names}  # every file read first
            for table in runner.map(tasks()):
                path = _part_path(root, table)
                tmp = path.with_name(f".{path.name}.tmp")
                pq.write_table(table.sorted().to_arrow(), tmp)
                os.replace(tmp, path)
                files.append(path)
                counts["written"] += len(table)
                _tick(progress, counts, len(table), total)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted; {len(files)} chunks written to {out}, rerun to resume") from None
    return DatasetSummary(root, counts["written"], counts["skipped"], time.perf_counter() - start, tuple(files))


def read_dataset(path: str | Path) -> GraspTable:
    """Every row of a dataset as one :class:`~egws.planning.GraspTable`, sorted by object and candidate id."""
    root = Path(path)
    _metadata(root)
    parts = sorted(root.glob("part-*.parquet"))
    if not parts:
        raise InvalidInput(f"{root} holds no rows yet")
    return GraspTable.from_arrow(import_pyarrow().concat_tables([read_part(p) for p in parts])).sorted()


def read_part(path: Path, columns: Sequence[str] | None = None) -> Any:
    """One Parquet file of a dataset as a pyarrow table (``columns`` only); :class:`CorruptPart` names a bad one."""
    pq = _parquet()
    pa = import_pyarrow()
    try:
        return pq.read_table(path, columns=None if columns is None else list(columns))
    except (pa.ArrowException, OSError) as exn:  # truncated, garbage, or a schema that is not a chunk's
        lines = str(exn).strip().splitlines()
        raise CorruptPart(path, lines[0] if lines else type(exn).__name__) from exn


def written_ids(root: Path, obj: str, redo_corrupt: bool = False) -> set[str]:
    """Candidate ids already in the dataset for ``obj`` (read from its files' ``candidate_id`` column only).

    A file that cannot be read raises :class:`CorruptPart`, or with ``redo_corrupt`` is deleted (a warning),
    so that its candidates are evaluated again.
    """
    ids: set[str] = set()
    for part in sorted(root.glob(f"part-{_object_tag(obj)}-*.parquet")):
        try:
            table = read_part(part, ["object", "candidate_id"])
        except CorruptPart as exn:
            if not redo_corrupt:
                raise
            part.unlink()
            warnings.warn(
                f"{part} could not be read ({exn.detail}); deleted, its chunk is evaluated again",
                EgwsWarning,
                stacklevel=2,
            )
            continue
        objects = table.column("object").to_pylist()
        ids.update(c for o, c in zip(objects, table.column("candidate_id").to_pylist(), strict=True) if o == obj)
    return ids


def _open(root: Path, settings: dict[str, Any]) -> Path:
    """Create the dataset directory, or check an existing one against ``settings``; remove stale temporary files."""
    expected: dict[str, Any] = {"format": FORMAT, "egws_version": egws_version(), "settings": settings}
    if root.exists() and not root.is_dir():
        raise DatasetMismatch(f"{root} is a file, not a dataset directory; choose a new --out")
    if root.is_dir() and any(root.iterdir()):
        found = _metadata(root)
        if found.get("egws_version") != expected["egws_version"] or found.get("format") != FORMAT:
            raise DatasetMismatch(
                f"{root} was written by egws {found.get('egws_version')} (format {found.get('format')}), this is "
                f"egws {expected['egws_version']} (format {FORMAT}); write to a new path"
            )
        old = ADDED_SETTINGS | found.get("settings", {})
        changed = [k for k in expected["settings"] if old.get(k) != expected["settings"][k]]
        if changed:
            what = ", ".join(f"{k}={old.get(k)!r} (now {expected['settings'][k]!r})" for k in changed)
            raise DatasetMismatch(f"{root} was written with other settings: {what}; write to a new path")
        for stale in root.glob(".part-*.tmp"):
            stale.unlink()
        return root
    root.mkdir(parents=True, exist_ok=True)
    (root / METADATA).write_text(json.dumps(expected, indent=2, sort_keys=True) + "\n")
    return root


def _metadata(root: Path) -> dict[str, Any]:
    path = root / METADATA
    if not path.is_file():
        raise DatasetMismatch(f"{root} is not an egws dataset (no {METADATA}); choose a new --out")
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except (OSError, ValueError) as exn:
        raise DatasetMismatch(f"{path} cannot be read: {exn}") from exn
    return data


def _part_path(root: Path, table: GraspTable) -> Path:
    """A new file name for a chunk: the object's tag and the chunk's smallest candidate id."""
    obj = str(table["object"][0])
    first = str(min(table.candidate_id))
    path = root / f"part-{_object_tag(obj)}-{first}.parquet"
    k = 1
    while path.exists():  # the same smallest id after a partial chunk: keep both files
        path = root / f"part-{_object_tag(obj)}-{first}-{k}.parquet"
        k += 1
    return path


def _object_tag(obj: str) -> str:
    """A file-name-safe tag of an object: its stem and a hash of the full name."""
    stem = re.sub(r"[^A-Za-z0-9]+", "_", Path(obj).stem)[:24] or "object"
    return f"{stem}_{hashlib.blake2b(obj.encode(), digest_size=4).hexdigest()}"


def _tick(progress: Progress | None, counts: dict[str, int], n: int, total: int) -> None:
    counts["done"] += n
    if progress is not None:
        progress(min(counts["done"], total), total)


def _parquet() -> Any:
    import_pyarrow()
    import pyarrow.parquet as pq

    return pq
