"""Atomic file writing: a file is either written completely or not at all.

A writer fills a temporary file beside the target, which :func:`os.replace` moves onto
the target once the writer has finished without an exception; on any exception it is
removed and the target left as it was. The temporary keeps the target's suffix
(``fig.png`` is written as ``.fig.tmp-4711-1a2b3c4d.png``, 4711 the process id) for
writers that take the format from the name, its stem cut to the file system's name
limit. A killed process cannot remove its temporary: every write first sweeps the
folder of those of processes that no longer run (:func:`sweep_stale_temporaries`).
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
    "FileSet",
    "atomic_open",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "sweep_stale_temporaries",
]

_TEMP_PATTERN = re.compile(r"^\..*\.tmp-(\d+)-[0-9a-f]{8}(\.[^.]*)?$")
_NAME_MAX_FALLBACK = 255

def _resolve_target(path: str | os.PathLike[str]) -> Path:
    """The file to replace: a symbolic link is written through, as ``open`` does."""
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


def _temp_name(target: Path, keep_suffix: bool = True) -> str:
    """``.<stem>.tmp-<pid>-<8 hex><suffix>`` (a folder's: ``.<name>.tmp-<pid>-<8 hex>``,
    ``keep_suffix`` false), the stem cut to fit the name limit."""
    suffix = target.suffix if keep_suffix else ""
    tail = f".tmp-{os.getpid()}-{secrets.token_hex(4)}{suffix}"
    room = _name_max(target.parent) - len(os.fsencode(tail)) - 1
    stem = target.stem if keep_suffix else target.name
    while len(os.fsencode(stem)) > max(room, 0):
        stem = stem[:-1]
    return f".{stem}{tail}"


def temporary_writer(name: str) -> int | None:
    """The process id in the name of one of this module's temporaries, else None."""
    match = _TEMP_PATTERN.match(name)
    return None if match is None else int(match.group(1))


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (or cannot be told not to: another user's)."""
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
    """Delete the temporaries (files, and a :class:`FileSet`'s folders) in ``folder`` of
    processes that no longer run; return the paths removed."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        writer = temporary_writer(entry.name)
        if writer is None or entry.is_symlink() or process_alive(writer):
            continue
        if entry.is_dir(follow_symlinks=False):  # a FileSet's new or old folder
            import shutil

            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(Path(entry.path))
        elif entry.is_file(follow_symlinks=False):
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
    """Create ``candidate`` empty and exclusively (False if taken), the permissions by the
    umask as ``open`` does (``tempfile.mkstemp`` would force 0o600)."""
    try:
        fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except FileExistsError:
        return False
    os.close(fd)
    return True


def _fsync_path(path: Path, *, directory: bool = False) -> None:
    """Flush ``path`` (a file, or a directory entry list) to the storage device; a
    directory where that is not supported (e.g. Windows) is passed over."""
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        if not directory:
            raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], *, durable: bool = True) -> Iterator[Path]:
    """Write a file atomically through a temporary path.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace; its directory must exist. A symbolic link is
        followed and the file it points to replaced.
    durable : bool, optional
        Flush the temporary to disk before the rename, and the directory after, so that
        the content survives a power loss (default true).

    Yields
    ------
    pathlib.Path
        A new, empty temporary beside ``path`` with its suffix: write the content to it
        (writers may recreate it); do not rename or delete it.

    Raises
    ------
    FileNotFoundError
        The directory of ``path`` does not exist.
    IsADirectoryError
        ``path`` is a directory.

    Notes
    -----
    On normal exit the temporary replaces ``path`` in one step, with the permission
    bits of an existing target. On any exception (``KeyboardInterrupt`` too) it is
    deleted, ``path`` keeps its content, and the exception propagates.

    Examples
    --------
    >>> with atomic_write("speed.png") as tmp:        # doctest: +SKIP
    ...     figure.savefig(tmp)                        # format from the ".png" suffix
    """
    with _temporary(path, durable=durable, replace=True) as (temp, _):
        yield temp


@contextlib.contextmanager
def _temporary(path: str | os.PathLike[str], *, durable: bool, replace: bool
               ) -> Iterator[tuple[Path, Path]]:
    """(temporary, target) of ``path``: once filled, the temporary takes the target's
    permission bits, is flushed (``durable``) and with ``replace`` moved onto the target;
    on any exception it is removed, a failed write named by ``path``."""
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
        yield temp, target
        with contextlib.suppress(FileNotFoundError):
            # Keep the permissions of the file being replaced (e.g. a private 0o600 file).
            os.chmod(temp, stat.S_IMODE(target.stat().st_mode))
        if durable:
            _fsync_path(temp)
        if replace:
            os.replace(temp, target)
    except BaseException as exc:
        if temp is not None:
            with contextlib.suppress(OSError):
                temp.unlink()
        if isinstance(exc, OSError) and _about(exc, temp):
            raise _naming(exc, Path(path)) from None
        raise
    if durable and replace:
        _fsync_path(target.parent, directory=True)


def _about(exc: OSError, temp: Path | None) -> bool:
    """Whether ``exc`` names ``temp`` or no file (not an input read while writing)."""
    return exc.filename is None or (temp is not None and os.fspath(exc.filename) == str(temp))


_ERRNO_IN_TEXT = re.compile(r"\[errno (\d+)\]", re.IGNORECASE)


def _naming(exc: OSError, target: Path) -> OSError:
    """The error of a failed write, naming ``target`` (not its temporary, or no file)."""
    number = exc.errno
    if number is None:  # "Error writing bytes to file. Detail: [errno 28] No space ..."
        found = _ERRNO_IN_TEXT.search(str(exc))
        number = int(found.group(1)) if found else None
    reason = os.strerror(number) if number is not None else (exc.strerror or str(exc))
    return OSError(number, f"cannot write ({reason})", str(target))


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (where signal masks exist, in the main thread)."""
    import signal
    import threading

    held = {signal.SIGINT, getattr(signal, "SIGTERM", signal.SIGINT)}
    if not hasattr(signal, "pthread_sigmask") or \
            threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class FileSet:
    """Files that are written together: all of them, or none.

    Each file is written to a temporary beside its target (as :func:`atomic_write`'s);
    when the ``with`` block ends without an exception every temporary is renamed onto
    its target, else removed with every folder the set created; both with SIGINT and
    SIGTERM held back. A file that cannot be written is named by its target. The files
    under a ``folder(path, replace=True)`` are written into a new folder that replaces
    it whole when the set is complete: never a mix of two runs' files.

    Examples
    --------
    >>> with FileSet() as files:                                  # doctest: +SKIP
    ...     with files.writing(out / "history.csv") as tmp:
    ...         write_table(tmp, history)
    ...     files.write_text(out / "summary.json", text)
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []
        self._created: list[Path] = []
        self._replaced: list[tuple[Path, Path]] = []  # (new folder, folder it replaces)

    def __enter__(self) -> FileSet:
        return self

    def __exit__(self, kind, exc, tb) -> None:
        import shutil

        with _signals_held():
            if exc is None:
                for new, folder in self._replaced:
                    old = None
                    if os.path.lexists(folder):
                        old = folder.with_name(_temp_name(folder, keep_suffix=False))
                        os.rename(folder, old)
                    os.rename(new, folder)
                    if old is not None:
                        shutil.rmtree(old, ignore_errors=True)
                for temp, target in self._pending:
                    os.replace(temp, target)
                for folder in {target.parent for _, target in self._pending} | {
                        folder.parent for _, folder in self._replaced}:
                    _fsync_path(folder, directory=True)
                return
            for temp, _ in self._pending:
                with contextlib.suppress(OSError):
                    temp.unlink()
            for new, _ in self._replaced:
                shutil.rmtree(new, ignore_errors=True)
            for folder in reversed(self._created):
                with contextlib.suppress(OSError):
                    folder.rmdir()

    def _in_replaced(self, path: Path) -> Path | None:
        """Where a file under a replaced folder is written, or None."""
        absolute = Path(os.path.abspath(path))
        for new, folder in self._replaced:
            if absolute.is_relative_to(folder):
                return new / absolute.relative_to(folder)
        return None

    def folder(self, path: str | os.PathLike[str], *, replace: bool = False) -> Path:
        """Create ``path`` (and missing parents) as part of the set: removed on failure;
        with ``replace``, replaced whole when the set is complete."""
        if replace:
            folder = Path(os.path.realpath(path))
            self.folder(folder.parent)
            sweep_stale_temporaries(folder.parent)
            new = folder.with_name(_temp_name(folder, keep_suffix=False))
            new.mkdir()
            self._replaced.append((new, folder))
            return Path(path)
        if self._in_replaced(Path(path)) is not None:
            return Path(path)
        missing = []
        folder = Path(path)
        while not os.path.lexists(folder):
            missing.append(folder)
            folder = folder.parent
        for item in reversed(missing):
            item.mkdir()
            self._created.append(item)
        return Path(path)

    @contextlib.contextmanager
    def writing(self, path: str | os.PathLike[str]) -> Iterator[Path]:
        """Yield the temporary to fill for ``path`` (its folder created if missing)."""
        inside = self._in_replaced(Path(path))
        if inside is not None:  # written where it will stand once the new folder moves in
            inside.parent.mkdir(parents=True, exist_ok=True)
            try:
                yield inside
                _fsync_path(inside)
            except OSError as exc:
                if _about(exc, inside):
                    raise _naming(exc, Path(path)) from None
                raise
            return
        self.folder(Path(path).parent)
        with _temporary(path, durable=True, replace=False) as (temp, target):
            self._pending.append((temp, target))
            yield temp

    def write_text(self, path: str | os.PathLike[str], text: str) -> Path:
        """Add a UTF-8 text file to the set; return its target."""
        with self.writing(path) as temp:
            temp.write_bytes(text.encode("utf-8"))
        return Path(path)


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
    encoding, newline : str or None, optional
        Of :func:`open` in text mode (``"utf-8"`` by default).
    durable : bool, optional
        Flush to disk before the rename (see :func:`atomic_write`).

    Yields
    ------
    file object
        Open for writing; the target is replaced when the ``with`` block ends without an
        exception, else left untouched.

    Raises
    ------
    ParameterError
        ``mode`` is not a write mode above.
    """
    if mode in ("w", "wt"):
        open_kwargs: dict[str, Any] = {"encoding": encoding, "newline": newline}
    elif mode == "wb":
        open_kwargs = {}
    else:
        raise ParameterError(f"atomic_open: mode={mode!r} is not accepted; use one of 'w', "
                             "'wt', 'wb'")
    with atomic_write(path, durable=durable) as temp, open(temp, mode, **open_kwargs) as handle:
        yield handle


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> None:
    """Replace ``path`` atomically with ``data`` (bytes; ``durable`` as :func:`atomic_write`)."""
    with atomic_open(path, "wb", durable=durable) as handle:
        handle.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8",
                      durable: bool = True) -> None:
    """Replace ``path`` atomically with ``text``, its line endings as given (``durable`` as
    :func:`atomic_write`)."""
    with atomic_open(path, "w", encoding=encoding, newline="", durable=durable) as handle:
        handle.write(text)
