"""The trajectory as a NumPy ``.npz`` archive: its arrays by name, exact, without pickle.

Arrays: ``t`` (M,) [s], ``s`` (M,) [m], ``v`` (M,) [m/s], ``position`` (M, 3) [m], ``q``,
``qd``, ``qdd``, ``qddd`` (M, n) [rad, rad/s, rad/s^2, rad/s^3 or the metre equivalents],
``joint_names`` (n,) unicode strings, ``dt`` () [s], then any extra per-sample arrays (a
paint program's ``gun`` and ``stroke``). ``np.load(path, allow_pickle=False)`` reads it.

The archive is what ``np.savez`` writes (a ZIP of ``<name>.npy`` entries, stored
uncompressed), except that every entry carries a fixed date (1980-01-01, the earliest ZIP
allows) where ``np.savez`` puts the current time: the same trajectory gives the same bytes.
"""

from __future__ import annotations

import io
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..planning.trajectory import Trajectory
from .atomic import write_output

__all__ = ["NPZ_ARRAYS", "trajectory_arrays", "write_npz"]

NPZ_ARRAYS = ("t", "s", "v", "position", "q", "qd", "qdd", "qddd", "joint_names", "dt")
"""The names of the trajectory's own arrays, in the archive's order."""

_DATE = (1980, 1, 1, 0, 0, 0)


def trajectory_arrays(
    trajectory: Trajectory, extra: Mapping[str, np.ndarray] | None = None
) -> dict[str, np.ndarray]:
    """The arrays of :func:`write_npz`, name -> array, in order.

    Raises:
        ValueError: an extra array has a name of the trajectory's own, a name that is not a
            plain file name, a length other than the number of samples, or object dtype.
    """
    tr = trajectory
    arrays = {
        "t": np.asarray(tr.t, dtype=float),
        "s": np.asarray(tr.s, dtype=float),
        "v": np.asarray(tr.v, dtype=float),
        "position": np.asarray(tr.position, dtype=float),
        "q": np.asarray(tr.q, dtype=float),
        "qd": np.asarray(tr.qd, dtype=float),
        "qdd": np.asarray(tr.qdd, dtype=float),
        "qddd": np.asarray(tr.qddd, dtype=float),
        "joint_names": np.array([str(n) for n in tr.joint_names], dtype=str),
        "dt": np.asarray(float(tr.dt)),
    }
    for name, values in (extra or {}).items():
        values = np.asarray(values)
        if name in arrays:
            raise ValueError(f"extra array {name!r} has the name of a trajectory array")
        if not name or name != os.path.basename(name) or name in (".", ".."):
            raise ValueError(f"extra array name {name!r} is not a plain name")
        if values.ndim == 0 or len(values) != len(tr.t):
            raise ValueError(f"extra array {name} has shape {values.shape}, not ({len(tr.t)}, ...)")
        if values.dtype.hasobject:
            raise ValueError(f"extra array {name} holds Python objects; give numbers or strings")
        arrays[name] = values
    return arrays


def write_npz(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    extra: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Write the trajectory's arrays as an ``.npz`` archive, atomically.

    Args:
        trajectory: the trajectory.
        path: the output file, or ``-`` for standard output.
        extra: more arrays, name -> (M, ...) values (e.g. ``gun``, ``stroke``).

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing file is then left untouched.
        ValueError: an extra array is invalid (see :func:`trajectory_arrays`).
    """
    arrays = trajectory_arrays(trajectory, extra)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, values in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, values, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_DATE)
            info.external_attr = 0o644 << 16
            archive.writestr(info, entry.getvalue())
    data = buffer.getvalue()

    def write(f: BinaryIO) -> None:
        f.write(data)

    return write_output(path, write)
