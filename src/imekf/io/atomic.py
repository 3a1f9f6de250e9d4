"""Atomic file writing: a file is either written completely or not at all.

A writer first fills a temporary file in the target's directory; only when it
has finished without an exception is the temporary file moved onto the target
with :func:`os.replace` (atomic on POSIX and Windows when both are on the same
file system, which they are because they share a directory). On any exception
the temporary file is removed and an existing target is left untouched, so a
crash or a bad value never leaves a half-written result behind.

The temporary name keeps the target's suffix (``fig.png`` is written as
``.fig.tmp-4711-1a2b3c4d.png``, 4711 being the writing process's id) so that
writers inferring the format from the name, such as
``matplotlib.figure.Figure.savefig``, behave as with the real name. The stem
is shortened when needed so that the temporary name is never longer than the
longest name the file system allows (any legal target name can be written).

A process killed outright (SIGKILL, power loss) cannot remove its temporary
file. Every write therefore first sweeps the target's folder of temporary
files that carry this module's pattern and the id of a process that no longer
exists (:func:`sweep_stale_temporaries`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from imekf.errors import ParameterError

__all__ = [
    "atomic_open",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "sweep_stale_temporaries",
]

_TEMP_PATTERN = re.compile(r"^\..*\.tmp-(\d+)-[0-9a-f]{8}(\.[^.]*)?$")
_NAME_MAX_FALLBACK = 255

_TEXT_MODES = ("w", "wt")
_BINARY_MODES = ("wb",)


def _resolve_target(path: str | os.PathLike[str]) -> Path:
    """Return the file to replace: a symbolic link is written through, as ``open`` does."""
    target = Path(path)
    if target.is_symlink():
        target = target.resolve()
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory, cannot write a file", str(path))
    parent = target.parent
    if not parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, "the directory does not exist", str(parent))
    return target


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return _NAME_MAX_FALLBACK


def _temp_name(target: Path) -> str:
    """``.<stem>.tmp-<pid>-<8 hex><suffix>``, the stem cut to fit the name limit."""
    tail = f".tmp-{os.getpid()}-{secrets.token_hex(4)}{target.suffix}"
    room = _name_max(target.parent) - len(os.fsencode(tail)) - 1
    stem = target.stem
    while len(os.fsencode(stem)) > max(room, 0):
        stem = stem[:-1]
    return f".{stem}{tail}"


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # exists (another user's) or cannot tell: keep its file
    return True


def sweep_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files of earlier, killed writes in ``folder``.

    Only files named like this module's temporaries whose process id belongs
    to no running process are removed. Returns the paths removed.
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMP_PATTERN.match(entry.name)
        if match is None or not entry.is_file(follow_symlinks=False):
            continue
        if _process_alive(int(match.group(1))):
            continue
        with contextlib.suppress(OSError):
            os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


def _new_temp_names(target: Path) -> Iterator[Path]:
    """Candidate temporary names next to ``target`` (100 tries)."""
    for _ in range(100):
        yield target.with_name(_temp_name(target))
    raise FileExistsError(errno.EEXIST, "could not find a free temporary name", str(target))


def _create(candidate: Path) -> bool:
    """Create ``candidate`` empty and exclusively; False if the name is taken.

    ``os.open`` with mode 0o666 lets the process umask decide the permissions,
    like an ordinary ``open(target, "w")`` would (``tempfile.mkstemp`` would
    force 0o600 onto the final file).
    """
    try:
        fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except FileExistsError:
        return False
    os.close(fd)
    return True


def _fsync_path(path: Path, *, directory: bool = False) -> None:
    """Flush ``path`` (a file, or a directory entry list) to the storage device."""
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # not supported everywhere (e.g. Windows); the data itself is synced
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], *, durable: bool = True) -> Iterator[Path]:
    """Write a file atomically through a temporary path.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace. Its directory must exist. A symbolic
        link is followed and the file it points to is replaced.
    durable : bool, optional
        When true (default) the temporary file is flushed to disk with
        ``fsync`` before the rename, and the directory afterwards, so that the
        new content survives a power loss. Switch off for scratch files.

    Yields
    ------
    pathlib.Path
        A new, empty temporary file in the same directory as ``path`` whose name
        ends with the same suffix. Write the complete content to it (writers
        may overwrite or recreate it); do not rename or delete it.

    Raises
    ------
    FileNotFoundError
        The directory of ``path`` does not exist.
    IsADirectoryError
        ``path`` is a directory.

    Notes
    -----
    On normal exit of the ``with`` block the temporary file replaces ``path``
    in one step (keeping the permission bits of an existing target). On any
    exception, including ``KeyboardInterrupt``, the temporary file is deleted,
    an existing ``path`` keeps its old content, and the exception propagates.

    Examples
    --------
    >>> with atomic_write("speed.png") as tmp:        # doctest: +SKIP
    ...     figure.savefig(tmp)                        # format from the ".png" suffix
    """
    target = _resolve_target(path)
    sweep_stale_temporaries(target.parent)
    temp: Path | None = None
    try:
        # The name is bound before the file exists, so that an exception at any point
        # (a signal arriving as KeyboardInterrupt included) finds the file to remove.
        for temp in _new_temp_names(target):
            if _create(temp):
                break
            temp = None
        assert temp is not None
        yield temp
        with contextlib.suppress(FileNotFoundError):
            # Keep the permissions of the file being replaced (e.g. a private 0o600 file).
            os.chmod(temp, stat.S_IMODE(target.stat().st_mode))
        if durable:
            _fsync_path(temp)
        os.replace(temp, target)
    except BaseException:
        if temp is not None:
            with contextlib.suppress(OSError):
                temp.unlink()
        raise
    if durable:
        _fsync_path(target.parent, directory=True)


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str],
    mode: str = "w",
    *,
    encoding: str | None = "utf-8",
    newline: str | None = None,
    durable: bool = True,
) -> Iterator[IO[Any]]:
    """Open a file object whose content replaces ``path`` atomically when closed.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace (see :func:`atomic_write`).
    mode : {"w", "wt", "wb"}, optional
        Text (default) or binary writing.
    encoding : str or None, optional
        Text encoding, ``"utf-8"`` by default; ignored in binary mode.
    newline : str or None, optional
        Passed to :func:`open` in text mode.
    durable : bool, optional
        Flush to disk before the rename (see :func:`atomic_write`).

    Yields
    ------
    file object
        Open for writing. The target is replaced when the ``with`` block ends
        without an exception and is left untouched otherwise.

    Raises
    ------
    ParameterError
        ``mode`` is not one of the accepted write modes.
    """
    if mode in _TEXT_MODES:
        open_kwargs: dict[str, Any] = {"encoding": encoding, "newline": newline}
    elif mode in _BINARY_MODES:
        open_kwargs = {}
    else:
        accepted = ", ".join(repr(m) for m in _TEXT_MODES + _BINARY_MODES)
        raise ParameterError(f"atomic_open: mode={mode!r} is not accepted; use one of {accepted}")
    with atomic_write(path, durable=durable) as temp, open(temp, mode, **open_kwargs) as handle:
        yield handle


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> None:
    """Replace ``path`` atomically with ``data``.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace.
    data : bytes
        The complete new content.
    durable : bool, optional
        Flush to disk before the rename (see :func:`atomic_write`).
    """
    with atomic_open(path, "wb", durable=durable) as handle:
        handle.write(data)


def atomic_write_text(
    path: str | os.PathLike[str],
    text: str,
    *,
    encoding: str = "utf-8",
    durable: bool = True,
) -> None:
    """Replace ``path`` atomically with ``text``.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace.
    text : str
        The complete new content; line endings are written as given.
    encoding : str, optional
        Text encoding, ``"utf-8"`` by default.
    durable : bool, optional
        Flush to disk before the rename (see :func:`atomic_write`).
    """
    with atomic_open(path, "w", encoding=encoding, newline="", durable=durable) as handle:
        handle.write(text)
