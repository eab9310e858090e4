"""One entry point for every export format: the format from the file name, then its writer.

======  ===================  ============================================================
format  extensions           writer: what it carries
======  ===================  ============================================================
csv     ``.csv``             :func:`~sprayplan.export.csv.write_csv`: samples, ``extra``
json    ``.json``            :func:`~sprayplan.export.ros.write_json`: message, gun events
yaml    ``.yaml``, ``.yml``  :func:`~sprayplan.export.ros.write_yaml`: message, gun events
mcap    ``.mcap``            :func:`~sprayplan.export.bag.write_bag`: bag, gun topic
npz     ``.npz``             :func:`~sprayplan.export.npz.write_npz`: arrays, ``extra``
======  ===================  ============================================================

Each format takes what it can carry: the per-sample ``extra`` arrays (a paint program's
``gun`` and ``stroke``) go into the CSV columns and the NPZ arrays; the ``gun_events``
(time [s], state) go beside the ROS message (JSON, YAML) and onto the bag's gun topic.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import OutputError
from ..planning.trajectory import Trajectory
from .bag import write_bag
from .csv import write_csv
from .npz import write_npz
from .ros import GunEvents, write_json, write_yaml

__all__ = ["FORMATS", "EXTENSIONS", "format_for", "write_trajectory"]

FORMATS = ("csv", "json", "yaml", "mcap", "npz")
"""The export formats, by name."""

EXTENSIONS = {
    ".csv": "csv",
    ".json": "json",
    ".yaml": "yaml",
    ".yml": "yaml",
    ".mcap": "mcap",
    ".npz": "npz",
}
"""File extension (lower case) -> format."""


def _choices() -> str:
    return f"extensions {', '.join(EXTENSIONS)} or formats {', '.join(FORMATS)}"


def format_for(path: str | os.PathLike[str], override: str | None = None) -> str:
    """The format of an output: ``override`` if given, else from the path's extension.

    Args:
        path: the output path (the extension counts, in any case: ``.CSV`` is CSV).
        override: a format name of :data:`FORMATS` that wins over the extension.

    Returns:
        One of :data:`FORMATS`.

    Raises:
        OutputError: ``override`` is not a format, or (without one) the extension is not
            known or missing; the message names it and lists the valid choices.
    """
    if override is not None:
        if override not in FORMATS:
            raise OutputError(f"unknown output format {override!r}; valid: {', '.join(FORMATS)}")
        return override
    text = os.fspath(path)
    suffix = Path(text).suffix
    if not suffix:
        raise OutputError(f"output {text!r} has no extension to tell its format; use {_choices()}")
    fmt = EXTENSIONS.get(suffix.lower())
    if fmt is None:
        raise OutputError(f"unknown output extension {suffix!r} of {text!r}; use {_choices()}")
    return fmt


def write_trajectory(
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    fmt: str | None = None,
    *,
    extra: Mapping[str, np.ndarray] | None = None,
    gun_events: GunEvents | None = None,
) -> Path:
    """Write the trajectory in the format of ``path`` (or ``fmt``), atomically.

    Args:
        trajectory: the trajectory.
        path: the output (``-`` for standard output needs ``fmt``). For ``mcap``, a path
            that does not end in ``.mcap`` is written as a bag directory
            (see :mod:`sprayplan.export.bag`).
        fmt: a format of :data:`FORMATS`, overriding the extension.
        extra: per-sample arrays, name -> (M,) values, for the CSV and NPZ formats.
        gun_events: (time [s], state) of each gun switch, for JSON, YAML and MCAP.

    Returns:
        The path written.

    Raises:
        OutputError: the format is unknown, or the output cannot be written (an existing
            output is then left untouched).
        ValueError: an extra array or a gun event is invalid.
    """
    kind = format_for(path, fmt)
    if kind == "csv":
        return write_csv(trajectory, path, extra=extra)
    if kind == "npz":
        return write_npz(trajectory, path, extra=extra)
    if kind == "json":
        return write_json(trajectory, path, gun_events=gun_events)
    if kind == "yaml":
        return write_yaml(trajectory, path, gun_events=gun_events)
    return write_bag(trajectory, path, gun_events=gun_events)
