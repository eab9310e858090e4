"""The trajectory as CSV: one row per output sample, SI units, exact floats.

Columns: ``t`` [s], ``s`` [m], ``v`` [m/s], ``x, y, z`` nominal TCP position [m], then
``q_<joint>`` [rad or m], ``qd_<joint>`` [rad/s or m/s] and ``qdd_<joint>`` [rad/s^2 or
m/s^2] for every joint (URDF names), then any extra columns (a paint program's ``gun`` and
``stroke``). Numbers are written in the shortest form that reads back to the same float, so
finite differences of the file's ``q`` give exactly the trajectory's ``qd``/``qdd``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..errors import OutputError
from ..planning.trajectory import Trajectory
from .atomic import write_output

__all__ = ["csv_header", "write_csv", "read_csv", "CsvTable"]

_ROWS_PER_CHUNK = 4096


def csv_header(joint_names: Sequence[str], extra: Sequence[str] = ()) -> list[str]:
    """Column names of :func:`write_csv` for joints ``joint_names`` and extra columns."""
    cols = ["t", "s", "v", "x", "y", "z"]
    for prefix in ("q", "qd", "qdd"):
        cols += [f"{prefix}_{name}" for name in joint_names]
    return cols + list(extra)


def write_csv(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    extra: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Write the trajectory as CSV, atomically (see :mod:`sprayplan.export.atomic`).

    Args:
        trajectory: the trajectory.
        path: the output file, or ``-`` for standard output.
        extra: more columns, name -> (M,) values, written after the joint columns; integer
            arrays are written as integers.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing file is then left untouched.
    """
    tr = trajectory
    cols = [tr.t[:, None], tr.s[:, None], tr.v[:, None], tr.position, tr.q, tr.qd, tr.qdd]
    table = np.hstack([np.asarray(c, dtype=float).reshape(len(tr.t), -1) for c in cols])
    extra = dict(extra or {})
    for name, values in extra.items():
        if len(values) != len(tr.t):
            raise ValueError(f"extra column {name} has {len(values)} values, not {len(tr.t)}")
    header = ",".join(csv_header(tr.joint_names, tuple(extra))) + "\n"
    extra_cols = [np.asarray(v) for v in extra.values()]

    def write(f: BinaryIO) -> None:
        f.write(header.encode("ascii"))
        for start in range(0, len(table), _ROWS_PER_CHUNK):
            rows = table[start : start + _ROWS_PER_CHUNK].tolist()
            tails = [c[start : start + _ROWS_PER_CHUNK].tolist() for c in extra_cols]
            if tails:
                lines = (
                    ",".join(map(repr, row)) + "," + ",".join(map(repr, rest)) + "\n"
                    for row, *rest in zip(rows, *tails, strict=True)
                )
            else:
                lines = (",".join(map(repr, row)) + "\n" for row in rows)
            f.write("".join(lines).encode("ascii"))

    return write_output(path, write)


class CsvTable:
    """A trajectory CSV read back: the :class:`Trajectory` and any extra columns.

    Attributes:
        trajectory: rebuilt from the file's ``t``, ``s``, ``v``, ``x, y, z`` and ``q`` columns
            (derivatives by the same finite differences as the planner's).
        extra: extra column name -> (M,) values.
        columns: every column name, in the file's order.
    """

    def __init__(self, trajectory: Trajectory, extra: dict[str, np.ndarray], columns: list[str]):
        self.trajectory = trajectory
        self.extra = extra
        self.columns = columns


def read_csv(path: str | os.PathLike[str]) -> CsvTable:
    """Read a trajectory CSV written by :func:`write_csv`.

    Raises:
        OutputError: the file is missing or is not a sprayplan trajectory CSV (the message
            names the missing column or the bad line).
    """
    source = Path(path)
    try:
        with open(source, encoding="ascii") as f:
            header = f.readline().strip().split(",")
    except FileNotFoundError:
        raise OutputError(f"trajectory file not found: {source}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputError(f"cannot read trajectory {source}: {exc}") from None
    for col in ("t", "s", "v", "x", "y", "z"):
        if col not in header:
            raise OutputError(f"{source} is not a sprayplan trajectory CSV: no column {col!r}")
    joints = [c[2:] for c in header if c.startswith("q_")]
    if not joints:
        raise OutputError(f"{source} is not a sprayplan trajectory CSV: no q_<joint> columns")
    try:
        data = np.loadtxt(source, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise OutputError(f"cannot read trajectory {source}: {exc}") from None
    if data.shape[1] != len(header):
        raise OutputError(f"{source}: rows have {data.shape[1]} values, header {len(header)}")
    if len(data) < 2:
        raise OutputError(f"{source}: a trajectory needs at least 2 rows, got {len(data)}")
    col = {name: data[:, i] for i, name in enumerate(header)}
    t = col["t"]
    # the period as written (t = k dt): 12 significant digits undo the sums' rounding
    dt = float(f"{np.median(np.diff(t)):.12g}")
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise OutputError(f"{source}: the times are not evenly spaced")
    q = np.column_stack([col[f"q_{j}"] for j in joints])
    position = np.column_stack([col["x"], col["y"], col["z"]])
    traj = Trajectory.from_samples(t, col["s"], col["v"], position, q, tuple(joints), dt)
    known = set(csv_header(joints))
    extra = {name: col[name] for name in header if name not in known}
    return CsvTable(traj, extra, header)
