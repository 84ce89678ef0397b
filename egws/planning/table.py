r"""The columnar result of a batch: one row per candidate, numpy columns, to pandas or pyarrow without row objects.

Columns (N rows; nq joints; every length in [m], angle in [rad], force in [N], mass in [kg], time in [s]):

========================  =========  ===========================================================================
column                    shape      meaning
========================  =========  ===========================================================================
``candidate_id``          (N,)       :attr:`Candidate.id <egws.planning.Candidate.id>`
``object``, ``hand``      (N,)       object and hand names
``preshape``              (N,)       preshape name
``approach``              (N, 3)     approach direction (NaN for a candidate given by its pose)
``roll``, ``standoff``    (N,)       roll [rad] and start gap [m]
``offset``                (N, 3)     palm shift after the approach [m]
``pose``                  (N, 16)    palm pose :math:`T_{OP}` used (object frame, [m]), row by row; NaN when no
                                     pose could be made (:meth:`GraspTable.palm_pose` gives one row's (4, 4))
``joint_positions``       (N, nq)    final configuration [rad] (NaN when the hand did not close)
``q``                     (N,)       Q [N]; 0 without force closure, NaN for a failed candidate
``force_closure``         (N,)       bool
``status``                (N,)       ``"ok"``, ``"no_closure"``, ``"failed"`` (an EgwsError), ``"error"``
``reason``                (N,)       why Q is 0 or the candidate failed ("" otherwise)
``weakest_facet``         (N,)       index of the weakest TWS facet (-1 when none)
``direction``             (N, 6)     unit direction of the weakest push (NaN when none)
``allowable_mass``        (N,)       largest mass held against gravity along -z of the object frame [kg]
``hold_capacity``         (N,)       smallest force the grasp holds along -x, +x, -y, +y, -z, +z [N]
                                     (:func:`egws.simulate.hold.hold_capacities`; NaN when not asked)
``n_contacts``            (N,)       contacts that entered the GWS
``t_<stage>``             (N,)       wall seconds in approach, closing, jacobians, bounds, quality, gravity, hold,
                                     refine, total
``t_cpu``                 (N,)       CPU seconds of the worker process for the candidate (below ``t_total`` on a
                                     machine shared with other work)
========================  =========  ===========================================================================
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ..exceptions import EgwsError, InvalidInput

#: Stages timed per candidate, in pipeline order (column ``t_<stage>``), then the process CPU time of the candidate.
STAGES: tuple[str, ...] = (
    "approach",
    "closing",
    "jacobians",
    "bounds",
    "quality",
    "gravity",
    "hold",
    "refine",
    "total",
    "cpu",
)

#: Values of the ``status`` column.
STATUSES: tuple[str, ...] = ("ok", "no_closure", "failed", "error")

#: Width of each multi-valued column (``None``: the hand's joint count).
WIDTHS: dict[str, int | None] = {"approach": 3, "offset": 3, "pose": 16, "joint_positions": None, "direction": 6}

#: Names of the pandas columns a multi-valued column is split into (joints get ``q_<joint name>``).
_SUFFIXES: dict[str, tuple[str, ...]] = {
    "approach": ("x", "y", "z"),
    "offset": ("x", "y", "z"),
    "pose": tuple(f"{r}{c}" for r in range(4) for c in range(4)),
    "direction": ("fx", "fy", "fz", "tx", "ty", "tz"),
}

_FLOAT = ("roll", "standoff", "q", "allowable_mass", "hold_capacity", *(f"t_{s}" for s in STAGES))
_TEXT = ("candidate_id", "object", "hand", "preshape", "status", "reason")
#: Every column, in table order, and its numpy kind ("U" text, "f" float, "b" bool, "i" integer).
COLUMNS: dict[str, str] = {
    **{name: "U" for name in _TEXT[:4]},
    "approach": "f",
    "roll": "f",
    "standoff": "f",
    "offset": "f",
    "pose": "f",
    "joint_positions": "f",
    "q": "f",
    "force_closure": "b",
    "status": "U",
    "reason": "U",
    "weakest_facet": "i",
    "direction": "f",
    "allowable_mass": "f",
    "hold_capacity": "f",
    "n_contacts": "i",
    **{f"t_{s}": "f" for s in STAGES},
}


class PyarrowMissing(EgwsError, ImportError):
    """pyarrow is not installed (it is needed for Arrow tables and Parquet files)."""


def import_pyarrow() -> Any:
    """The pyarrow module, imported on first use; :class:`PyarrowMissing` with the install line when absent."""
    try:
        import pyarrow
    except ImportError as exn:
        raise PyarrowMissing("pyarrow is needed for Arrow tables and Parquet files: pip install pyarrow") from exn
    return pyarrow


@dataclass(frozen=True)
class GraspTable:
    """Evaluated candidates as read-only numpy columns (see the module docstring for the columns).

    Attributes
    ----------
    columns
        ``{name: array}``, every array with the same first dimension N, read-only.
    joint_names
        Names of the ``joint_positions`` columns, length nq.
    metadata
        Settings the rows were computed with (hand, object, friction, force model, egws version...).
    """

    columns: Mapping[str, np.ndarray]
    joint_names: tuple[str, ...] = ()
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [name for name in COLUMNS if name not in self.columns]
        if missing:
            raise InvalidInput(f"a GraspTable needs the columns {', '.join(missing)}")
        n = len(self.columns["candidate_id"])
        frozen: dict[str, np.ndarray] = {}
        for name in COLUMNS:
            arr = np.array(self.columns[name], dtype=str if COLUMNS[name] == "U" else None)
            if arr.shape[0] != n:
                raise InvalidInput(f"column {name} has {arr.shape[0]} rows, the table has {n}")
            arr.setflags(write=False)
            frozen[name] = arr
        object.__setattr__(self, "columns", MappingProxyType(frozen))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __reduce__(self) -> tuple[Any, ...]:  # the read-only mappings do not pickle; their contents do
        return (GraspTable, (dict(self.columns), self.joint_names, dict(self.metadata)))

    def __len__(self) -> int:
        return int(self.columns["candidate_id"].shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __getattr__(self, name: str) -> np.ndarray:
        """Every column is an attribute too: ``table.force_closure``, ``table.allowable_mass``, ``table.pose``..."""
        columns = self.__dict__.get("columns")
        if columns is not None and name in columns:
            return columns[name]  # type: ignore[no-any-return]
        known = ", ".join(COLUMNS)
        raise AttributeError(f"{type(self).__name__} has no attribute or column {name!r}; columns: {known}")

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *COLUMNS})

    @property
    def q(self) -> np.ndarray:
        """Q of every row [N], shape (N,)."""
        return self.columns["q"]

    @property
    def candidate_id(self) -> np.ndarray:
        """Candidate ids, shape (N,)."""
        return self.columns["candidate_id"]

    def take(self, rows: Sequence[int] | np.ndarray) -> GraspTable:
        """The table of the given rows, in that order."""
        index = np.asarray(rows, dtype=np.int64)
        return GraspTable({k: v[index] for k, v in self.columns.items()}, self.joint_names, self.metadata)

    def sorted(self) -> GraspTable:
        """Rows sorted by object then candidate id (a stable order independent of the worker count)."""
        return self.take(np.lexsort((self.columns["candidate_id"], self.columns["object"])))

    def ranking(self) -> np.ndarray:
        """Row indices by decreasing Q, failed rows (NaN) last, ties by candidate id, shape (N,)."""
        q = np.where(np.isnan(self.q), -np.inf, self.q)
        return np.lexsort((self.columns["candidate_id"], -q))

    def top(self, count: int) -> GraspTable:
        """The ``count`` rows of highest Q (see :meth:`ranking`)."""
        return self.take(self.ranking()[:count])

    def palm_pose(self, row: int) -> np.ndarray:
        r"""Palm pose :math:`T_{OP}` of a row in the object frame, shape (4, 4) [m] (:attr:`egws.Grasp.palm_pose`)."""
        return np.array(self.columns["pose"][row]).reshape(4, 4)

    def to_arrow(self) -> Any:
        """A pyarrow Table: one column per field, (N, k) columns as fixed-size lists; settings in the schema metadata.

        Raises
        ------
        PyarrowMissing
            pyarrow is not installed.
        """
        pa = import_pyarrow()
        arrays = []
        for name in COLUMNS:
            arr = self.columns[name]
            if arr.ndim == 2:
                width = arr.shape[1]
                arrays.append(pa.FixedSizeListArray.from_arrays(pa.array(arr.ravel()), width))
            else:
                arrays.append(pa.array(arr))
        meta = {"egws": json.dumps({"joint_names": list(self.joint_names), **self.metadata}, sort_keys=True)}
        return pa.Table.from_arrays(arrays, names=list(COLUMNS), metadata=meta)

    @classmethod
    def from_arrow(cls, table: Any) -> GraspTable:
        """The GraspTable of a pyarrow Table written by :meth:`to_arrow` (or read back from Parquet)."""
        raw = (table.schema.metadata or {}).get(b"egws")
        meta = json.loads(raw) if raw else {}
        joints = tuple(meta.pop("joint_names", ()))
        columns: dict[str, np.ndarray] = {}
        for name, kind in COLUMNS.items():
            if name not in table.column_names:
                raise InvalidInput(f"the table has no column {name!r}: it was not written by egws")
            col = table.column(name).combine_chunks()
            if name in WIDTHS:
                width = WIDTHS[name] or len(joints)
                values = col.flatten().to_numpy(zero_copy_only=False)
                columns[name] = np.asarray(values, dtype=float).reshape(len(col), width)
            elif kind == "U":
                columns[name] = np.array(col.to_pylist(), dtype=str)
            else:
                columns[name] = col.to_numpy(zero_copy_only=False)
        return cls(columns, joints, meta)

    def to_pandas(self) -> Any:
        """A pandas DataFrame, (N, k) columns split into scalar ones (``pose_00`` ... ``pose_33``, ``q_<joint>``).

        Settings go to ``DataFrame.attrs``.
        """
        import pandas as pd

        data: dict[str, np.ndarray] = {}
        for name in COLUMNS:
            arr = self.columns[name]
            if arr.ndim == 1:
                data[name] = arr
                continue
            if name == "joint_positions":
                labels = [f"q_{joint}" for joint in self.joint_names] or [f"q_{k}" for k in range(arr.shape[1])]
            else:
                labels = [f"{name}_{s}" for s in _SUFFIXES[name]]
            data.update({label: arr[:, k] for k, label in enumerate(labels)})
        frame = pd.DataFrame(data)
        frame.attrs.update(self.metadata, joint_names=list(self.joint_names))
        return frame


def concat(tables: Sequence[GraspTable]) -> GraspTable:
    """Rows of several tables (same hand) one after the other; the first table's settings."""
    if not tables:
        raise InvalidInput("concat needs at least one table")
    first = tables[0]
    for other in tables[1:]:
        if other.joint_names != first.joint_names:
            raise InvalidInput("tables of different hands cannot be concatenated")
    columns = {name: np.concatenate([t.columns[name] for t in tables]) for name in COLUMNS}
    return GraspTable(columns, first.joint_names, first.metadata)


def egws_version() -> str:
    """The egws version written into every table and dataset."""
    import egws

    return str(egws.__version__)
