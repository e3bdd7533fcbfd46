"""The one writer of every output: files, folders and plots, safely.

- An existing target that is not a regular file (a device, FIFO, socket,
  folder or symbolic link) is refused, with or without ``force``; so is a
  folder target that is not a directory.  Nothing is ever written through a
  symbolic link.
- A file is written to an unnamed temporary file in the target's folder
  (``O_TMPFILE``, on Linux file systems that have it), then published:
  without ``force`` by a hard link at the target, which fails if the target
  appeared meanwhile (two writers cannot both win), with ``force`` by a link
  at a temporary name and an atomic rename that keeps the old file's
  permissions.  New files get ``0o666 & ~umask``.  An unnamed file needs no
  cleaning up: a writer killed outright (``kill -9``) leaves nothing.
- Elsewhere the temporary file is named ``.NAME.collabassess-PID-XXXX.tmp``;
  it is removed on any error and on SIGTERM, SIGHUP, SIGQUIT or SIGINT
  during the write.  A writer killed outright leaves it behind, and the next
  write to the same target removes such leftovers of dead processes.
- Every failure (missing or non-directory parent, permission denied,
  read-only or full file system, a name too long) is an :class:`OutputError`
  naming the path and the reason.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import signal
import stat
import sys
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import FrameType
from typing import BinaryIO

# Re-exported: the output errors belong to the one family in collabassess.exception.
from collabassess.exception import OutputExists, OutputRefused

__all__ = [
    "STDOUT",
    "STEM_LIMIT",
    "OutputExists",
    "OutputRefused",
    "atomic_writer",
    "check_file",
    "check_fill_folder",
    "ensure_folder",
    "file_stem",
    "file_stems",
    "prepare_folder",
    "write_atomic",
    "write_bytes",
]

#: The output name that means standard output.
STDOUT = "-"
_TEMP = re.compile(r"\.(?P<name>.+)\.collabassess-(?P<pid>\d+)-[0-9a-f]+\.tmp\Z")
#: Characters a file stem built from data may hold; a run of others (or of dots) becomes ``_``.
_UNSAFE = re.compile(r"(?:[^A-Za-z0-9._-]|\.\.+)+")
#: The longest stem made from a data value (a file system allows 255 bytes per name).
STEM_LIMIT = 80


_REASONS = {
    errno.ENOENT: "the folder it goes into does not exist",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "the file system is read-only",
    errno.ENOSPC: "no space is left on the device",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.ENAMETOOLONG: "the name is too long",
    errno.EISDIR: "it is a folder",
}


def file_stem(value: object) -> str:
    """A file-name stem for a data value: letters, digits, ``.``, ``_`` and ``-`` only.

    Runs of other characters (``/``, spaces, ``:``, control characters ...)
    and of two or more dots become one ``_``; leading dots, dashes and
    underscores go (no hidden file, no option look-alike, no ``..``); the
    stem is cut to :data:`STEM_LIMIT` characters and is never empty.  So a
    value can name a file but never choose its folder.

    Examples
    --------
    >>> file_stem("../../etc/passwd")
    'etc_passwd'
    >>> file_stem("RD T1")
    'RD_T1'
    """
    stem = _UNSAFE.sub("_", str(value)).lstrip("._-")[:STEM_LIMIT]
    return stem or "_"


def file_stems(values: Iterable[object], *, what: str) -> dict[object, str]:
    """The :func:`file_stem` of each value, refusing two values that would share a file.

    Names are compared case-insensitively, as some file systems do.

    Raises
    ------
    OutputRefused
        Two values map to the same stem (``what`` says what the values are).
    """
    stems: dict[object, str] = {}
    owner: dict[str, object] = {}
    for value in values:
        stem = file_stem(value)
        other = owner.setdefault(stem.casefold(), value)
        if other != value:
            raise OutputRefused(
                f"the {what} values {other!r} and {value!r} would both be written to files "
                f"named {stem!r}: rename one of them in the data"
            )
        stems[value] = stem
    return stems


def _refused(path: Path, exc: OSError) -> OutputRefused:
    reason = _REASONS.get(exc.errno or 0, exc.strerror or str(exc))
    return OutputRefused(f"cannot write {path}: {reason}")


def _kind(mode: int) -> str:
    for test, word in (
        (stat.S_ISREG, "a file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return word
    return "not a regular file"


def _existing(path: Path) -> os.stat_result | None:
    """Lstat of the target (a link is not followed); None when there is nothing."""
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise _refused(path, exc) from None


def _check_parent(path: Path) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    try:
        info = os.stat(parent)
    except OSError as exc:
        if exc.errno == errno.ENOENT:
            raise OutputRefused(
                f"cannot write {path}: the folder {parent} does not exist (create it first)"
            ) from None
        raise _refused(path, exc) from None
    if not stat.S_ISDIR(info.st_mode):
        raise OutputRefused(f"cannot write {path}: {parent} is {_kind(info.st_mode)}, not a folder")
    return parent


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _sweep_stale(parent: Path, name: str) -> None:
    """Remove temporary files of this writer for ``name`` left by dead processes."""
    with contextlib.suppress(OSError):
        for entry in os.scandir(parent):
            match = _TEMP.match(entry.name)
            if match and match["name"] == name and entry.is_file(follow_symlinks=False):
                pid = int(match["pid"])
                if pid != os.getpid() and not _alive(pid):
                    with contextlib.suppress(OSError):
                        os.unlink(entry.path)


#: The signals that end a process but can be caught: a write they interrupt is undone.
_ENDING_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, name)
)


@contextlib.contextmanager
def _removed_on_signal() -> Iterator[None]:
    """Turn SIGTERM, SIGHUP and SIGQUIT into an exception during a write.

    So that its temporary file is cleaned up (SIGINT is one already).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupted(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    previous = [(number, signal.signal(number, interrupted)) for number in _ENDING_SIGNALS]
    try:
        yield
    finally:
        for number, handler in previous:
            signal.signal(number, handler)


def _exists(path: Path, state: str = "exists", act: str = "overwrite it") -> OutputExists:
    """The refusal of a target that is there: ``force=True`` (the CLI's ``--force``) is the way."""
    said = "exists" if state == "exists" else f"exists and {state}"
    return OutputExists(f"{path} {said}; pass force=True to {act}", parameter="force")


def _publish(temp: Path, path: Path, force: bool) -> None:
    if force:
        os.replace(temp, path)
        return
    try:
        os.link(temp, path)  # atomic: fails if the target exists, whoever made it
    except FileExistsError:
        raise _exists(path) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
            raise
        # No hard links here: claim the name exclusively, then move the content over it.
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            raise _exists(path) from None
        os.replace(temp, path)
        return
    os.unlink(temp)


def _check_target(path: Path, force: bool) -> os.stat_result | None:
    if not path.name or path.name in {".", ".."}:
        raise OutputRefused(f"cannot write {str(path)!r}: name a file")
    info = _existing(path)
    if info is not None and not stat.S_ISREG(info.st_mode):
        raise OutputRefused(
            f"cannot write {path}: it is {_kind(info.st_mode)}; only a "
            "regular file is replaced, even with force=True"
        )
    if info is not None and not force:
        raise _exists(path)
    return info


def check_file(path: Path | str, *, force: bool) -> Path:
    """Refuse an output file that :func:`atomic_writer` would refuse, writing nothing.

    Commands call it before their work, so that a bad ``-o`` is refused at
    once rather than after the run; ``-`` (standard output) always passes.

    Raises
    ------
    OutputExists
        The target exists and ``force`` is False.
    OutputRefused
        The target or its folder cannot take a file (with the reason).
    """
    path = Path(path)
    if str(path) != STDOUT:
        _check_target(path, force)
        _check_parent(path)
    return path


@contextlib.contextmanager
def atomic_writer(path: Path | str, *, force: bool) -> Iterator[BinaryIO]:
    """A binary file to stream into, published at ``path`` when the block ends cleanly.

    The target is checked before anything is written (so a long sweep
    fails at once when its output exists); on any error inside the block
    the temporary file is removed and nothing is published.

    Raises
    ------
    OutputExists
        The target exists and ``force`` is False.
    OutputRefused
        The target or its folder cannot take a file (with the reason).
    """
    path = Path(path)
    info = _check_target(path, force)
    parent = _check_parent(path)
    _sweep_stale(parent, path.name)
    temp: Path | None = None
    try:
        with _removed_on_signal():
            descriptor, temp = _open_temporary(parent, path.name)
            with os.fdopen(descriptor, "wb") as handle:
                yield handle
                handle.flush()
                os.fsync(handle.fileno())
                if info is not None:
                    os.fchmod(handle.fileno(), stat.S_IMODE(info.st_mode))
                if temp is None:  # unnamed: give it a name while it is still open
                    temp = _link_unnamed(handle.fileno(), parent, path, force)
            if temp is not None:
                _publish(temp, path, force)
    except OSError as exc:
        _remove(temp)
        raise _refused(path, exc) from None
    except BaseException:
        _remove(temp)
        raise


def _remove(temp: Path | None) -> None:
    if temp is not None:
        with contextlib.suppress(OSError):
            os.unlink(temp)


def _temporary_name(parent: Path, name: str) -> Path:
    return parent / f".{name}.collabassess-{os.getpid()}-{secrets.token_hex(4)}.tmp"


#: Where a process sees its open files by number (to give an unnamed file a name).
_OWN_FILES = Path("/proc/self/fd")
#: False once linking an unnamed file failed here: named temporary files from then on.
_UNNAMED_LINKS = True


def _open_temporary(parent: Path, name: str) -> tuple[int, Path | None]:
    """An unnamed file in ``parent`` (O_TMPFILE), else a named temporary file.

    An unnamed file has no name until it is published, so a writer killed
    even by ``kill -9`` leaves nothing behind.  File systems (or systems)
    without O_TMPFILE get the named file, removed on errors and signals.
    """
    unnamed = getattr(os, "O_TMPFILE", 0)
    if unnamed and _UNNAMED_LINKS and _OWN_FILES.is_dir():
        try:
            return os.open(parent, unnamed | os.O_RDWR, 0o666), None
        except OSError as exc:
            if exc.errno not in (errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOTSUP):
                raise
    temp = _temporary_name(parent, name)
    return os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), temp


def _link_unnamed(descriptor: int, parent: Path, path: Path, force: bool) -> Path | None:
    """Publish an unnamed file; returns the named file still to publish, if any.

    Without ``force`` it is linked at ``path`` (refused if that exists);
    to replace a file it is linked at a temporary name that then replaces
    it.  Where the system cannot link an unnamed file (some containers),
    its content is copied to a named temporary file instead, and unnamed
    files are not tried again in this process.
    """
    global _UNNAMED_LINKS
    source = _OWN_FILES / str(descriptor)
    try:
        if not force:
            os.link(source, path)
            return None
        temp = _temporary_name(parent, path.name)
        os.link(source, temp)
        return temp
    except FileExistsError:
        raise _exists(path) from None
    except OSError as exc:
        if exc.errno not in (errno.EXDEV, errno.ENOENT, errno.EPERM, errno.EACCES, errno.ENOTSUP):
            raise
    _UNNAMED_LINKS = False
    temp = _temporary_name(parent, path.name)
    copy = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        os.lseek(descriptor, 0, os.SEEK_SET)
        with open(descriptor, "rb", closefd=False) as content, os.fdopen(copy, "wb") as out:
            while block := content.read(1 << 20):
                out.write(block)
            out.flush()
            os.fsync(out.fileno())
            os.fchmod(out.fileno(), stat.S_IMODE(os.fstat(descriptor).st_mode))
    except BaseException:
        _remove(temp)
        raise
    return temp


def write_bytes(path: Path | str, data: bytes, *, force: bool) -> Path:
    """Write ``data`` to ``path`` safely (see the module docstring); returns the path.

    Raises
    ------
    OutputExists
        The target exists and ``force`` is False.
    OutputRefused
        The target or its folder cannot take a file (with the reason).
    """
    with atomic_writer(path, force=force) as handle:
        handle.write(data)
    return Path(path)


def write_atomic(path: Path | str, text: str, *, force: bool) -> Path | None:
    """Write ``text`` (UTF-8) to ``path`` safely; ``-`` writes it to standard output."""
    if str(path) == STDOUT:
        sys.stdout.write(text)
        return None
    return write_bytes(path, text.encode("utf-8"), force=force)


def check_folder(folder: Path | str, *, force: bool) -> Path:
    """Refuse an output folder that :func:`prepare_folder` would refuse, making nothing.

    Commands call it before their work, so that a refusal comes before the
    minutes of a simulation rather than after.
    """
    folder = Path(folder)
    if str(folder) in {"", STDOUT}:
        raise OutputRefused(f"cannot write into {str(folder)!r}: name a folder")
    if not check_fill_folder(folder):
        return folder
    try:
        # Closed at once: an iterator left open is a ResourceWarning at exit.
        with os.scandir(folder) as entries:
            busy = any(entries)
    except OSError as exc:
        raise _refused(folder, exc) from None
    if busy and not force:
        raise _exists(folder, "is not empty", "write into it")
    return folder


def prepare_folder(folder: Path | str, *, force: bool) -> Path:
    """Make the output folder; refuse one that holds files unless ``force``.

    Raises
    ------
    OutputExists
        The folder holds files and ``force`` is False.
    OutputRefused
        The path is not a directory (a file, a link, a device ...), or the
        folder cannot be made there.
    """
    folder = check_folder(folder, force=force)
    if not folder.exists():
        try:
            folder.mkdir()
        except OSError as exc:
            raise _refused(folder, exc) from None
    return folder


def check_fill_folder(folder: Path | str) -> bool:
    """Whether the folder exists; refuse a path that is not one, or whose parent is missing.

    The check of :func:`ensure_folder` alone, so that a command refuses a bad
    folder before its work, not after printing its result.

    Raises
    ------
    OutputRefused
        The path is a file, a link, a device ..., or its parent folder is missing.
    """
    folder = Path(folder)
    info = _existing(folder)
    if info is None:
        _check_parent(folder)
        return False
    if not stat.S_ISDIR(info.st_mode):
        raise OutputRefused(
            f"cannot write into {folder}: it is {_kind(info.st_mode)}, not a folder"
        )
    return True


def ensure_folder(folder: Path | str) -> Path:
    """The folder, made if missing (its parent must exist); refuse a path that is not one.

    For folders the caller fills file by file (plots), where existing files
    are each refused or replaced by :func:`write_bytes`.
    """
    folder = Path(folder)
    if check_fill_folder(folder):
        return folder
    try:
        folder.mkdir()
    except OSError as exc:
        raise _refused(folder, exc) from None
    return folder
