"""Writing output files so that a reader never sees half of one and no input is lost.

:func:`check_output_path` validates an output path before any work is done;
:func:`write_output` writes it:

* a regular file (or a new one) is written to a temporary file beside it, ``fsync``-ed and
  renamed over the target (``os.replace``): the target is either the complete new file or
  untouched, also after Ctrl-C or a full disk;
* a symlink is followed, and its target is replaced as above (the link stays a link);
* a device, a FIFO or ``-`` (standard output) is written through, in place: such a node is
  never replaced by a regular file;
* an output that is one of the inputs (the same file, by ``os.path.samefile``) is refused.

:func:`write_directory` does the same for a folder of files (a report): it is filled under a
temporary name and moved into place whole; it replaces an existing folder only when that holds
nothing but a previous report's files.
"""

from __future__ import annotations

import os
import secrets
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO, TypeVar

from ..errors import OutputError

__all__ = [
    "STDOUT",
    "check_output_path",
    "check_report_folder",
    "write_output",
    "write_directory",
    "fsync_directory",
    "temp_name",
]

T = TypeVar("T")

STDOUT = "-"
"""The output name that means standard output."""


def temp_name(target: Path) -> Path:
    """A fresh hidden name beside ``target`` for its temporary file."""
    return target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _open_temp(target: Path) -> tuple[int, Path]:
    tmp = temp_name(target)
    # mode 0o666 lets the umask decide, as for any new file (mkstemp would force 0o600)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    return fd, tmp


def _is_special(path: Path) -> bool:
    """True for an existing node that is not a regular file or directory (device, FIFO, ...)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _is_stdout(path: Path) -> bool:
    """True when ``path`` (links followed) is the file this process's standard output is."""
    try:
        out = os.fstat(sys.stdout.fileno())
        st = path.stat()
    except (AttributeError, ValueError, OSError):  # no stdout, a captured one, no such path
        return False
    return (st.st_dev, st.st_ino) == (out.st_dev, out.st_ino)


def _same_file(target: Path, source: str | os.PathLike[str]) -> bool:
    try:
        return target.exists() and os.path.samefile(target, source)
    except OSError:
        return False


def check_output_path(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Check that ``path`` can be written, before any work is done.

    Args:
        path: the output file; ``-`` for standard output.
        inputs: the files the command reads; the output may not be one of them.

    Returns:
        The path to write: ``Path("-")`` for standard output (also for a path that is the
        file standard output goes to, e.g. ``/dev/stdout``); a device or FIFO as given
        (it is written through); otherwise the file itself, symlinks resolved to their
        target.

    Raises:
        OutputError: the path is empty, a directory or names one (a trailing slash), its
            directory does not exist (or is a file), it is one of ``inputs`` (also through
            a symlink or a hard link), or a file cannot be created there.
    """
    text = os.fspath(path)
    if text == STDOUT:
        return Path(STDOUT)
    if not text.strip():
        raise OutputError("output path is empty; give a file name")
    target = Path(text)
    if target.is_dir():
        raise OutputError(f"output path {target} is a directory; give a file name")
    if text.endswith(("/", os.sep)):
        raise OutputError(f"output path {text} ends with a slash but is not a directory")
    for source in inputs:
        if _same_file(target, source):
            raise OutputError(
                f"output path {text} is the input file {os.fspath(source)}; it would be overwritten"
            )
    if _is_stdout(target):
        return Path(STDOUT)
    if _is_special(target):
        if not os.access(target, os.W_OK):
            raise OutputError(f"cannot write {target}: permission denied")
        return target  # links to a device (/dev/stderr -> /proc/self/fd/2) are opened as given
    if target.is_symlink():
        target = target.resolve()
    parent = target.parent
    if not parent.is_dir():
        for p in (parent, *parent.parents):
            if p.exists() and not p.is_dir():
                raise OutputError(f"cannot write {target}: {p} is not a directory")
        raise OutputError(f"cannot write {target}: directory {parent} does not exist")
    try:
        fd, tmp = _open_temp(target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    tmp.unlink(missing_ok=True)
    return target


def check_report_folder(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = ()
) -> None:
    """Refuse, before any work is done, a report folder that holds one of the ``inputs``.

    :func:`write_directory` refuses such a folder too, but only once the report is made
    (it compares the folder with the new report's files); this check names the input at
    once, with the same message.

    Raises:
        OutputError: ``path`` is empty or a file, or an existing folder holding one of
            ``inputs`` (also through a symlink).
    """
    text = os.fspath(path)
    folder = _report_folder(text)
    if not folder.is_dir():
        return
    held = sorted(
        {
            Path(os.path.realpath(source)).relative_to(folder).parts[0]
            for source in inputs
            if os.path.isfile(source) and folder in Path(os.path.realpath(source)).parents
        }
    )
    if held:
        raise OutputError(
            f"folder {text} holds files that are not part of this output "
            f"({', '.join(held)}); give a new or empty folder"
        )


def _report_folder(text: str) -> Path:
    """The report folder ``text`` names, symlinks resolved; refused when empty or a file."""
    if not text.strip():
        raise OutputError("report folder is empty; give a folder name")
    folder = Path(os.path.realpath(text))
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"report folder {text} is a file")
    return folder


def write_output(path: str | os.PathLike[str], write: Callable[[BinaryIO], None]) -> Path:
    """Write a file through ``write(binary_file)``, atomically where the target allows.

    Args:
        path: the output (see the module docstring for symlinks, devices and ``-``).
        write: writes the whole content to the binary file it is given.

    Returns:
        The path written.

    Raises:
        OutputError: the file cannot be written; an existing regular file is then untouched.
    """
    target = Path(os.fspath(path))
    if os.fspath(path) == STDOUT:
        stream = sys.stdout.buffer
        write(stream)
        stream.flush()
        return target
    if _is_special(target):
        try:
            with open(target, "wb", buffering=0) as f:
                write(f)
        except BrokenPipeError:
            raise  # the reader of a FIFO went away: the caller's quiet exit
        except OSError as exc:
            raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
        return target
    if target.is_symlink():
        target = target.resolve()
    try:
        fd, tmp = _open_temp(target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
        raise
    fsync_directory(target.parent)
    return target


def fsync_directory(directory: Path) -> None:
    """Make a rename durable (POSIX); a no-op where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_directory(
    path: str | os.PathLike[str], fill: Callable[[Path], T], *, replace_foreign: bool = False
) -> T:
    """Fill a fresh temporary folder beside ``path`` with ``fill(folder)``, then move it into place.

    A reader sees the old folder or the new one, whole: an interrupted run leaves the old
    folder as it was (and no temporary folder). An existing folder at ``path`` is replaced
    only when it is empty or holds nothing but files of the new one's names (a previous
    report); a folder with anything else in it (a scenario, other results) is refused, so
    that no input or unrelated file is lost, unless ``replace_foreign`` (for a folder that
    sprayplan owns, such as a sweep's variants). A symlink to a folder is followed.

    Returns:
        What ``fill`` returned, with paths inside the temporary folder translated by the
        caller (the folder's final name is ``path``).

    Raises:
        OutputError: ``path`` is empty, is a file, is the current folder or one of its
            parents, holds files the new folder would not, or its parent cannot be written.
    """
    text = os.fspath(path)
    final = _report_folder(text)
    cwd = Path.cwd().resolve()
    if final == cwd or final in cwd.parents:
        raise OutputError(
            f"report folder {text} is the current folder or holds it; give a new folder"
        )
    parent = final.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        raise OutputError(f"cannot write the report in {text}: {exc.strerror or exc}") from None
    old = None
    try:
        result = fill(tmp)
        if final.exists() and not replace_foreign:
            others = sorted(set(os.listdir(final)) - set(os.listdir(tmp)))
            if others:
                shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
                raise OutputError(
                    f"folder {text} holds files that are not part of this output "
                    f"({shown}); give a new or empty folder"
                )
        os.chmod(tmp, 0o777 & ~_umask())
        if final.exists():
            old = temp_name(final)
            os.replace(final, old)
        os.replace(tmp, final)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and not final.exists():
            os.replace(old, final)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            reason = exc.strerror or exc
            raise OutputError(f"cannot write the report in {text}: {reason}") from None
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    fsync_directory(parent)
    return result


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
