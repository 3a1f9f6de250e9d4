"""Every output path of a command, resolved and checked before the work starts.

A command names its inputs and then each file or folder it will write; each
is checked at once, so that a bad ``--out`` or ``--plot`` fails in a
millisecond with one message instead of after a long run, and nothing is
written. Refused:

- an output that is, or resolves to (symbolic links and hard links
  included), one of the run's inputs, or another output of the same run;
- an output file that is a folder, whose folder does not exist or is not a
  folder, or whose name is longer than the file system allows;
- a file suffix the writer does not know (e.g. a figure format);
- a run folder that exists as a file, or whose files would replace an input or a
  folder.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from imekf.errors import ImekfError
from imekf.io.atomic import _name_max

__all__ = ["OutputPathError", "Outputs"]


class OutputPathError(ImekfError, ValueError):
    """An output path cannot or must not be written (names the option and the path)."""


def _check_name_lengths(text: str, option: str) -> None:
    """Refuse a path with a component longer than the file system allows."""
    parts = Path(text).parts
    base = Path(os.path.abspath(text)).anchor or "/"
    folder = Path(base)
    for part in parts:
        size = len(os.fsencode(part))
        limit = _name_max(folder) if os.path.isdir(folder) else 255
        if size > limit:
            raise OutputPathError(
                f"{option} {text[:60]}{'...' if len(text) > 60 else ''}: the name "
                f"{part[:20]}... is {size} bytes long, the file system allows {limit}"
            )
        folder = folder / part
    if len(os.fsencode(os.path.abspath(text))) >= 4096:
        raise OutputPathError(f"{option} {text[:60]}...: the path is longer than 4096 bytes")


def _identity(path: Path) -> tuple[str, tuple[int, int] | None]:
    """The real path (links resolved) and (device, inode) of an existing file."""
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
        return real, (st.st_dev, st.st_ino)
    except OSError:
        return real, None


class Outputs:
    """Checks the output paths of one command against its inputs and each other.

    Parameters
    ----------
    inputs : iterable of path or None
        The files the command reads (None entries, e.g. a preset name that is
        not a file, are skipped; paths that do not exist are kept by name).

    Examples
    --------
    >>> outputs = Outputs(["log.csv", "motor.toml"])          # doctest: +SKIP
    >>> out = outputs.file("log.csv", "--out", (".csv",))     # doctest: +SKIP
    OutputPathError: --out log.csv: is an input of this run (log.csv); ...
    """

    def __init__(self, inputs: Iterable[str | os.PathLike[str] | None]) -> None:
        self._inputs = [(str(item), *_identity(Path(item))) for item in inputs
                        if item is not None]
        self._outputs: list[tuple[str, str, str]] = []

    def _input_at(self, path: Path) -> str | None:
        """The input that ``path`` is (by name or by link), or None."""
        real, key = _identity(path)
        for label, input_real, input_key in self._inputs:
            if real == input_real or (key is not None and key == input_key):
                return label
        return None

    def _clash(self, path: Path, option: str, text: str) -> None:
        label = self._input_at(path)
        if label is not None:
            raise OutputPathError(
                f"{option} {text}: is an input of this run ({label}); refusing to "
                "overwrite it, choose another output name"
            )
        real = os.path.realpath(path)
        for label, other_option, output_real in self._outputs:
            if real == output_real:
                raise OutputPathError(
                    f"{option} {text}: is also the output of {other_option} ({label}); "
                    "give each output its own name"
                )
        self._outputs.append((text, option, real))

    def file(self, path: str | os.PathLike[str], option: str,
             suffixes: Sequence[str] | None = None) -> Path:
        """Check a file the command will write; return it as a Path.

        Parameters
        ----------
        path : path
            The output file.
        option : str
            The command-line option or label that named it, for messages.
        suffixes : sequence of str, optional
            Accepted suffixes, lower case with the dot (e.g. ``(".csv", ".parquet")``).

        Raises
        ------
        OutputPathError
            For any of the cases listed in the module docstring.
        """
        text = os.fspath(path)
        if not text.strip():
            raise OutputPathError(f"{option}: empty file name")
        _check_name_lengths(text, option)
        target = Path(text)
        if os.path.isdir(target):
            raise OutputPathError(f"{option} {text}: is a folder, expected a file name")
        if suffixes is not None and target.suffix.lower() not in suffixes:
            shown = repr(target.suffix) if target.suffix else "no suffix"
            raise OutputPathError(
                f"{option} {text}: unknown format ({shown}); use one of {', '.join(suffixes)}"
            )
        real = Path(os.path.realpath(target))
        folder = real.parent
        if not os.path.exists(folder):
            raise OutputPathError(
                f"{option} {text}: the folder {target.parent} does not exist (create it first)"
            )
        if not os.path.isdir(folder):
            raise OutputPathError(f"{option} {text}: {target.parent} is not a folder")
        _check_name_lengths(str(real), option)  # a link may point to a longer name
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputPathError(f"{option} {text}: cannot write in the folder {target.parent}")
        self._clash(target, option, text)
        return target

    def folder(self, path: str | os.PathLike[str], option: str,
               files: Sequence[str] = (), own: str | None = None) -> Path:
        """Check a run folder the command will create or fill; return it as a Path.

        An existing folder's ``files`` are replaced; a missing one is created when the
        results are written.

        Parameters
        ----------
        path : path
            The output folder.
        option : str
            The option that named it, for messages.
        files : sequence of str
            Names of the files the command will write in it (each checked as an output).
        own : str, optional
            The file by which the command knows a folder it wrote: the folder is then
            the run's alone, replaced whole; one that is not empty must hold ``own`` and
            no input of the run.

        Raises
        ------
        OutputPathError
            The path is an existing file, lies under a file, is too long, or
            one of its files is a folder or an input of the run.
        """
        text = os.fspath(path)
        if not text.strip():
            raise OutputPathError(f"{option}: empty folder name")
        _check_name_lengths(text, option)
        target = Path(text)
        if os.path.lexists(target) and not os.path.isdir(target):
            raise OutputPathError(
                f"{option} {text}: is an existing file, expected a folder for the run's files"
            )
        ancestor = Path(os.path.realpath(target))
        while not os.path.lexists(ancestor):
            ancestor = ancestor.parent
        if not os.path.isdir(ancestor):
            raise OutputPathError(f"{option} {text}: {ancestor} is a file, not a folder")
        if not os.access(ancestor, os.W_OK | os.X_OK):
            raise OutputPathError(f"{option} {text}: cannot write in the folder {ancestor}")
        self._clash(target, option, text)
        if own is not None and os.path.isdir(target) and any(os.scandir(target)):
            if not os.path.lexists(target / own):
                raise OutputPathError(
                    f"{option} {text}: the folder holds files and no {own}, so it is not "
                    "one this command wrote, and the run replaces its folder whole; choose "
                    "another folder (or a new name)"
                )
            inside = os.path.realpath(target) + os.sep
            for label, input_real, _ in self._inputs:
                if input_real.startswith(inside):
                    raise OutputPathError(
                        f"{option} {text}: holds {label}, an input of this run, and the run "
                        "replaces its folder whole; choose another folder"
                    )
        for name in files:
            if os.path.isdir(target / name):
                raise OutputPathError(
                    f"{option} {text}: {target / name} is a folder; the run writes a file "
                    "of that name there"
                )
            label = self._input_at(target / name)
            if label is not None:
                raise OutputPathError(
                    f"{option} {text}: the run writes {name} there, which is an input of "
                    f"this run ({label}); choose another folder"
                )
        return target
