"""Sweeps of one file: `--set` overrides (:func:`parse_set`) and their variants."""

from __future__ import annotations

import copy
import itertools
import math
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ScenarioError, SprayPlanError
from ..export import check_output_path
from ..export.atomic import write_directory
from ..kinematics.robots import BUILTINS
from ..painting.job import is_job_file, load_job
from ..scenario import load_scenario, relative_base
from ..yamldoc import describe, read_document
from .tasks import VARIANTS_DIR, Task, _one_line, _prepare_out_dir, _unique_names

__all__ = ["Override", "parse_set", "sweep_tasks"]

_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*")


@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUES``: a field of the YAML document and the values it takes.

    Attributes:
        key: the dotted field name as given, e.g. ``limits.speed`` or ``path.waypoints[3].xyz``.
        path: the same as a list of mapping keys and list indexes.
        values: the values, in order (numbers, or text such as ``vertical``).
    """

    key: str
    path: tuple[str | int, ...]
    values: tuple[object, ...]

    @property
    def label(self) -> str:
        """The field's last name (``speed``), used in output names."""
        return next(k for k in reversed(self.path) if isinstance(k, str))


def _fail_set(key: str, value: object, reason: str) -> ScenarioError:
    return ScenarioError(f"--set {key}", value, reason)


def _scalar(text: str, key: str) -> object:
    item = text.strip()
    if not item:
        raise _fail_set(key, text, "a value is empty (values are separated by commas)")
    for kind in (int, float):
        try:
            return kind(item)
        except ValueError:
            pass
    try:
        value = yaml.safe_load(item)
    except yaml.YAMLError:
        return item
    return value if isinstance(value, (bool, str)) or value is None else item


def _round(x: float) -> float:
    """12 significant digits: the value meant, without linspace's 0.7999999999999999."""
    return float(f"{x:.12g}")


def parse_set(text: str) -> Override:
    """Parse ``KEY=VALUES``: ``a:b:n`` (n values from a to b inclusive) or ``x,y,z``.

    A range of whole numbers with a whole step gives integers; other numbers are rounded to
    12 significant digits. A single value is a sweep of one.

    Raises:
        ScenarioError: the field ``--set KEY`` and what is wrong (no ``=``, a bad field name,
            a bad range, an empty or repeated value).
    """
    example = "e.g. limits.speed=0.6:1.2:7 or brush.overlap=0.4,0.5,0.6"
    if "=" not in text:
        raise _fail_set(text, text, f"expected KEY=VALUES ({example})")
    key, _, spec = text.partition("=")
    key = key.strip()
    if not _KEY.fullmatch(key):
        raise _fail_set(key, key, f"not a field name (dotted, lists as [i]; {example})")
    path: list[str | int] = []
    for part in key.split("."):
        name, *indexes = part.split("[")
        path.append(name)
        path.extend(int(i.rstrip("]")) for i in indexes)
    spec = spec.strip()
    if not spec:
        raise _fail_set(key, spec, f"no values after '=' ({example})")
    values: list[object]
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise _fail_set(key, spec, f"a range is FROM:TO:COUNT, got {spec!r}")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise _fail_set(key, spec, f"the ends of range {spec!r} must be numbers") from None
        try:
            count = int(parts[2])
        except ValueError:
            count = 0
        if count < 2:
            raise _fail_set(key, spec, f"the count of range {spec!r} must be a whole number >= 2")
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
            raise _fail_set(key, spec, f"the ends of range {spec!r} must be finite and differ")
        whole = all(re.fullmatch(r"[+-]?\d+", p.strip()) for p in parts[:2])
        if whole and (int(hi) - int(lo)) % (count - 1) == 0:
            step = (int(hi) - int(lo)) // (count - 1)
            values = [int(lo) + k * step for k in range(count)]
        else:
            values = [_round(x) for x in np.linspace(lo, hi, count)]
    else:
        values = [_scalar(item, key) for item in spec.split(",")]
        values = [_round(v) if isinstance(v, float) else v for v in values]
    seen: set[str] = set()
    for v in values:
        if _value_text(v) in seen:
            raise _fail_set(key, spec, f"the value {_value_text(v)} is given twice")
        seen.add(_value_text(v))
    return Override(key, tuple(path), tuple(values))


def _value_text(value: object) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if value is None:
        return "null"
    return repr(value) if isinstance(value, float) else str(value)


def _set_field(data: Any, ov: Override, value: object) -> None:
    """Set field ``ov.path`` of the document to ``value``; missing mappings are created."""
    node, done = data, []
    for k, nxt in zip(ov.path[:-1], ov.path[1:], strict=True):
        node = _child(node, k, done, ov, create=isinstance(nxt, str))
        done.append(k)
    last = ov.path[-1]
    if isinstance(last, int):
        _child(node, last, done, ov, create=False)
        node[last] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        where = _dotted(done) or "the file"
        raise _fail_set(ov.key, value, f"{where} is {describe(node)}, not a mapping of fields")


def _child(node: Any, k: str | int, done: list, ov: Override, *, create: bool) -> Any:
    where = _dotted(done) or "the file"
    if isinstance(k, int):
        if not isinstance(node, list):
            raise _fail_set(ov.key, None, f"{where} is {describe(node)}, not a list")
        if not 0 <= k < len(node):
            raise _fail_set(ov.key, None, f"{where} has {len(node)} items; no item [{k}]")
        return node[k]
    if not isinstance(node, dict):
        raise _fail_set(ov.key, None, f"{where} is {describe(node)}, not a mapping of fields")
    if node.get(k) is None and create:
        node[k] = {}
    return node.get(k)


def _dotted(path: Sequence[str | int]) -> str:
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def _absolute_paths(data: dict[str, Any], base: Path) -> None:
    """Make the document's file names absolute, relative to ``base``.

    These are a URDF ``robot`` and ``part.mesh``, the only fields that name files (see
    :mod:`sprayplan.scenario` and :mod:`sprayplan.painting.job`); the rest stays as written.
    """
    robot = data.get("robot")
    if isinstance(robot, str) and robot.strip() not in BUILTINS:
        text = robot.strip()
        name = Path(text).expanduser()
        # what read_robot takes for a file (else a built-in name, whose error lists them)
        if (
            text.lower().endswith((".urdf", ".xml"))
            or "/" in text
            or "\\" in text
            or (base / name).exists()
        ):
            data["robot"] = str(name if name.is_absolute() else base / name)
    part = data.get("part")
    if isinstance(part, dict) and isinstance(part.get("mesh"), str):
        mesh = Path(part["mesh"]).expanduser()
        part["mesh"] = str(mesh if mesh.is_absolute() else base / mesh)


def _related(field_name: str, key: str) -> bool:
    """Whether an error at ``field_name`` is about the override of ``key``."""
    if not field_name:
        return False
    return any(
        a == b or a.startswith(b + ".") or a.startswith(b + "[")
        for a, b in ((field_name, key), (key, field_name))
    )


def _load(path: Path) -> object:
    return load_job(path) if is_job_file(path) else load_scenario(path)


def sweep_tasks(
    source: str,
    overrides: Sequence[Override],
    out_dir: str | os.PathLike[str],
    *,
    film: bool = True,
    allow_violations: bool = False,
) -> list[Task]:
    """One task per combination of the overrides' values (the first override varies slowest).

    Each variant is the parsed document of ``source`` with the values set, written to
    ``<out_dir>/variants/<name>.yaml`` (``<stem>__speed=0.8__overlap=0.5``) and validated
    here, before any is planned.

    Raises:
        ScenarioError: ``source`` is unreadable or invalid, two overrides name the same field
            (or one a part of the other), or a value makes a variant invalid: the field
            ``--set KEY``, the reason and the value.
        OutputError: ``out_dir`` is a file or cannot be written.
    """
    src = Path(source)
    data, _ = read_document(src, "sweep input")
    if not isinstance(data, dict):
        raise ScenarioError("", source, f"the top level of {source} must be a mapping of fields")
    if not overrides:
        raise ScenarioError("--set", None, "give at least one --set KEY=VALUES to sweep")
    for a, b in itertools.combinations(overrides, 2):
        if _related(a.key, b.key):
            raise _fail_set(b.key, None, f"overlaps --set {a.key}; set each field once")
    labels = [ov.label for ov in overrides]
    if len(set(labels)) < len(labels):  # two fields of the same last name: name them in full
        labels = [ov.key for ov in overrides]
    combos = list(itertools.product(*(ov.values for ov in overrides)))
    names = _unique_names(
        "__".join(
            [src.stem, *(f"{lb}={_value_text(v)}" for lb, v in zip(labels, combo, strict=True))]
        )
        for combo in combos
    )
    base = relative_base(src)
    texts: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="sprayplan-sweep-") as tmp:  # validated first
        for combo, name in zip(combos, names, strict=True):
            doc = copy.deepcopy(data)
            for ov, value in zip(overrides, combo, strict=True):
                _set_field(doc, ov, value)
            _absolute_paths(doc, base)
            settings = ", ".join(
                f"{ov.key}={_value_text(v)}" for ov, v in zip(overrides, combo, strict=True)
            )
            head = f"# {src.name} with {settings} (sprayplan sweep)\n"
            body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, allow_unicode=True)
            texts[name] = (head + body).encode("utf-8")
            path = Path(tmp) / f"{name}.yaml"
            path.write_bytes(texts[name])
            _validate_variant(path, src, overrides, combo)
    folder = _prepare_out_dir(out_dir, [source])
    for name in names:
        check_output_path(folder / f"{name}.csv", [source])
    variants = folder / VARIANTS_DIR

    def fill(tmp_dir: Path) -> None:
        for name, text in texts.items():
            (tmp_dir / f"{name}.yaml").write_bytes(text)

    write_directory(variants, fill, replace_foreign=True)  # an earlier sweep's, replaced whole
    return [
        Task(
            index=i,
            name=name,
            source=str(variants / f"{name}.yaml"),
            out_dir=str(folder),
            input=source,
            params=tuple((ov.key, v) for ov, v in zip(overrides, combo, strict=True)),
            film=film,
            allow_violations=allow_violations,
        )
        for i, (combo, name) in enumerate(zip(combos, names, strict=True))
    ]


def _validate_variant(
    path: Path, source: Path, overrides: Sequence[Override], combo: Sequence[object]
) -> None:
    """Load the variant; an error is blamed on the ``--set`` it is about, if any."""
    try:
        _load(path)
    except SprayPlanError as exc:
        if isinstance(exc, ScenarioError):
            for ov, value in zip(overrides, combo, strict=True):
                if _related(exc.field, ov.key):
                    reason = re.sub(r" \(line \d+\)$", "", exc.reason)
                    if exc.field != ov.key:
                        reason = f"{exc.field}: {reason}"
                    with_value = f"with {ov.key}={_value_text(value)}"
                    raise _fail_set(ov.key, value, f"{reason} ({with_value})") from None
        _load(source)  # the original's own error, with its own file and lines
        settings = ", ".join(
            f"{ov.key}={_value_text(v)}" for ov, v in zip(overrides, combo, strict=True)
        )
        keys = ", ".join(ov.key for ov in overrides)
        raise _fail_set(keys, settings, f"{_one_line(exc)} (with {settings})") from None


# ----------------------------------------------------------------------------- executors
